"""Typed, nested configuration with documented defaults.

Every stage has its own dataclass (``sections``), each field with its default, its meaning and,
for a number, its range (``fields``); ``GpnavConfig`` nests them. Files (YAML or TOML) and flags
overlay the defaults (``load``); an unknown key is an error, never silently ignored. Defaults
follow the authors' public implementation (see REFERENCE.md) where the paper gives no number.
docs/configuration.md lists every key; ``python -m gpnav.config > docs/configuration.md``
regenerates it (``reference``).
"""

from gpnav.config.fields import MAX_SEED, Limit
from gpnav.config.load import (
    LIMITS,
    MAX_GRID_CELLS,
    MAX_RAYS,
    ROBOT_PROFILES,
    from_dict,
    load_config,
    merge,
    read_config_file,
    robot_profile,
    to_dict,
    validate,
)
from gpnav.config.sections import (
    BaselineConfig,
    CellStatistic,
    ControllerConfig,
    FrontierRule,
    GpnavConfig,
    GridConfig,
    Kernel,
    LidarConfig,
    LocalizationMode,
    MeanFunction,
    PlannerConfig,
    PreprocessConfig,
    RobotName,
    RobotProfile,
    SGPConfig,
    TrialConfig,
)

__all__ = [
    "LIMITS",
    "MAX_GRID_CELLS",
    "MAX_RAYS",
    "MAX_SEED",
    "ROBOT_PROFILES",
    "BaselineConfig",
    "CellStatistic",
    "ControllerConfig",
    "FrontierRule",
    "GpnavConfig",
    "GridConfig",
    "Kernel",
    "LidarConfig",
    "Limit",
    "LocalizationMode",
    "MeanFunction",
    "PlannerConfig",
    "PreprocessConfig",
    "RobotName",
    "RobotProfile",
    "SGPConfig",
    "TrialConfig",
    "from_dict",
    "load_config",
    "merge",
    "read_config_file",
    "robot_profile",
    "to_dict",
    "validate",
]
