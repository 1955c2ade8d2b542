"""The differential-drive robot: exact arcs, contacts, never moving into an obstacle."""
import math

import numpy as np
import pytest

from nav_subgoal.sim.robot import DiffDriveRobot, integrate_arc
from nav_subgoal.sim.world import OccupancyGrid, World
from nav_subgoal.planner.types import Pose2D, VelocityCommand

OPEN = World(bounds=(-10, -10, 10, 10), walls=False)


def test_straight_line_and_turn_in_place():
    robot = DiffDriveRobot(0.1, Pose2D(1.0, 2.0, math.pi / 2))
    assert robot.step(VelocityCommand(0.5, 0.0), 2.0, OPEN) is False
    assert (robot.pose.x_m, robot.pose.y_m) == pytest.approx((1.0, 3.0))
    robot.step(VelocityCommand(0.0, 1.0), math.pi / 2, OPEN)
    assert (robot.pose.x_m, robot.pose.y_m) == pytest.approx((1.0, 3.0))
    assert robot.pose.yaw_rad == pytest.approx(-math.pi)          # wrapped into [-pi, pi)
    assert robot.distance_m == pytest.approx(1.0)


def test_exact_arc_is_a_half_circle():
    robot = DiffDriveRobot(0.1, Pose2D(0.0, 0.0, 0.0))
    robot.step(VelocityCommand(1.0, 1.0), math.pi, OPEN)           # radius v / w = 1
    assert (robot.pose.x_m, robot.pose.y_m) == pytest.approx((0.0, 2.0), abs=1e-12)
    assert abs(robot.pose.yaw_rad) == pytest.approx(math.pi)
    assert robot.distance_m == pytest.approx(math.pi)
    backwards = integrate_arc(Pose2D(0, 0, 0), -1.0, 1.0, math.pi / 2)[0]
    # reversing while turning left: centre of the arc at (0, v / w) = (0, -1)
    np.testing.assert_allclose(backwards, [-1.0, -1.0, math.pi / 2], atol=1e-12)


def test_many_small_steps_equal_one_big_step():
    one = DiffDriveRobot(0.1, Pose2D(0.3, -0.2, 0.4))
    many = DiffDriveRobot(0.1, Pose2D(0.3, -0.2, 0.4))
    cmd = VelocityCommand(0.37, -0.81)
    one.step(cmd, 3.0, OPEN)
    for _ in range(300):
        many.step(cmd, 0.01, OPEN)
    assert (many.pose.x_m, many.pose.y_m, many.pose.yaw_rad) == pytest.approx(
        (one.pose.x_m, one.pose.y_m, one.pose.yaw_rad), abs=1e-9)


def _contact_sequence(world: World, wall_x: float):
    robot = DiffDriveRobot(0.1, Pose2D(0.0, 0.0, 0.0))
    assert robot.step(VelocityCommand(1.0, 0.0), 2.0, world) is True
    assert robot.contacts == 1 and robot.in_contact
    # it stopped short of the wall, disc not overlapping, within one sample (r / 4) of it
    assert not world.disc_overlaps(robot.pose.xy, 0.1)[0]
    assert wall_x - 0.1 - 0.025 - 1e-9 <= robot.pose.x_m <= wall_x - 0.1
    x_stop = robot.pose.x_m
    assert robot.step(VelocityCommand(1.0, 0.0), 0.1, world) is True   # still pushing
    assert robot.contacts == 1 and robot.contact_steps == 2
    assert robot.pose.x_m >= x_stop - 1e-12 and not world.disc_overlaps(robot.pose.xy, 0.1)[0]
    robot.step(VelocityCommand(0.0, 1.0), 0.5, world)                  # turning is free
    assert robot.pose.yaw_rad == pytest.approx(0.5) and not robot.in_contact
    robot.step(VelocityCommand(-0.5, 0.0), 0.4, world)                 # back off
    robot.step(VelocityCommand(0.0, -1.0), 0.5, world)
    assert robot.step(VelocityCommand(1.0, 0.0), 1.0, world) is True
    assert robot.contacts == 2


def test_contact_with_a_polygon_stops_the_robot_short():
    world = World(bounds=(-5, -5, 5, 5), walls=False,
                  polygons=[[[1.0, -1.0], [2.0, -1.0], [2.0, 1.0], [1.0, 1.0]]])
    _contact_sequence(world, 1.0)


def test_contact_with_a_grid_wall_stops_the_robot_short():
    occ = np.zeros((40, 40), dtype=bool)
    occ[:, 30:] = True                                   # x >= 1.0
    world = World(bounds=(-2, -2, 2, 2), grid=OccupancyGrid(occ, 0.1, Pose2D(-2.0, -2.0, 0.0)))
    _contact_sequence(world, 1.0)


def test_robot_slides_past_a_corner_without_contact():
    world = World(bounds=(-5, -5, 5, 5), walls=False, circles=[[1.0, 0.25, 0.1]])
    robot = DiffDriveRobot(0.1, Pose2D(0.0, 0.0, 0.0))
    for _ in range(20):
        robot.step(VelocityCommand(0.2, 0.0), 0.5, world)               # 0.05 m of clearance
    assert robot.contacts == 0 and robot.pose.x_m == pytest.approx(2.0)


def test_invalid_inputs():
    with pytest.raises(ValueError, match='radius_m'):
        DiffDriveRobot(0.0, Pose2D())
    robot = DiffDriveRobot(0.1, Pose2D())
    with pytest.raises(ValueError, match='non-finite'):
        robot.step(VelocityCommand(math.nan, 0.0), 0.1, OPEN)
