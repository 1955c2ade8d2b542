"""The settings of the simulated SICK-like scanner (Sec. 8: N_m beams, MAX_ECHO, its mount).

A module of its own below both ``world`` (which checks a world file's ``laser:`` section) and
``laser`` (which casts the rays in a world), so neither imports the other in a circle.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from nav_subgoal.planner.types import Pose2D


class LaserSettingsError(ValueError):
    """An invalid laser setting; the message names it."""


@dataclass(frozen=True)
class LaserSettings:
    """Scanner settings (Sec. 8: N_m beams per revolution, MAX_ECHO, an off-centre mount)."""

    beams: int = 400
    fov_deg: float = 360.0
    max_range_m: float = 10.0
    min_range_m: float = 0.05
    noise_sigma_m: float = 0.0
    dropout_prob: float = 0.0
    mount_x_m: float = 0.0
    mount_y_m: float = 0.0
    mount_yaw_rad: float = 0.0

    def __post_init__(self):
        if isinstance(self.beams, bool) or int(self.beams) != self.beams or self.beams < 2:
            raise LaserSettingsError(f'beams: must be an integer >= 2, got {self.beams!r}')
        object.__setattr__(self, 'beams', int(self.beams))
        for name in ('fov_deg', 'max_range_m', 'min_range_m', 'noise_sigma_m', 'dropout_prob',
                     'mount_x_m', 'mount_y_m', 'mount_yaw_rad'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    not math.isfinite(value):
                raise LaserSettingsError(f'{name}: must be a finite number, got {value!r}')
        if not 0.0 < self.fov_deg <= 360.0:
            raise LaserSettingsError(f'fov_deg: must be in (0, 360], got {self.fov_deg!r}')
        if self.min_range_m < 0.0:
            raise LaserSettingsError(f'min_range_m: must be >= 0, got {self.min_range_m!r}')
        if self.max_range_m <= self.min_range_m:
            raise LaserSettingsError(f'max_range_m: must be > min_range_m '
                                     f'({self.min_range_m}), got {self.max_range_m!r}')
        if self.noise_sigma_m < 0.0:
            raise LaserSettingsError(f'noise_sigma_m: must be >= 0, got {self.noise_sigma_m!r}')
        if not 0.0 <= self.dropout_prob < 1.0:
            raise LaserSettingsError(f'dropout_prob: must be in [0, 1), got '
                                     f'{self.dropout_prob!r}')

    @property
    def full_circle(self) -> bool:
        """Return True for a 360 degree scanner."""
        return self.fov_deg >= 360.0

    @property
    def angle_min_rad(self) -> float:
        """Return the angle of the first beam in the sensor frame."""
        return -math.radians(self.fov_deg) / 2.0

    @property
    def angle_increment_rad(self) -> float:
        """Return the (positive, counter-clockwise) angle between consecutive beams."""
        if self.full_circle:
            return 2.0 * math.pi / self.beams
        return math.radians(self.fov_deg) / (self.beams - 1)

    @property
    def angles_rad(self) -> np.ndarray:
        """Return the beam angles in the sensor frame."""
        return self.angle_min_rad + self.angle_increment_rad * np.arange(self.beams)

    @property
    def mount(self) -> Pose2D:
        """Return the sensor pose in the robot frame (base_link)."""
        return Pose2D(self.mount_x_m, self.mount_y_m, self.mount_yaw_rad)
