"""Typed, nested configuration with documented defaults.

Every stage has its own dataclass; ``GpnavConfig`` nests them. Files (YAML or TOML) and flags
overlay the defaults; an unknown key is an error, never silently ignored. Defaults follow the
authors' public implementation (see REFERENCE.md) where the paper gives no number.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from gpnav.errors import ConfigError

# The choices a string setting can take, checked when the configuration loads.
Kernel = Literal["se", "matern32", "matern52", "rq"]
MeanFunction = Literal["linear", "constant"]
RobotName = Literal["husky", "jackal"]
CellStatistic = Literal["mean", "max"]
LocalizationMode = Literal["gt", "noisy"]
FrontierRule = Literal["circle", "square"]


@dataclass
class PreprocessConfig:
    """Levelling and cropping of a scan before the GP fit (Open3D)."""

    level: bool = True  # rotate by roll and pitch so z is along gravity; yaw stays in sensor frame
    min_range_m: float = 0.6  # drops the robot's own body
    max_range_m: float = 5.0  # points used: those within 5 m of the sensor
    range_3d: bool = False  # range band on 3D distance; False: horizontal distance after levelling
    crop_to_map: bool = True  # also crop to the local-map box (with margin_m)
    margin_m: float = 0.4
    z_min_m: float = -5.0  # crop band on levelled z, relative to the sensor
    z_max_m: float = 3.0
    voxel_size_m: float = 0.1  # 0 disables down-sampling
    outlier_neighbours: int = 0  # statistical outlier removal; 0 disables
    outlier_std_ratio: float = 2.0
    # Fill the cells the current scan leaves empty (the blind disc around the robot, shadows) with
    # the levelled points of the last N scans, moved by their poses (gpnav.mapping.memory); 0 off.
    memory_scans: int = 3
    # Negative obstacles (gpnav.traversability.negative_obstacles): every ray bounds the ground
    # it passed over; a beam without a return (found from lidar's ring pattern) went at least
    # no_return_range_m (horizontal) without meeting the ground.
    negative_obstacles: bool = True
    no_return_range_m: float = 5.0
    # Inside the blind disc (per direction: pitch and roll move its edge) only the remembered
    # scans know the ground: once the memory holds an earlier scan, a cell there farther than
    # this from every observed cell is unseen ground (a ditch can hide in it), untraversable
    # with the unobserved cells within this of it and a cell around; not remembered; 0 off.
    # 0.5 m: measured between 0.4 (longer detours) and 0.6 (a 1.2 m ditch slips through).
    unseen_gap_m: float = 0.5


@dataclass
class GridConfig:
    """The local map: width x height in metres at a resolution, centred on the robot."""

    width_m: float = 10.0
    height_m: float = 10.0
    resolution_m: float = 0.2


@dataclass
class SGPConfig:
    """Sparse GP elevation model (GPyTorch SGPR kernels and likelihood, collapsed bound, BFGS)."""

    kernel: Kernel = "se"  # se | matern32 | matern52 | rq
    mean: MeanFunction = "linear"  # linear (a learned plane: tilted ground, no rim) | constant
    inducing_points: int = 100  # chosen by measured accuracy and time (benchmarks/bench_map.py)
    # random subset used for the fit (seeded); 0 uses all. 400 maps the rugged scan sets as
    # accurately in 0.75x the fit time, but the pits benchmark timed out 3 of 3 on one crossing
    max_points: int = 800
    # BFGS iterations on the collapsed bound (the mean profiled out): at most this many on a cold
    # start, and from the previous frame's values and curvature; the fit stops earlier at
    # convergence: the gradient over the log values, or the next step's predicted gain once the
    # last step's gain matched its prediction, per point (nats; bench_map.py --convergence)
    iterations: int = 60
    warm_iterations: int = 6
    tolerance_grad: float = 1e-3
    tolerance_change: float = 1e-4  # nats a point: 0.004 % of a bound of ~2.5 nats
    initial_lengthscale_m: float = 1.0
    min_noise_m2: float = 1e-6
    min_lengthscale_m: float = 0.1
    min_outputscale_m2: float = 1e-5  # a numerical floor only: the scale is learned from data
    jitter: float = 1e-6
    min_points: int = 20  # fewer finite points than this cannot be fitted
    seed: int = 0
    # torch and BLAS (NumPy's and SciPy's OpenBLAS) threads during fit and predict (restored
    # after); 0 keeps both as they are. Small matrices: one torch thread measured 10-40x faster
    # than two on the 2-core machine, and the map step's other threads use the second core.
    torch_threads: int = 1
    # Per-cell evidence fused with the GP: a cell holding points takes the precision-weighted
    # mean of the GP's prediction (latent variance + noise) and the mean of its points (their
    # spread / count, at least point_sigma_m per point); 0 cells use the GP alone.
    fuse_cells: bool = True
    point_sigma_m: float = 0.02
    # Unobserved cells: the ground beyond the last cell seen may go on at the slope seen there,
    # in any direction, so its height's variance gains (factor * |slope| * d)^2, d the distance
    # to the nearest observed cell (gpnav.mapping.fusion.extrapolation_variance); 0 leaves the
    # GP's variance alone (measured in benchmarks/RESULTS.md: 2-sigma coverage of unobserved
    # cells 0.47-0.57 -> 0.87-0.97 on ridged and DEM-like scans).
    extrapolation_slope_factor: float = 1.0
    # Unobserved cells under a sight line (the ground there lies below the lowest ray that
    # passed over it): the expected height (the elevation layer) is the mean of the height's
    # predictive distribution, lowered to the bound, truncated at it, with its sigma at most
    # this many times the spread of the heights the scan saw about the GP's mean
    # (gpnav.mapping.fusion.truncated_mean); 0: only lowered.
    truncation_spreads: float = 2.0
    # Unobserved cells that no ray passed over (every ray of their direction met something in
    # front): their expected height (the elevation layer, not the surface the traversability
    # features see) no higher than the highest of those returns (gpnav.mapping.fusion).
    cap_behind_returns: bool = True
    # Cells the scan missed (within the range its points are kept): their expected height (the
    # elevation layer) no higher than the same GP's posterior mean about the best constant
    # mean (gpnav.mapping.sgp.Prediction), nor below where their bounding ray landed: far from
    # its points the learned plane carries the rise of the ground the scan saw on into ground
    # it missed, which lies lower; where the points decide, the two agree
    # (gpnav.mapping.fusion.below_level_mean).
    below_level_mean: bool = True
    # Cells the scan missed: the output scale a scan with few points near the robot learns
    # (on a knob or a crest, the ground falls away below the beams) is learned from little.
    # Their variance is scaled by the output scale shrunk towards the roughness of the whole
    # scan (the variance of its returns within roughness_range_m, binned to 0.5 m, about their
    # plane) with this weight in points (gpnav.mapping.fusion.hidden_variance_scale); 0 off.
    roughness_prior_points: float = 150.0
    roughness_range_m: float = 12.0
    # Standing start: the wheels stand on the ground, so the wheel-contact plane under the
    # footprint (robot.sensor_height_m below the sensor, along the robot's up axis) enters the
    # fit as points of this height sigma (rough ground under the tyres); the LiDAR's blind disc
    # is then filled by the GP between it and the first ring, with the GP's variance.
    standing_start: bool = True
    contact_sigma_m: float = 0.05
    contact_spacing_m: float = 0.1


@dataclass
class RobotProfile:
    """Footprint, critical values and weights of one robot (Husky by default)."""

    name: RobotName = "husky"
    length_m: float = 0.99
    width_m: float = 0.67
    # LiDAR above the ground under the base (the one mount height: the simulated sensor sits
    # there, and the standing start puts the wheel-contact plane this far below it)
    sensor_height_m: float = 0.6
    footprint_cells: int = 5  # m_delta for flatness and step height (5 x 5 cells = 1 m)
    planner_footprint_cells: int = 3  # m_delta for planner checks
    slope_crit_rad: float = 0.436
    flatness_crit_rad: float = 0.436
    step_crit_m: float = 0.3
    sigma_crit_m: float = 0.15  # uncertainty mask: tau = 1 where sqrt(variance) > sigma_crit
    weight_slope: float = 0.2
    weight_flatness: float = 0.4
    weight_step: float = 0.4
    roll_limit_rad: float = 0.524
    pitch_limit_rad: float = 0.785


@dataclass
class PlannerConfig:
    """RRT* with footprint checks, edge and frontier nodes, sub-goal selection."""

    iterations: int = 1000
    step_m: float = 0.5
    near_radius_m: float = 1.0
    goal_bias: float = 0.05  # share of RRT* samples drawn at the goal (or its sample on the map)
    goal_tolerance_m: float = 0.5
    # Cells with tau above this block a footprint. The authors' 0.3 (env B) and 0.4 (env A) were
    # thresholds on per-map min-max normalised traversability; on gpnav's absolute scale a plane
    # scores (w_slope + w_flatness) slope / slope_crit (its step height is 0), so 0.6 blocks a
    # plane just past the robot's critical slope, in both environments (each with its own crit).
    tau_crit: float = 0.6
    coll_max: int = 3
    traversability_cost: float = 0.0  # weight of the mean tau along an edge, added to 3D length
    # Frontier nodes (sub-goal candidates). "circle": the paper takes the local map as a circle of
    # radius half its width round the robot (Sec. III-D); after the authors' planner, a node within
    # frontier_band_m inside that circle and ahead of the robot (x > frontier_min_x_m in its frame)
    # is a frontier node, and a node beyond the circle is rejected. "square": the paper's literal
    # rule, the node's footprint leaves the (square) map, in every direction.
    frontier_rule: FrontierRule = "circle"
    frontier_band_m: float = 0.5
    frontier_min_x_m: float = -0.25
    alpha_distance: float = 0.8  # sub-goal weight of the distance to the goal (D)
    alpha_edge: float = 0.2  # sub-goal weight of the distance to the map circle (E)
    # Not in the paper: weight of a penalty on sub-goals near where the robot has been (0 = off).
    # Env B's T2 (goal inside a horseshoe ridge) with ground truth, before the looks between
    # plans (trial.rescan_distance_m): 8/10 with 0 (two trials loop back along the ridge), 9/10
    # at 1.10x the oracle's length with 0.3; with the looks, 9/10 at 0 (benchmarks/RESULTS.md).
    alpha_visited: float = 0.0
    visited_radius_m: float = 2.0
    seed: int = 0
    clear_start_footprint: bool = True  # the robot stands there: its own footprint counts as free
    shortcut: bool = True  # greedy shortcut of the final path over feasible straight segments


@dataclass
class ControllerConfig:
    """Polar go-to-goal law of a differential-drive robot, at rate_hz."""

    rate_hz: float = 20.0
    k_rho: float = 1.6
    k_alpha: float = 8.4
    k_beta: float = -1.2
    max_speed_mps: float = 0.7
    max_turn_radps: float = 2.0
    waypoint_tolerance_m: float = 0.25


@dataclass
class LidarConfig:
    """A VLP-16-like spinning LiDAR."""

    beams: int = 16
    vertical_fov_deg: float = 30.0  # beams spread over +-15 deg
    azimuth_samples: int = 1875
    # Rays are cast this far at most (a real VLP-16 reaches 100 m). The map keeps points within
    # preprocess.max_range_m (5 m) horizontally: 6 m covers that up to 0.3 rad of tilt, and the
    # trial casts no ray the map would drop.
    max_range_m: float = 6.0
    min_range_m: float = 0.4
    range_noise_m: float = 0.0  # its height above the ground: robot.sensor_height_m


@dataclass
class TrialConfig:
    """A closed-loop trial in PyBullet: physics, localisation, and when a trial ends."""

    timeout_s: float = 180.0  # simulated seconds
    goal_tolerance_m: float = 0.5
    replan_distance_m: float = 1.4  # replan within this of the path's end (1.8 in A, 1.4 in B)
    stuck_window_s: float = 15.0  # stuck: moved less than stuck_distance_m over this window
    stuck_distance_m: float = 0.25
    max_failed_plans: int = 8  # consecutive plans without a path before "no_path"
    min_replan_interval_s: float = 1.0  # simulated seconds between two planning attempts
    # look again after driving this far since the last scan (m): the path is kept while the new
    # map still clears it, else replanned. The LiDAR maps ground only between its blind disc
    # (2.2 m at 0.6 m mount height) and preprocess.max_range_m (5 m): looks spaced wider leave
    # ground, a pit's rim say, never mapped before the robot is on it. 0 disables (only the
    # methods with a ``look``, gp-rrt, look between plans)
    rescan_distance_m: float = 2.0
    recovery_reverse_s: float = 2.0  # after a failed plan, back up this long before retrying
    recovery_speed_mps: float = 0.3  # 0 disables the recovery
    tip_angle_rad: float = 1.2  # |roll| or |pitch| beyond this (or upside down): tipped over
    physics_hz: float = 120.0  # was 240: same outcomes, half the steps (benchmarks/RESULTS.md)
    # wheels as PyBullet's implicit cylinders (1.4x faster contacts) instead of the convex hulls it
    # makes of the URDF's cylinders; off: they stall turning now and then (2 of 18 manoeuvres)
    implicit_cylinders: bool = False
    settle_s: float = 1.0  # let the robot settle on the ground before the clock starts
    start_jitter_m: float = 0.1  # uniform jitter of the start position (seeded)
    start_jitter_yaw_rad: float = 0.1  # around the heading towards the goal
    lateral_friction: float = 1.0
    rolling_friction: float = 0.01
    spinning_friction: float = 0.01
    # maximum torque of each wheel motor, N m: the wheels are revolute joints, for which the
    # "forces" limit of PyBullet's velocity motor is a torque
    wheel_torque_nm: float = 80.0
    wheel_contact_stiffness: float = 1e6  # N/m; the URDF's soft 3e4 lets wheels sink and jam
    wheel_contact_damping: float = 1e4  # N s/m
    wheel_axial_friction_scale: float = 0.3  # friction along the axle, as a share of lateral:
    # skid-steer tyres slip sideways; with 1.0 a Husky cannot turn in place (measured)
    localization: LocalizationMode = "gt"  # gt (ground truth) | noisy (drift and noise, ALOAM)
    drift_xy_m_per_sqrt_m: float = 0.05  # random-walk drift of x and y per sqrt(m) travelled
    drift_yaw_rad_per_sqrt_m: float = 0.005
    noise_xy_m: float = 0.02  # white noise on each pose estimate
    noise_yaw_rad: float = 0.005
    imu_noise_rad: float = 0.002  # white noise on roll and pitch


@dataclass
class BaselineConfig:
    """The comparison methods of ``gpnav trial --method`` (gpnav/evaluation/baselines.py)."""

    statistic: CellStatistic = "mean"  # mean | max of a cell's points (grid-rrt, putn-like)
    memory_scans: int = 20  # grid-rrt fuses its last scans through the pose estimate; 1: one scan
    fill_cells: int = 3  # grid-rrt, putn-like: gaps of observed ground up to 2x this (cells) filled
    init_radius_m: float = 3.0  # grid-rrt, putn-like, first scan: blind zone = ground under robot
    global_resolution_m: float = 0.2  # putn-like: cell of the global map over the terrain extent
    plane_window_cells: int = 5  # putn-like: plane-fitting window (odd)
    min_plane_cells: int = 6  # putn-like: fewer observed cells in the window: the cell is unknown
    roughness_crit_m: float = 0.1  # putn-like: RMS residual of the plane; beyond: untraversable
    sparsity_crit: float = 1.0  # putn-like: share of unobserved cells in the window
    weight_inclination: float = 0.4  # putn-like weights of plane inclination (vs slope_crit_rad),
    weight_roughness: float = 0.4  # roughness and sparsity in its traversability
    weight_sparsity: float = 0.2
    horizon_m: float = 4.0  # putn-like follows this much of its global path, then replans


@dataclass
class GpnavConfig:
    """Everything gpnav can be configured with."""

    preprocess: PreprocessConfig = field(default_factory=PreprocessConfig)
    grid: GridConfig = field(default_factory=GridConfig)
    sgp: SGPConfig = field(default_factory=SGPConfig)
    robot: RobotProfile = field(default_factory=RobotProfile)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    lidar: LidarConfig = field(default_factory=LidarConfig)
    trial: TrialConfig = field(default_factory=TrialConfig)
    baselines: BaselineConfig = field(default_factory=BaselineConfig)


ROBOT_PROFILES: dict[str, dict[str, Any]] = {
    "husky": {},
    "jackal": {
        "name": "jackal",
        "length_m": 0.508,
        "width_m": 0.430,
        "sensor_height_m": 0.45,
        "footprint_cells": 3,
        "planner_footprint_cells": 3,
        "slope_crit_rad": 0.35,
        "flatness_crit_rad": 0.35,
        "step_crit_m": 0.12,
        "roll_limit_rad": 0.45,
        "pitch_limit_rad": 0.6,
    },
}


@dataclass(frozen=True)
class Limit:
    """The allowed range of one numeric setting: ``low`` <(=) value <= ``high``."""

    low: float
    high: float
    low_open: bool = False  # True: the value must be strictly above ``low``

    def describe(self) -> str:
        return f"{'>' if self.low_open else '>='} {_num(self.low)} and <= {_num(self.high)}"

    def holds(self, value: float) -> bool:
        if isinstance(value, float) and not math.isfinite(value):
            return False
        above = value > self.low if self.low_open else value >= self.low
        return above and value <= self.high


def _num(value: float) -> str:
    return str(int(value)) if float(value).is_integer() and abs(value) < 1e15 else f"{value:.6g}"


def _pos(high: float) -> Limit:
    return Limit(0.0, high, low_open=True)


def _nonneg(high: float) -> Limit:
    return Limit(0.0, high)


PI = math.pi
MAX_SEED = 2**32 - 1  # numpy's seed range
MAX_GRID_CELLS = 2000  # cells along one side of the local map (4 million cells at most)
MAX_RAYS = 10_000_000  # lidar.beams x lidar.azimuth_samples

# Every numeric setting, section.key -> its range. A number outside (or NaN, inf) is refused when
# the configuration loads, with the limit in the message; test_config checks the table is complete.
LIMITS: dict[str, Limit] = {
    "preprocess.min_range_m": _nonneg(1e4),
    "preprocess.max_range_m": _pos(1e4),
    "preprocess.margin_m": _nonneg(1e3),
    "preprocess.z_min_m": Limit(-1e4, 1e4),
    "preprocess.z_max_m": Limit(-1e4, 1e4),
    "preprocess.voxel_size_m": _nonneg(10.0),
    "preprocess.outlier_neighbours": _nonneg(1000),
    "preprocess.outlier_std_ratio": _pos(100.0),
    "preprocess.memory_scans": _nonneg(100),
    "preprocess.no_return_range_m": _pos(1e4),
    "preprocess.unseen_gap_m": _nonneg(1e3),
    "grid.width_m": _pos(1e4),
    "grid.height_m": _pos(1e4),
    "grid.resolution_m": _pos(100.0),
    "sgp.inducing_points": Limit(4, 5000),
    "sgp.max_points": _nonneg(1_000_000),
    "sgp.iterations": _nonneg(100_000),
    "sgp.warm_iterations": _nonneg(100_000),
    "sgp.tolerance_grad": _nonneg(1e3),
    "sgp.tolerance_change": _nonneg(1e3),
    "sgp.initial_lengthscale_m": _pos(1e3),
    "sgp.min_noise_m2": _pos(1.0),
    "sgp.min_lengthscale_m": _pos(100.0),
    "sgp.min_outputscale_m2": _nonneg(1e3),
    "sgp.jitter": _nonneg(1.0),
    "sgp.min_points": Limit(1, 1_000_000),
    "sgp.seed": _nonneg(MAX_SEED),
    "sgp.torch_threads": _nonneg(256),
    "sgp.point_sigma_m": _pos(100.0),
    "sgp.extrapolation_slope_factor": _nonneg(100.0),
    "sgp.truncation_spreads": _nonneg(100.0),
    "sgp.roughness_prior_points": _nonneg(1e9),
    "sgp.roughness_range_m": _pos(100.0),  # a dense 0.5 m grid of 2 x this a side
    "sgp.contact_sigma_m": _pos(100.0),
    "sgp.contact_spacing_m": Limit(0.01, 10.0),
    "robot.length_m": _pos(100.0),
    "robot.width_m": _pos(100.0),
    "robot.sensor_height_m": _nonneg(100.0),
    "robot.footprint_cells": Limit(1, 101),
    "robot.planner_footprint_cells": Limit(1, 101),
    "robot.slope_crit_rad": _pos(PI / 2),
    "robot.flatness_crit_rad": _pos(PI / 2),
    "robot.step_crit_m": _pos(100.0),
    "robot.sigma_crit_m": _pos(100.0),
    "robot.weight_slope": _nonneg(1.0),
    "robot.weight_flatness": _nonneg(1.0),
    "robot.weight_step": _nonneg(1.0),
    "robot.roll_limit_rad": _pos(PI),
    "robot.pitch_limit_rad": _pos(PI),
    "planner.iterations": _nonneg(1_000_000),
    "planner.step_m": _pos(100.0),
    "planner.near_radius_m": _pos(1e3),
    "planner.goal_bias": _nonneg(1.0),
    "planner.goal_tolerance_m": _pos(100.0),
    "planner.tau_crit": _nonneg(1.0),
    "planner.coll_max": _nonneg(1000),
    "planner.traversability_cost": _nonneg(1e3),
    "planner.alpha_distance": _nonneg(1e3),
    "planner.alpha_edge": _nonneg(1e3),
    "planner.alpha_visited": _nonneg(1e3),
    "planner.visited_radius_m": _nonneg(1e3),
    "planner.seed": _nonneg(MAX_SEED),
    "planner.frontier_band_m": _pos(1e3),
    "planner.frontier_min_x_m": Limit(-1e3, 1e3),
    "controller.rate_hz": _pos(1e4),
    "controller.k_rho": _pos(1e3),
    "controller.k_alpha": _pos(1e3),
    "controller.k_beta": Limit(-1e3, 1e3),
    "controller.max_speed_mps": _pos(100.0),
    "controller.max_turn_radps": _pos(100.0),
    "controller.waypoint_tolerance_m": _pos(100.0),
    "lidar.beams": Limit(1, 1024),
    "lidar.vertical_fov_deg": _nonneg(180.0),
    "lidar.azimuth_samples": Limit(1, 100_000),
    "lidar.max_range_m": _pos(1e4),
    "lidar.min_range_m": _nonneg(1e4),
    "lidar.range_noise_m": _nonneg(100.0),
    "trial.timeout_s": _pos(86_400.0),
    "trial.goal_tolerance_m": _pos(100.0),
    "trial.replan_distance_m": _nonneg(1e3),
    "trial.stuck_window_s": _pos(86_400.0),
    "trial.stuck_distance_m": _nonneg(100.0),
    "trial.max_failed_plans": Limit(1, 10_000),
    "trial.min_replan_interval_s": _nonneg(3600.0),
    "trial.rescan_distance_m": _nonneg(1e3),
    "trial.recovery_reverse_s": _nonneg(3600.0),
    "trial.recovery_speed_mps": _nonneg(100.0),
    "trial.tip_angle_rad": _pos(PI),
    "trial.physics_hz": Limit(1.0, 1e4),
    "trial.settle_s": _nonneg(3600.0),
    "trial.start_jitter_m": _nonneg(100.0),
    "trial.start_jitter_yaw_rad": _nonneg(PI),
    "trial.lateral_friction": _nonneg(100.0),
    "trial.rolling_friction": _nonneg(100.0),
    "trial.spinning_friction": _nonneg(100.0),
    "trial.wheel_torque_nm": _pos(1e6),
    "trial.wheel_contact_stiffness": _pos(1e12),
    "trial.wheel_contact_damping": _nonneg(1e12),
    "trial.wheel_axial_friction_scale": _nonneg(10.0),
    "trial.drift_xy_m_per_sqrt_m": _nonneg(100.0),
    "trial.drift_yaw_rad_per_sqrt_m": _nonneg(PI),
    "trial.noise_xy_m": _nonneg(100.0),
    "trial.noise_yaw_rad": _nonneg(PI),
    "trial.imu_noise_rad": _nonneg(PI),
    "baselines.memory_scans": Limit(1, 1000),
    "baselines.fill_cells": _nonneg(100),
    "baselines.init_radius_m": _nonneg(1e3),
    "baselines.global_resolution_m": _pos(100.0),
    "baselines.plane_window_cells": Limit(3, 101),
    "baselines.min_plane_cells": Limit(1, 10_000),
    "baselines.roughness_crit_m": _pos(100.0),
    "baselines.sparsity_crit": _nonneg(1.0),
    "baselines.weight_inclination": _nonneg(1.0),
    "baselines.weight_roughness": _nonneg(1.0),
    "baselines.weight_sparsity": _nonneg(1.0),
    "baselines.horizon_m": _pos(1e4),
}


def _ordered(cfg: GpnavConfig, low: str, high: str) -> None:
    a, b = (getattr(getattr(cfg, k.split(".")[0]), k.split(".")[1]) for k in (low, high))
    if not a < b:
        raise ConfigError(f"config.{low} ({a:g}) must be below config.{high} ({b:g})")


def validate(cfg: GpnavConfig) -> GpnavConfig:
    """Check every numeric setting against ``LIMITS`` and the few that depend on each other.

    Raises ``ConfigError`` naming the key, the value and the limit; returns ``cfg``.
    """
    for key, limit in LIMITS.items():
        section, name = key.split(".")
        value = getattr(getattr(cfg, section), name)
        if not limit.holds(value):
            raise ConfigError(f"config.{key}: must be {limit.describe()}, got {value!r}")
    _ordered(cfg, "preprocess.min_range_m", "preprocess.max_range_m")
    _ordered(cfg, "preprocess.z_min_m", "preprocess.z_max_m")
    _ordered(cfg, "lidar.min_range_m", "lidar.max_range_m")
    g = cfg.grid
    for side in ("width_m", "height_m"):
        cells = getattr(g, side) / g.resolution_m
        if not 2 <= round(cells) <= MAX_GRID_CELLS:
            raise ConfigError(
                f"config.grid.{side} / grid.resolution_m: the local map must be 2 to "
                f"{MAX_GRID_CELLS} cells a side, got {cells:.6g}"
            )
    window = cfg.baselines.plane_window_cells
    if window % 2 == 0:
        raise ConfigError(f"config.baselines.plane_window_cells: must be odd, got {window}")
    rays = cfg.lidar.beams * cfg.lidar.azimuth_samples
    if rays > MAX_RAYS:
        raise ConfigError(
            f"config.lidar.beams x lidar.azimuth_samples: at most {MAX_RAYS:,} rays, got {rays:,}"
        )
    return cfg


def _field_types(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _coerce(value: Any, tp: Any, where: str) -> Any:
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a table, got {value!r}")
        return from_dict(tp, value, where)
    if origin is Literal:
        choices = typing.get_args(tp)
        if not isinstance(value, str) or value not in choices:
            raise ConfigError(f"{where}: must be one of {', '.join(choices)}, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        try:
            return float(value)
        except OverflowError:
            raise ConfigError(f"{where}: number out of range, got {value!r}") from None
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _coerce(value, args[0], where)
    if origin in (list, tuple):
        return origin(value)
    return value


def from_dict(cls: type, data: dict[str, Any], where: str = "config") -> Any:
    """Build dataclass ``cls`` from ``data``, rejecting unknown keys."""
    types_ = _field_types(cls)
    unknown = sorted((k for k in data if k not in types_), key=repr)
    if unknown:
        raise ConfigError(
            f"{where}: unknown key {unknown[0]!r} (known: {', '.join(sorted(types_))})"
        )
    kwargs = {k: _coerce(v, types_[k], f"{where}.{k}") for k, v in data.items()}
    return cls(**kwargs)


def merge(base: Any, overrides: dict[str, Any], where: str = "config") -> Any:
    """A copy of dataclass ``base`` with nested ``overrides`` applied (unknown keys rejected)."""
    types_ = _field_types(type(base))
    changes: dict[str, Any] = {}
    for key, value in overrides.items():
        if not isinstance(key, str) or key not in types_:
            raise ConfigError(f"{where}: unknown key {key!r} (known: {', '.join(sorted(types_))})")
        current = getattr(base, key)
        if dataclasses.is_dataclass(current) and isinstance(value, dict):
            changes[key] = merge(current, value, f"{where}.{key}")
        else:
            changes[key] = _coerce(value, types_[key], f"{where}.{key}")
    return dataclasses.replace(base, **changes)


def robot_profile(name: str) -> RobotProfile:
    """The named robot profile (``husky`` or ``jackal``)."""
    if name not in ROBOT_PROFILES:
        raise ConfigError(f"unknown robot profile {name!r} (known: {', '.join(ROBOT_PROFILES)})")
    return merge(RobotProfile(), ROBOT_PROFILES[name], "robot")


def read_config_file(path: str | Path) -> dict[str, Any]:
    """Parse a YAML or TOML file into a plain dict."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such configuration file")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror or exc})") from None
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".yaml", ".yml"):
        raise ConfigError(f"{path}: configuration must be .yaml, .yml or .toml")
    import yaml

    try:
        data = tomllib.loads(text) if suffix == ".toml" else yaml.safe_load(text) or {}
    except (tomllib.TOMLDecodeError, yaml.YAMLError, ValueError, RecursionError) as exc:
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise ConfigError(f"{path}: cannot parse: {first}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a table")
    return data


def load_config(
    path: str | Path | None = None,
    overrides: dict[str, Any] | None = None,
    base: GpnavConfig | None = None,
) -> GpnavConfig:
    """Defaults, then the robot profile named in the file (``robot.name``), then the file, then
    ``overrides`` (from flags); every value checked (``validate``)."""
    cfg = base if base is not None else GpnavConfig()
    layers = [read_config_file(path)] if path is not None else []
    if overrides:
        layers.append(overrides)
    for layer in layers:
        robot = layer.get("robot")
        if isinstance(robot, dict) and "name" in robot:
            name = _coerce(robot["name"], RobotName, "config.robot.name")
            cfg = dataclasses.replace(cfg, robot=robot_profile(name))
        cfg = merge(cfg, layer)
    return validate(cfg)


def to_dict(cfg: Any) -> dict[str, Any]:
    """The configuration as a plain dict, for JSON outputs."""
    return dataclasses.asdict(cfg)
