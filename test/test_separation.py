"""separation.separated: a closed chain of overlapping r-discs between two points, or none."""
import math

import numpy as np
import pytest

from nav_subgoal.planner.separation import separated

R = 0.13
CELL = R / 4


def ring(radius_m=1.0, n=400, gap_rad=0.0):
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    keep = np.abs(np.angle(np.exp(1j * a))) >= gap_rad / 2
    return np.column_stack((radius_m * np.cos(a[keep]), radius_m * np.sin(a[keep])))


def test_a_closed_ring_walls_off_its_inside_from_its_outside():
    assert separated(ring(), R, [3.0, 0.0], [0.0, 0.0], CELL)
    assert separated(ring(), R, [0.0, 0.0], [3.0, 0.0], CELL)      # either way round


def test_points_on_the_same_side_are_not_walled_off():
    assert not separated(ring(), R, [0.3, 0.0], [-0.2, 0.1], CELL)  # both inside
    assert not separated(ring(), R, [3.0, 0.0], [-3.0, 0.5], CELL)  # both outside


@pytest.mark.parametrize('gap_m', [0.5, 0.3])
def test_a_gap_wider_than_2r_opens_the_ring(gap_m):
    assert gap_m > 2 * R
    assert not separated(ring(gap_rad=gap_m), R, [3.0, 0.0], [0.0, 0.0], CELL)


def test_each_disc_has_its_own_radius_and_a_cell_its_points_smallest():
    # A gap of 0.19 m (< 2 R = 0.26 m): discs of R close it, discs of R - 6 cm leave it open.
    # With R - 6 cm only at the gap's two edges, those shrink and the gap opens; with
    # R - 6 cm everywhere but near the gap, the ring stays closed.
    points = ring(gap_rad=0.16)
    angle = np.abs(np.arctan2(points[:, 1], points[:, 0]))
    radii = np.full(points.shape[0], R)
    assert separated(points, radii, [3.0, 0.0], [0.0, 0.0], CELL)
    assert not separated(points, radii - 0.06, [3.0, 0.0], [0.0, 0.0], CELL)
    edges = angle <= angle.min() + 1e-9
    assert edges.sum() == 2
    assert not separated(points, np.where(edges, R - 0.06, R), [3.0, 0.0], [0.0, 0.0], CELL)
    assert separated(points, np.where(angle < 0.3, R, R - 0.06), [3.0, 0.0], [0.0, 0.0], CELL)
    # a cell takes the smallest radius of its points: the edges' small discs open the gap
    # although each shares its cell with a point of radius R (the same return, read twice)
    twice = np.vstack((points, points[edges]))
    radii = np.concatenate((np.where(edges, R - 0.06, R), np.full(2, R)))
    assert not separated(twice, radii, [3.0, 0.0], [0.0, 0.0], CELL)


def test_nested_rings_wall_off_each_annulus():
    both = np.vstack((ring(1.0), ring(2.0, n=800)))
    assert separated(both, R, [1.5, 0.0], [0.0, 0.0], CELL)
    assert separated(both, R, [3.0, 0.0], [1.5, 0.0], CELL)
    assert not separated(both, R, [1.5, 0.0], [-1.5, 0.2], CELL)


def test_a_wall_or_scattered_pillars_wall_nothing_off():
    wall = np.column_stack((np.zeros(200), np.linspace(-2.0, 2.0, 200)))
    assert not separated(wall, R, [-1.0, 0.0], [1.0, 0.0], CELL)
    rng = np.random.default_rng(1)
    pillars = np.concatenate([c + 0.1 * np.column_stack((np.cos(a), np.sin(a)))
                              for c in rng.uniform(-3, 3, (30, 2))
                              for a in [np.linspace(0, 2 * math.pi, 20)]])
    free = [p for p in ([-4.0, 0.0], [4.0, 0.0])]
    assert not separated(pillars, R, *free, CELL)


def test_the_discs_shrink_with_the_cell_so_a_verdict_is_never_invented():
    # points 0.24 m apart: r-discs (r = 0.13) overlap, but shrunk by the cell's half diagonal
    # they do not, so no wall is claimed
    a = np.linspace(0.0, 2 * math.pi, 26, endpoint=False)          # 0.24 m spacing at 1 m
    sparse = np.column_stack((np.cos(a), np.sin(a)))
    assert 2 * R > 0.2415 > 2 * (R - CELL / math.sqrt(2))
    assert not separated(sparse, R, [3.0, 0.0], [0.0, 0.0], CELL)
