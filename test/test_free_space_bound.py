"""Memory mode's A* heuristic: a lower bound of the way to G round the remembered walls."""
import math

import numpy as np
import pytest

from nav_subgoal.planner.free_space_bound import FreeSpaceBound

RADIUS = 0.2
SPACING = 0.025          # a remembered wall: the memory keeps a point every r / 8 or so


def wall(a, b, spacing=SPACING):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    n = int(math.ceil(np.hypot(*(b - a)) / spacing)) + 1
    return a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)


def bound_at(points, goal, places):
    places = np.atleast_2d(np.asarray(places, dtype=float))
    return FreeSpaceBound(points, RADIUS, np.asarray(goal, dtype=float),
                          places).lower_bound_m(places)


def test_without_points_or_with_cells_too_coarse_there_is_no_bound():
    assert bound_at(np.zeros((0, 2)), (1.0, 0.0), [(-1.0, 0.0)]).tolist() == [0.0]
    # a field so wide that the cells would leave walls open: no bound rather than a wrong one
    far = np.array([[-3000.0, -3000.0], [3000.0, 3000.0]])
    assert bound_at(far, (1.0, 0.0), [(-1.0, 0.0)]).tolist() == [0.0]


def test_the_goal_cell_and_its_neighbours_bound_nothing():
    got = bound_at(wall((0.0, -3.0), (0.0, 3.0)), (1.0, 0.0), [(1.0, 0.0), (1.04, 0.03)])
    assert got.tolist() == [0.0, 0.0]


@pytest.mark.parametrize('angle_deg', [0.0, 17.0, 45.0, 63.0, 90.0])
def test_a_wall_between_is_gone_round_at_any_angle(angle_deg):
    """A 6 m wall at any angle: the bound goes round its ends, and never above the way round.

    Any way from P to G round the wall passes one of its ends, so it is at least
    |P E| + |E G| for an end E; the bound stays below that and well above |P G| = 2 m (a
    diagonal wall sampled by an 8-connected raster must not leak between its cells).
    """
    a = math.radians(angle_deg)
    u = np.array([math.cos(a), math.sin(a)])          # along the wall
    n = np.array([-u[1], u[0]])                       # across it
    points = wall(-3.0 * u, 3.0 * u)
    p, g = -1.0 * n, 1.0 * n
    way_round = min(np.hypot(*(p - e)) + np.hypot(*(e - g)) for e in (-3.0 * u, 3.0 * u))
    got = float(bound_at(points, g, [p])[0])
    assert 4.0 < got <= way_round


def test_a_gap_the_disc_passes_stays_open_and_one_it_does_not_is_gone_round():
    """Two walls on x = 0 with a gap between their end points of 2 radius + 2 cm, then less."""
    def through(gap_m):
        points = np.vstack((wall((0.0, -3.0), (0.0, -gap_m / 2)),
                            wall((0.0, gap_m / 2), (0.0, 3.0))))
        return float(bound_at(points, (1.0, 0.0), [(-1.0, 0.0)])[0])
    assert through(2 * RADIUS + 0.02) <= 2.0
    assert through(2 * RADIUS - 0.1) > 4.0


def test_a_closed_ring_cuts_the_goal_off_and_inside_it_the_bound_is_finite():
    t = np.linspace(0.0, 2 * math.pi, 400, endpoint=False)
    ring = np.column_stack((np.cos(t), np.sin(t)))
    got = bound_at(ring, (0.0, 0.0), [(3.0, 0.0), (-2.0, 1.5), (0.3, 0.2)])
    assert np.isinf(got[:2]).all()
    assert got[2] <= math.hypot(0.3, 0.2)


def test_a_place_outside_the_raster_is_bounded_from_its_border():
    points = wall((0.0, -3.0), (0.0, 3.0))
    bound = FreeSpaceBound(points, RADIUS, np.array([1.0, 0.0]), np.array([[-1.0, 0.0]]))
    got = bound.lower_bound_m(np.array([[-50.0, 0.0], [-1.0, 0.0]]))
    assert math.isfinite(got[0]) and got[0] <= got[1] + 1e-12
