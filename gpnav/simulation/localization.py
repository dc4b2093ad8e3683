"""Localisation of the simulated robot: ground truth, or a drift-and-noise model.

"gt" returns the true pose (the paper's ground-truth rows). "noisy" mimics a LiDAR odometry such
as ALOAM: an x, y and yaw offset that performs a random walk whose variance grows linearly with
the distance travelled (std ``drift_xy_m_per_sqrt_m * sqrt(d)``), plus white noise on every
estimate; roll and pitch come from an IMU with small white noise. Seeded: the same seed and the
same true trajectory give the same estimates.
"""

from __future__ import annotations

import numpy as np

from gpnav.config import TrialConfig


class Localization:
    """Pose estimates (x, y, z, roll, pitch, yaw) from true poses, per ``TrialConfig``."""

    def __init__(self, cfg: TrialConfig, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self.rng = rng
        self.drift = np.zeros(3)  # x, y, yaw offsets
        self._last_xy: np.ndarray | None = None
        self.distance_m = 0.0

    def update(self, true_pose: np.ndarray) -> None:
        """Advance the drift by the distance travelled since the last call (call every tick)."""
        xy = np.asarray(true_pose[:2], float)
        if self._last_xy is not None:
            step = float(np.hypot(*(xy - self._last_xy)))
            self.distance_m += step
            if self.cfg.localization == "noisy" and step > 0:
                scale = np.sqrt(step) * np.array(
                    [self.cfg.drift_xy_m_per_sqrt_m] * 2 + [self.cfg.drift_yaw_rad_per_sqrt_m]
                )
                self.drift += self.rng.normal(0.0, 1.0, 3) * scale
        self._last_xy = xy

    def estimate(self, true_pose: np.ndarray) -> np.ndarray:
        """The pose the robot believes it has."""
        pose = np.asarray(true_pose, dtype=np.float64).copy()
        if self.cfg.localization == "gt":
            return pose
        c = self.cfg
        noise = self.rng.normal(0.0, 1.0, 5) * np.array(
            [c.noise_xy_m, c.noise_xy_m, c.imu_noise_rad, c.imu_noise_rad, c.noise_yaw_rad]
        )
        pose[0] += self.drift[0] + noise[0]
        pose[1] += self.drift[1] + noise[1]
        pose[3] += noise[2]
        pose[4] += noise[3]
        pose[5] = (pose[5] + self.drift[2] + noise[4] + np.pi) % (2 * np.pi) - np.pi
        return pose
