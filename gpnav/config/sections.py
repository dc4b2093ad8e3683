"""The configuration's sections: one dataclass a stage, nested in ``GpnavConfig``.

Each field carries its default and, for a number, its range (``number``); the string beneath a
field says what it means. docs/configuration.md is generated from both
(``gpnav.config.reference``).
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass, field
from typing import Literal

from gpnav.config.fields import MAX_SEED, PI, Limit, nonneg, number, positive

# The choices a string setting can take, checked when the configuration loads.
Kernel = Literal["se", "matern32", "matern52", "rq"]
MeanFunction = Literal["linear", "constant"]
RobotName = Literal["husky", "jackal"]
CellStatistic = Literal["mean", "max"]
LocalizationMode = Literal["gt", "noisy"]
FrontierRule = Literal["circle", "square"]
SubgoalRule = Literal["paper", "cost_to_go"]


@dataclass
class PreprocessConfig:
    """Levelling and cropping of a scan before the GP fit (Open3D)."""

    level: bool = True
    """Rotate by roll and pitch so z is along gravity; yaw stays in the sensor frame."""
    min_range_m: float = number(0.6, nonneg(1e4))
    """Points nearer are dropped (the robot's body)."""
    max_range_m: float = number(5.0, positive(1e4))
    """Points used: those within this of the sensor."""
    range_3d: bool = False
    """Range band on 3D distance; false: horizontal distance after levelling."""
    crop_to_map: bool = True
    """Also crop to the local-map box (with margin_m)."""
    margin_m: float = number(0.4, nonneg(1e3))
    """Margin round the local-map box of the crop."""
    z_min_m: float = number(-5.0, Limit(-1e4, 1e4))
    """Crop band on levelled z, from the sensor."""
    z_max_m: float = number(3.0, Limit(-1e4, 1e4))
    """Top of the crop band on levelled z."""
    voxel_size_m: float = number(0.1, nonneg(10.0))
    """Voxel down-sampling; 0 disables it."""
    outlier_neighbours: int = number(0, nonneg(1000))
    """Neighbours of statistical outlier removal; 0 disables it."""
    outlier_std_ratio: float = number(2.0, positive(100.0))
    """Outlier removal: standard deviations beyond which a point goes."""
    memory_scans: int = number(3, nonneg(100))
    """Fill the cells the current scan leaves empty (the blind disc around the robot, shadows)
    with the levelled points of the last N scans, moved by their poses (gpnav.mapping.memory): the
    maps' scans, and in a trial the scans between them (trial.memory_scan_distance_m); 0 off.
    More (5, 12) hold older points that let the robot circle env B's horseshoe (docs/paths.md)."""
    negative_obstacles: bool = True
    """Negative obstacles (gpnav.traversability.negative_obstacles): every ray bounds the ground
    it passed over; a beam without a return (found from the LiDAR's ring pattern) went at least
    no_return_range_m (horizontal) without meeting the ground."""
    no_return_range_m: float = number(5.0, positive(1e4))
    """How far a beam without a return went without meeting the ground."""
    unseen_gap_m: float = number(0.5, nonneg(1e3))
    """Inside the blind disc (per direction: pitch and roll move its edge) only the remembered
    scans know the ground: once the memory holds an earlier scan, a cell there farther than this
    from every observed cell is unseen ground (a ditch can hide in it), untraversable with the
    unobserved cells within this of it and a cell around; not remembered; 0 off. At 0.4 the
    detours grow longer; at 0.6 a 1.2 m ditch slips through."""
    unseen_reach: bool = False
    """Not in the paper: unseen ground that joins a drop (the part of a ditch the blind disc
    hides) keeps a robot as far off as the drop does (half its diagonal and a cell); other
    unseen ground, and all of it when false, a cell. With planner.subgoal_rule cost_to_go,
    without it a robot follows a ditch's hidden end until a wheel drops in (docs/paths.md)."""


@dataclass
class GridConfig:
    """The local map: width x height in metres at a resolution, centred on the robot."""

    width_m: float = number(10.0, positive(1e4))
    """Side of the local map along x."""
    height_m: float = number(10.0, positive(1e4))
    """Side of the local map along y."""
    resolution_m: float = number(0.2, positive(100.0))
    """Side of one cell."""


@dataclass
class SGPConfig:
    """Sparse GP elevation model (GPyTorch SGPR kernels and likelihood, collapsed bound, BFGS)."""

    kernel: Kernel = "se"
    """Covariance function of the GP."""
    mean: MeanFunction = "linear"
    """Mean function: linear (a learned plane: tilted ground, no rim) or constant."""
    inducing_points: int = number(100, Limit(4, 5000))
    """Inducing points of the sparse GP, chosen by measured accuracy and time
    (benchmarks/bench_map.py)."""
    max_points: int = number(800, nonneg(1_000_000))
    """Random subset used for the fit (seeded); 0 uses all. Fewer map the rugged scan sets as
    accurately in less time, but time out on the pits benchmark."""
    iterations: int = number(60, nonneg(100_000))
    """BFGS iterations on the collapsed bound (the mean profiled out) on a cold start; the fit
    stops earlier at convergence (tolerance_grad, tolerance_change)."""
    warm_iterations: int = number(6, nonneg(100_000))
    """BFGS iterations from the previous frame's values and curvature."""
    tolerance_grad: float = number(1e-3, nonneg(1e3))
    """Convergence: the gradient over the log values, per point (nats)."""
    tolerance_change: float = number(1e-4, nonneg(1e3))
    """Convergence: the next step's predicted gain, once the last step's gain matched its
    prediction, per point (nats: 0.004 % of a bound of ~2.5 nats; bench_map.py
    --convergence)."""
    warm_tolerance_change: float = number(3e-3, nonneg(1e3))
    """Convergence of a warm fit: the next step's predicted gain per point (nats, of a bound of
    about 2.5-4 nats a point) by the last frame's curvature, from the first step; the last
    values stand with their posterior when the new points move the optimum less. Chosen by the
    map's accuracy and time (bench_map.py --accuracy, docs/speed.md)."""
    initial_lengthscale_m: float = number(1.0, positive(1e3))
    """Lengthscale of a cold start."""
    min_noise_m2: float = number(1e-6, positive(1.0))
    """Floor of the likelihood's noise variance."""
    min_lengthscale_m: float = number(0.1, positive(100.0))
    """Floor of the lengthscale."""
    min_outputscale_m2: float = number(1e-5, nonneg(1e3))
    """A numerical floor only: the scale is learned from data."""
    jitter: float = number(1e-6, nonneg(1.0))
    """Added to the diagonal before a Cholesky factor."""
    min_points: int = number(20, Limit(1, 1_000_000))
    """Fewer finite points than this cannot be fitted."""
    seed: int = number(0, nonneg(MAX_SEED))
    """Seed of the point subset and inducing points."""
    torch_threads: int = number(1, nonneg(256))
    """Torch and BLAS (NumPy's and SciPy's OpenBLAS) threads during fit and predict (restored
    after); 0 keeps both as they are. The matrices are small: one thread is fastest, and the map
    step's other threads use a second core."""
    fuse_cells: bool = True
    """Per-cell evidence fused with the GP: a cell holding points takes the precision-weighted
    mean of the GP's prediction (latent variance + noise) and the mean of its points (their
    spread / count, at least point_sigma_m per point); cells without points use the GP alone."""
    point_sigma_m: float = number(0.02, positive(100.0))
    """Least height sigma of one point when fused."""
    extrapolation_slope_factor: float = number(1.0, nonneg(100.0))
    """Unobserved cells: the ground beyond the last cell seen may go on at the slope seen there,
    in any direction, so its height's variance gains (factor * |slope| * d)^2, d the distance to
    the nearest observed cell (gpnav.mapping.fusion.extrapolation_variance); 0 leaves the GP's
    variance alone."""
    truncation_spreads: float = number(2.0, nonneg(100.0))
    """Unobserved cells under a sight line (the ground there lies below the lowest ray that
    passed over it): the expected height (the elevation layer) is the mean of the height's
    predictive distribution, lowered to the bound, truncated at it, with its sigma at most this
    many times the spread of the heights the scan saw about the GP's mean
    (gpnav.mapping.fusion.truncated_mean); 0: only lowered."""
    cap_behind_returns: bool = True
    """Unobserved cells that no ray passed over (every ray of their direction met something in
    front): their expected height (the elevation layer, not the surface the traversability
    features see) no higher than the highest of those returns (gpnav.mapping.fusion)."""
    below_level_mean: bool = True
    """Cells the scan missed (within the range its points are kept): their expected height (the
    elevation layer) no higher than the same GP's posterior mean about the best constant mean
    (gpnav.mapping.sgp.Prediction), nor below where their bounding ray landed: far from its
    points the learned plane carries the rise of the ground the scan saw on into ground it
    missed, which lies lower; where the points decide, the two agree
    (gpnav.mapping.fusion.below_level_mean)."""
    roughness_prior_points: float = number(150.0, nonneg(1e9))
    """Cells the scan missed: the output scale a scan with few points near the robot learns (on
    a knob or a crest, the ground falls away below the beams) is learned from little. Their
    variance is scaled by the output scale shrunk towards the roughness of the whole scan (the
    variance of its returns within roughness_range_m, binned to 0.5 m, about their plane) with
    this weight in points (gpnav.mapping.fusion.hidden_variance_scale); 0 off."""
    roughness_range_m: float = number(12.0, positive(100.0))
    """Returns within this enter the scan's roughness (a dense 0.5 m grid of twice it a
    side)."""
    standing_start: bool = True
    """The wheels stand on the ground, so the wheel-contact plane under the footprint
    (robot.sensor_height_m below the sensor, along the robot's up axis) enters the fit as points
    of contact_sigma_m (rough ground under the tyres); the LiDAR's blind disc is then filled by
    the GP between it and the first ring, with the GP's variance."""
    contact_sigma_m: float = number(0.05, positive(100.0))
    """Height sigma of the standing start's contact points."""
    contact_spacing_m: float = number(0.1, Limit(0.01, 10.0))
    """Spacing of the standing start's contact points."""


@dataclass
class RobotProfile:
    """Footprint, critical values and weights of one robot (Husky by default)."""

    name: RobotName = "husky"
    """The profile the other values start from."""
    length_m: float = number(0.99, positive(100.0))
    """Length of the footprint."""
    width_m: float = number(0.67, positive(100.0))
    """Width of the footprint."""
    sensor_height_m: float = number(0.6, nonneg(100.0))
    """LiDAR above the ground under the base (the one mount height: the simulated sensor sits
    there, and the standing start puts the wheel-contact plane this far below it)."""
    footprint_cells: int = number(5, Limit(1, 101))
    """m_delta, the footprint window (cells a side) of flatness and step height (5 x 5 = 1 m)."""
    planner_footprint_cells: int = number(3, Limit(1, 101))
    """m_delta of the planner's footprint checks (cells a side)."""
    slope_crit_rad: float = number(0.436, positive(PI / 2))
    """Critical slope."""
    flatness_crit_rad: float = number(0.436, positive(PI / 2))
    """Critical flatness."""
    step_crit_m: float = number(0.3, positive(100.0))
    """Critical step height."""
    sigma_crit_m: float = number(0.15, positive(100.0))
    """Uncertainty mask: tau = 1 where sqrt(variance) > sigma_crit."""
    weight_slope: float = number(0.2, nonneg(1.0))
    """Weight of slope in traversability."""
    weight_flatness: float = number(0.4, nonneg(1.0))
    """Weight of flatness in traversability."""
    weight_step: float = number(0.4, nonneg(1.0))
    """Weight of step height in traversability."""
    roll_limit_rad: float = number(0.524, positive(PI))
    """Roll the robot can stand (the reports' attitude figures mark it)."""
    pitch_limit_rad: float = number(0.785, positive(PI))
    """Pitch the robot can stand (the reports' attitude figures mark it)."""


@dataclass
class PlannerConfig:
    """RRT* with footprint checks, edge and frontier nodes, sub-goal selection.

    The rules and their symbols (m_delta, n_coll, V_E, V_F) are gpnav.planning.rrt_star's.
    """

    iterations: int = number(1000, nonneg(1_000_000))
    """RRT* iterations (samples) a plan."""
    step_m: float = number(0.5, positive(100.0))
    """Longest edge a new node is steered along."""
    near_radius_m: float = number(1.0, positive(1e3))
    """Largest radius of the near nodes a new node chooses its parent from and rewires; the
    radius shrinks as the tree grows, r_n = min(near_radius_m, gamma sqrt(log n / n))."""
    goal_bias: float = number(0.05, nonneg(1.0))
    """Share of RRT* samples drawn at the goal (or its sample on the map)."""
    goal_tolerance_m: float = number(0.5, positive(100.0))
    """A node this near the goal reaches it."""
    tau_crit: float = number(0.6, nonneg(1.0))
    """Cells with tau above this block a footprint. The authors' 0.3 (env B) and 0.4 (env A)
    were thresholds on per-map min-max normalised traversability; on gpnav's absolute scale a
    plane scores (w_slope + w_flatness) slope / slope_crit (its step height is 0), so 0.6 blocks
    a plane just past the robot's critical slope, in both environments (each with its own
    crit)."""
    coll_max: int = number(3, nonneg(1000))
    """Along a new edge, a footprint holding more blocked cells (tau > tau_crit) than this makes
    an edge node there; fewer, but some, reject the new node."""
    traversability_cost: float = number(0.0, nonneg(1e3))
    """Weight of the mean tau along an edge, added to 3D length."""
    frontier_rule: FrontierRule = "circle"
    """Frontier nodes (sub-goal candidates). circle: the paper takes the local map as a circle
    of radius half its width round the robot (Sec. III-D); after the authors' planner, a node
    within frontier_band_m inside that circle and ahead of the robot (x > frontier_min_x_m in
    its frame) is a frontier node, and a node beyond the circle is rejected. square: the paper's
    literal rule, the node's footprint leaves the (square) map, in every direction."""
    frontier_band_m: float = number(0.5, positive(1e3))
    """Circle rule: width of the band of frontier nodes inside the circle."""
    frontier_min_x_m: float = number(-0.25, Limit(-1e3, 1e3))
    """Circle rule: frontier nodes lie ahead of this x (robot frame)."""
    subgoal_rule: SubgoalRule = "paper"
    """Sub-goal among the frontier nodes. paper: g* = argmin alpha_distance D + alpha_edge E
    (Sec. III-D), whose E term turns a sub-goal up to 25 deg off a clear way to the goal.
    cost_to_go (not in the paper): the least tree cost to the node plus its remaining distance
    to the goal, round the blocked ground the robot has mapped on the way
    (gpnav.planning.cost_to_go). With preprocess.unseen_reach and trial.memory_scan_distance_m
    0.5 it drives shorter, but it leads a robot straight past a pit whose near rim the first
    scan's blind disc hides (docs/paths.md), so it is not the default."""
    alpha_distance: float = number(0.8, nonneg(1e3))
    """Sub-goal weight of the distance to the goal (D)."""
    alpha_edge: float = number(0.2, nonneg(1e3))
    """Sub-goal weight of the distance to the map circle (E)."""
    alpha_visited: float = number(0.0, nonneg(1e3))
    """Not in the paper: weight of a penalty on sub-goals near where the robot has been (0 off);
    with the looks between plans (trial.rescan_distance_m), 0 does as well in env B
    (benchmarks/RESULTS.md)."""
    visited_radius_m: float = number(2.0, nonneg(1e3))
    """The visited penalty counts the poses within this of a sub-goal."""
    seed: int = number(0, nonneg(MAX_SEED))
    """Seed of the RRT* samples."""
    clear_start_footprint: bool = True
    """The robot stands there: its own footprint counts as free."""
    shortcut: bool = True
    """Greedy shortcut of the final path over feasible straight segments."""


@dataclass
class ControllerConfig:
    """Polar go-to-goal law of a differential-drive robot, at rate_hz."""

    rate_hz: float = number(20.0, positive(1e4))
    """Control rate."""
    k_rho: float = number(1.6, positive(1e3))
    """Gain on the distance to the waypoint."""
    k_alpha: float = number(8.4, positive(1e3))
    """Gain on the bearing of the waypoint."""
    k_beta: float = number(-1.2, Limit(-1e3, 1e3))
    """Gain on the heading error at the waypoint."""
    max_speed_mps: float = number(0.7, positive(100.0))
    """Forward speed at most."""
    max_turn_radps: float = number(2.0, positive(100.0))
    """Turn rate at most."""
    waypoint_tolerance_m: float = number(0.25, positive(100.0))
    """A waypoint this near is reached."""


@dataclass
class LidarConfig:
    """A VLP-16-like spinning LiDAR (its height above the ground: robot.sensor_height_m)."""

    beams: int = number(16, Limit(1, 1024))
    """Beams (rings) of the LiDAR."""
    vertical_fov_deg: float = number(30.0, nonneg(180.0))
    """Beams spread over +-half this."""
    azimuth_samples: int = number(1875, Limit(1, 100_000))
    """Rays of each beam a turn."""
    max_range_m: float = number(6.0, positive(1e4))
    """Rays are cast this far at most (a real VLP-16 reaches 100 m). The map keeps points within
    preprocess.max_range_m (5 m) horizontally: 6 m covers that up to 0.3 rad of tilt, and the
    trial casts no ray the map would drop."""
    min_range_m: float = number(0.4, nonneg(1e4))
    """Nearer returns are dropped."""
    range_noise_m: float = number(0.0, nonneg(100.0))
    """Sigma of the range noise."""


@dataclass
class TrialConfig:
    """A closed-loop trial in PyBullet: physics, localisation, and when a trial ends.

    A trial ends at the goal, tipped over, stuck, after max_failed_plans plans in a row without a
    path, or at timeout_s (gpnav.evaluation.trial gives every end reason).
    """

    timeout_s: float = number(180.0, positive(86_400.0))
    """Simulated seconds a trial may take."""
    goal_tolerance_m: float = number(0.5, positive(100.0))
    """The goal is reached within this."""
    replan_distance_m: float = number(1.4, nonneg(1e3))
    """Replan within this of the path's end (1.8 in A, 1.4 in B)."""
    stuck_window_s: float = number(15.0, positive(86_400.0))
    """Stuck: moved less than stuck_distance_m over this window."""
    stuck_distance_m: float = number(0.25, nonneg(100.0))
    """Stuck: moved less than this over stuck_window_s."""
    max_failed_plans: int = number(8, Limit(1, 10_000))
    """Consecutive plans without a path before no_path."""
    min_replan_interval_s: float = number(1.0, nonneg(3600.0))
    """Simulated seconds between two planning attempts."""
    rescan_distance_m: float = number(2.0, nonneg(1e3))
    """Look again after driving this far since the last scan: the path is kept while the new map
    still clears it, else replanned. The LiDAR maps ground only between its blind disc (2.2 m at
    0.6 m mount height) and preprocess.max_range_m (5 m): looks spaced wider leave ground, a
    pit's rim say, never mapped before the robot is on it. 0 disables (only the methods with a
    look, gp-rrt, look between plans)."""
    memory_scan_distance_m: float = number(0.0, nonneg(1e3))
    """Not in the paper: between maps, a scan every this many metres driven for the point
    memory only (preprocess.memory_scans; no map, no plan), as a spinning LiDAR scans all the
    time: the ground a map's blind disc holds is then seen from 2-3 m, between dense rings, not
    only from where the last map was made, between rings up to 1 m apart that leave unseen
    ground (preprocess.unseen_gap_m) to drive round. 0: off (docs/paths.md has what 0.5 does)."""
    recovery_reverse_s: float = number(2.0, nonneg(3600.0))
    """After a failed plan, back up this long before retrying."""
    recovery_speed_mps: float = number(0.3, nonneg(100.0))
    """Speed of the back-up; 0 disables the recovery."""
    tip_angle_rad: float = number(1.2, positive(PI))
    """|roll| or |pitch| beyond this (or upside down): tipped over."""
    physics_hz: float = number(120.0, Limit(1.0, 1e4))
    """Physics steps a second (240 gives the same outcomes in twice the steps)."""
    implicit_cylinders: bool = False
    """Wheels as PyBullet's implicit cylinders (faster contacts) instead of the convex hulls it
    makes of the URDF's cylinders; off: they stall turning now and then."""
    settle_s: float = number(1.0, nonneg(3600.0))
    """Let the robot settle on the ground before the clock starts."""
    start_jitter_m: float = number(0.1, nonneg(100.0))
    """Uniform jitter of the start position (seeded)."""
    start_jitter_yaw_rad: float = number(0.1, nonneg(PI))
    """Uniform jitter of the start heading, round the bearing of the goal."""
    lateral_friction: float = number(1.0, nonneg(100.0))
    """PyBullet friction of the wheels."""
    rolling_friction: float = number(0.01, nonneg(100.0))
    """PyBullet rolling friction."""
    spinning_friction: float = number(0.01, nonneg(100.0))
    """PyBullet spinning friction."""
    wheel_torque_nm: float = number(80.0, positive(1e6))
    """Maximum torque of each wheel motor (N m): the wheels are revolute joints, for which the
    forces limit of PyBullet's velocity motor is a torque."""
    wheel_contact_stiffness: float = number(1e6, positive(1e12))
    """Contact stiffness of the wheels (N/m); the URDF's soft 3e4 lets them sink and jam."""
    wheel_contact_damping: float = number(1e4, nonneg(1e12))
    """Contact damping of the wheels (N s/m)."""
    wheel_axial_friction_scale: float = number(0.3, nonneg(10.0))
    """Friction along the axle, as a share of lateral: skid-steer tyres slip sideways; with 1.0
    a Husky cannot turn in place."""
    localization: LocalizationMode = "gt"
    """gt (ground truth) or noisy (drift and noise, as ALOAM's)."""
    drift_xy_m_per_sqrt_m: float = number(0.05, nonneg(100.0))
    """Random-walk drift of x and y per sqrt(m) travelled."""
    drift_yaw_rad_per_sqrt_m: float = number(0.005, nonneg(PI))
    """Random-walk drift of yaw per sqrt(m) travelled."""
    noise_xy_m: float = number(0.02, nonneg(100.0))
    """White noise on x and y of each pose estimate."""
    noise_yaw_rad: float = number(0.005, nonneg(PI))
    """White noise on yaw of each pose estimate."""
    imu_noise_rad: float = number(0.002, nonneg(PI))
    """White noise on roll and pitch."""


@dataclass
class BaselineConfig:
    """The comparison methods of ``gpnav trial --method`` (gpnav/evaluation/baselines.py)."""

    statistic: CellStatistic = "mean"
    """grid-rrt, putn-like: mean or max of a cell's points."""
    memory_scans: int = number(20, Limit(1, 1000))
    """grid-rrt fuses its last scans through the pose estimate; 1: one scan."""
    fill_cells: int = number(3, nonneg(100))
    """grid-rrt, putn-like: gaps of observed ground up to 2x this (cells) filled."""
    init_radius_m: float = number(3.0, nonneg(1e3))
    """grid-rrt, putn-like, first scan: blind zone = ground under robot."""
    global_resolution_m: float = number(0.2, positive(100.0))
    """putn-like: cell of the global map over the terrain extent."""
    plane_window_cells: int = number(5, Limit(3, 101))
    """putn-like: plane-fitting window (odd)."""
    min_plane_cells: int = number(6, Limit(1, 10_000))
    """putn-like: fewer observed cells in the window: the cell is unknown."""
    roughness_crit_m: float = number(0.1, positive(100.0))
    """putn-like: RMS residual of the plane; beyond: untraversable."""
    sparsity_crit: float = number(1.0, nonneg(1.0))
    """putn-like: share of unobserved cells in the window."""
    weight_inclination: float = number(0.4, nonneg(1.0))
    """putn-like: weight of plane inclination (vs robot.slope_crit_rad)."""
    weight_roughness: float = number(0.4, nonneg(1.0))
    """putn-like: weight of roughness."""
    weight_sparsity: float = number(0.2, nonneg(1.0))
    """putn-like: weight of sparsity."""
    horizon_m: float = number(4.0, positive(1e4))
    """putn-like follows this much of its global path, then replans."""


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


def section_types() -> list[tuple[str, type]]:
    """``GpnavConfig``'s sections in order: (key, dataclass)."""
    return [(f.name, typing.cast(type, f.default_factory)) for f in dataclasses.fields(GpnavConfig)]
