"""Value types shared by the planner core, the simulator, the bag tools and the ROS nodes.

All units are SI (REP 103): metres, radians, seconds. Angles are counter-clockwise.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import enum
import math

import numpy as np


@dataclass(frozen=True)
class Pose2D:
    """A planar pose in the odom frame."""

    x_m: float = 0.0
    y_m: float = 0.0
    yaw_rad: float = 0.0

    @property
    def xy(self) -> np.ndarray:
        """Return the position as a float array of shape (2,)."""
        return np.array([self.x_m, self.y_m], dtype=float)

    def compose(self, other: 'Pose2D') -> 'Pose2D':
        """Return self * other: ``other`` expressed in this pose's parent frame."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return Pose2D(self.x_m + c * other.x_m - s * other.y_m,
                      self.y_m + s * other.x_m + c * other.y_m,
                      wrap_angle(self.yaw_rad + other.yaw_rad))


@dataclass(frozen=True)
class LaserScan:
    """One laser scan, with the fields of sensor_msgs/LaserScan that the planner uses.

    ``ranges_m`` follows REP 117: +inf means no return, -inf too close, NaN invalid.
    """

    angle_min_rad: float
    angle_increment_rad: float
    range_min_m: float
    range_max_m: float
    ranges_m: np.ndarray
    stamp_s: float = 0.0
    frame_id: str = 'laser'

    @property
    def angles_rad(self) -> np.ndarray:
        """Return the beam angles in the sensor frame."""
        return self.angle_min_rad + self.angle_increment_rad * np.arange(len(self.ranges_m))


@dataclass(frozen=True)
class VelocityCommand:
    """A differential-drive command: forward speed and yaw rate."""

    linear_mps: float = 0.0
    angular_radps: float = 0.0

    @property
    def is_zero(self) -> bool:
        """Return True when the command stands the robot still."""
        return self.linear_mps == 0.0 and self.angular_radps == 0.0


class Mode(str, enum.Enum):
    """What the navigator is doing (Alg. 3, Fig. 7)."""

    IDLE = 'idle'                                # no goal
    MOVING_TO_GOAL = 'moving_to_goal'            # Alg. 3 Step 1
    FOLLOWING_LEFT = 'following_boundary_left'   # Alg. 3 Steps 2-5, left
    FOLLOWING_RIGHT = 'following_boundary_right'  # Alg. 3 Steps 2-5, right
    GOAL_REACHED = 'goal_reached'                # Alg. 3 Step 1(a)
    UNREACHABLE = 'goal_unreachable'             # Alg. 3 Step 3 / 4(a)
    CONTACT = 'stopped_for_contact'              # a return inside r: recovering

    @property
    def is_final(self) -> bool:
        """Return True for the outcomes that end a run."""
        return self in (Mode.GOAL_REACHED, Mode.UNREACHABLE)


@dataclass(frozen=True)
class NavigatorOutput:
    """What one navigator step decided, with what it saw, for commands, markers and plots."""

    mode: Mode
    command: VelocityCommand
    reason: str = ''
    subgoal_xy: np.ndarray | None = None
    subgoal_obstacle_xy: np.ndarray | None = None
    d_min_m: float = math.nan
    distance_to_goal_m: float = math.nan
    # What the planning cycle saw (None when no scan was processed this step).
    opf: 'object | None' = None                # obstacle_points.ObstaclePointField
    obf: 'object | None' = None                # boundaries.BoundaryField
    blocking_set: tuple[int, ...] = ()         # boundary indices of the blocking set B
    left_exit_xy: np.ndarray | None = None
    right_exit_xy: np.ndarray | None = None
    segment: np.ndarray | None = None          # (2, 2): C and S of the checked lane
    replanned: bool = False
    # Memory mode (issue 12): the planned chain C, S_1 .. G, and the remembered points (a
    # read-only view of the memory, valid until the next step).
    chain_xy: np.ndarray | None = None
    memory_xy: np.ndarray | None = None
    extra: dict = field(default_factory=dict)


def wrap_angle(angle_rad):
    """Wrap an angle, or an array of angles, into [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def json_numbers(values: dict, digits: int = 6) -> dict:
    """Return a copy of a summary dict with floats rounded and non-finite ones as None."""
    return {key: (round(value, digits) if math.isfinite(value) else None)
            if isinstance(value, float) else value for key, value in values.items()}
