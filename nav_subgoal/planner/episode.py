"""What the robot has done so far in a run: the bookkeeping behind Alg. 3's termination rules.

The paper leaves boundary following when d(C, G) < d_min (Alg. 3 Step 4(b)) and defers the
reachability test to its ref. [2]. These are our rules for it (README, "Readings"), each fed
one control cycle at a time:

- :class:`FollowingEpisode`: one episode of Alg. 3 Steps 2-5. It records d_min and where it
  began, and integrates the path travelled along the followed boundary: its arc length and the
  angle it sweeps around the goal. A lap of the boundary is a full turn around the goal that
  comes back to where the episode began, without getting closer than d_min: the followed
  boundary then encloses the goal (the goal is inside the obstacle, or walled in). It also
  keeps the path, thinned, for rule 12: a loop that goes once round the followed boundary
  but not round the goal (:meth:`FollowingEpisode.island_loop`).
- :class:`ProgressWatch`: whether d(C, G) really decreases (by a margin, within a bounded
  time) and whether the robot stalls (neither d(C, G) nor its position changes for a bounded
  time, it stays near one place that long without getting closer to the goal, or it turns
  in place through more than a full turn).
- :class:`VisitedPlaces`: where the robot has been in the run, thinned; rule 4 approaches a
  way to look at it again only from nearer than the robot has been to it.
- :class:`RunPath`: the run's path with the way it went; rule 13 hands a memoryless run that
  comes back a second time to a place going the same way, no closer to the goal, over to
  memory mode.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np

FULL_TURN_RAD = 2.0 * math.pi
ANGLE_ROUNDING_RAD = 1e-9   # a sum of many small sweeps may fall short of 2 pi by rounding
MAX_PATH_PLACES = 4096      # rule 12's record of an episode's path: at most this many places


@dataclass(frozen=True)
class IslandLoop:
    """Rule 12's evidence: a closed part of the episode's path round a point, not round G."""

    length_m: float            # the loop's path length
    turns: float               # its turns round the point (signed, ccw positive)
    nearest_m: float           # the least d(C, G) along the loop


def _bearing(c_xy: np.ndarray, g_xy: np.ndarray) -> float:
    return math.atan2(float(c_xy[1] - g_xy[1]), float(c_xy[0] - g_xy[0]))


@dataclass
class FollowingEpisode:
    """One boundary-following episode: its direction, d_min and the path travelled along it."""

    side: int                       # LEFT or RIGHT (exits.LEFT / exits.RIGHT)
    d_min_m: float                  # d(C, G) when the episode began (Alg. 3 Step 2)
    start_xy: np.ndarray            # C when the episode began
    goal_xy: np.ndarray
    arc_m: float = 0.0              # path length travelled in the episode
    winding_rad: float = 0.0        # angle swept around the goal (ccw positive)
    closest_m: float = math.inf     # smallest d(C, G) during the episode
    # TangentBug's d_followed: the least distance to G of the followed boundaries' points seen
    # in the episode (and d_min); following ends only for a way closer than this.
    followed_m: float = math.inf
    _last_xy: np.ndarray = field(default=None, repr=False)
    _last_bearing_rad: float = field(default=math.nan, repr=False)
    # rule 12: the path, one place per ``place_spacing_m`` of travel at first (the record
    # doubles its spacing when full), with the arc travelled to each
    place_spacing_m: float = 0.0
    path: VisitedPlaces = field(default=None, init=False, repr=False)

    def __post_init__(self):
        self.start_xy = np.array(self.start_xy, dtype=float)
        self.goal_xy = np.array(self.goal_xy, dtype=float)
        self._last_xy = self.start_xy.copy()
        self._last_bearing_rad = _bearing(self.start_xy, self.goal_xy)
        self.closest_m = min(self.closest_m, self.d_min_m)
        self.followed_m = min(self.followed_m, self.d_min_m)
        self.path = VisitedPlaces(self.place_spacing_m, MAX_PATH_PLACES)
        self.path.add(self.start_xy, 0.0)

    def saw_boundary(self, points_xy: np.ndarray) -> None:
        """Fold the points of a followed boundary (or blocking set) into d_followed."""
        if len(points_xy):
            d = np.hypot(points_xy[:, 0] - self.goal_xy[0], points_xy[:, 1] - self.goal_xy[1])
            self.followed_m = min(self.followed_m, float(d.min()))

    def advance(self, c_xy: np.ndarray) -> None:
        """Integrate the step from the last position to C (arc length, sweep around G)."""
        step = float(math.hypot(c_xy[0] - self._last_xy[0], c_xy[1] - self._last_xy[1]))
        bearing = _bearing(c_xy, self.goal_xy)
        self.arc_m += step
        self.winding_rad += math.remainder(bearing - self._last_bearing_rad, FULL_TURN_RAD)
        self.closest_m = min(self.closest_m,
                             float(math.hypot(c_xy[0] - self.goal_xy[0],
                                              c_xy[1] - self.goal_xy[1])))
        self._last_xy = np.array(c_xy, dtype=float)
        self._last_bearing_rad = bearing
        self.path.add(self._last_xy, self.arc_m)

    def island_loop(self, c_xy: np.ndarray, center_xy: np.ndarray, return_radius_m: float,
                    min_length_m: float = 0.0) -> IslandLoop | None:
        """Return the latest loop of the path round ``center_xy`` that does not go round G.

        A loop: the path from an earlier place within ``return_radius_m`` of C back to C, closed
        by the chord between them, at least ``min_length_m`` long with it; it goes round a point
        when it turns about it by a full turn or more, and round G when it turns about G by more
        than half a turn. None if no such loop (rule 12).
        """
        # the places far enough back along the path to close such a loop (arcs increase)
        xy, arcs = self.path.xy, self.path.values
        m = int(np.searchsorted(arcs, self.arc_m - max(min_length_m - return_radius_m, 0.0),
                                side='right'))
        m = min(m, len(arcs) - 1)          # not the last place, which C has only just left
        if m <= 0:
            return None
        near = np.flatnonzero(np.hypot(xy[:m, 0] - c_xy[0], xy[:m, 1] - c_xy[1])
                              <= return_radius_m)
        if near.size == 0:
            return None
        places = np.vstack((xy, np.asarray(c_xy, dtype=float)))
        turns = []
        for point in (center_xy, self.goal_xy):
            angle = np.arctan2(places[:, 1] - point[1], places[:, 0] - point[0])
            step = np.remainder(np.diff(angle) + math.pi, FULL_TURN_RAD) - math.pi
            after = np.concatenate(([0.0], np.cumsum(step)))   # turned from place 0 to each
            closing = np.remainder(angle[near] - angle[-1] + math.pi, FULL_TURN_RAD) - math.pi
            turns.append(after[-1] - after[near] + closing)
        around = (np.abs(turns[0]) + ANGLE_ROUNDING_RAD >= FULL_TURN_RAD) & \
            (np.abs(turns[1]) <= 0.5 * FULL_TURN_RAD)
        if not around.any():
            return None
        k = int(near[np.flatnonzero(around)[-1]])
        d = np.hypot(places[k:, 0] - self.goal_xy[0], places[k:, 1] - self.goal_xy[1])
        return IslandLoop(float(self.arc_m - arcs[k]),
                          float(turns[0][np.flatnonzero(around)[-1]] / FULL_TURN_RAD),
                          float(d.min()))

    def lap_complete(self, c_xy: np.ndarray, return_radius_m: float) -> bool:
        """Return True once the path has gone round the goal and back to where it began.

        A full turn around G (|winding| >= 2 pi), then a return within ``return_radius_m`` of
        the start: a path that winds round the goal without closing on itself (out of a spiral
        that holds the goal, say) is no lap. The caller re-arms the episode whenever the robot
        gets closer than d_min, so a lap never got closer.
        """
        turned = abs(self.winding_rad) + ANGLE_ROUNDING_RAD
        back = math.hypot(c_xy[0] - self.start_xy[0], c_xy[1] - self.start_xy[1])
        return turned >= FULL_TURN_RAD and back <= return_radius_m

    def evidence(self) -> str:
        """Describe the lap for the status: its length, the turn around G and d_min."""
        return (f'a lap of {self.arc_m:.2f} m along the followed boundary went '
                f'{abs(self.winding_rad) / FULL_TURN_RAD:.2f} turns round the goal, never '
                f'closer than {self.closest_m:.2f} m (d_min {self.d_min_m:.2f} m)')


@dataclass
class ProgressWatch:
    """Real progress toward the goal (rule 1) and stalls (rule 6), over the run's time.

    ``best_m`` is the smallest d(C, G) since :meth:`restart`; it counts as improved only when
    it drops by ``margin_m``. The robot is stalled when neither d(C, G) nor its position has
    changed by ``margin_m`` for ``stall_s``; when it has stayed within ``confined_m`` of one
    place for ``stall_s`` without d(C, G) improving (it circles a small loop: the distance it
    travels grows, its place does not); or when it has turned in place through more than a
    full turn since it last moved.
    """

    margin_m: float
    stall_s: float
    confined_m: float = math.inf
    best_m: float = math.inf
    best_time_s: float = 0.0
    _still_xy: np.ndarray | None = field(default=None, repr=False)
    _still_d_m: float = math.nan
    _still_time_s: float = 0.0
    _turned_rad: float = 0.0
    _last_yaw_rad: float = math.nan
    _place_xy: np.ndarray | None = field(default=None, repr=False)
    _place_time_s: float = 0.0

    def restart(self, c_xy: np.ndarray, d_m: float, time_s: float, yaw_rad: float) -> None:
        """Begin watching from here (a new goal, a new mode or after a stall recovery)."""
        self.best_m, self.best_time_s = d_m, time_s
        self._still_xy, self._still_d_m, self._still_time_s = np.array(c_xy, float), d_m, time_s
        self._turned_rad, self._last_yaw_rad = 0.0, yaw_rad
        self._place_xy, self._place_time_s = np.array(c_xy, float), time_s

    def update(self, c_xy: np.ndarray, d_m: float, time_s: float, yaw_rad: float) -> None:
        """Feed one cycle's position, distance to the goal and heading."""
        if self._still_xy is None:
            self.restart(c_xy, d_m, time_s, yaw_rad)
            return
        if d_m < self.best_m - self.margin_m:
            self.best_m, self.best_time_s = d_m, time_s
        moved = math.hypot(c_xy[0] - self._still_xy[0], c_xy[1] - self._still_xy[1])
        if moved > self.margin_m or abs(d_m - self._still_d_m) > self.margin_m:
            self._still_xy, self._still_d_m, self._still_time_s = np.array(c_xy, float), d_m, \
                time_s
            self._turned_rad = 0.0
        else:
            self._turned_rad += abs(math.remainder(yaw_rad - self._last_yaw_rad, FULL_TURN_RAD))
        self._last_yaw_rad = yaw_rad
        if math.hypot(c_xy[0] - self._place_xy[0], c_xy[1] - self._place_xy[1]) > \
                self.confined_m:
            self._place_xy, self._place_time_s = np.array(c_xy, float), time_s

    def no_progress_for_s(self, time_s: float) -> float:
        """Return how long d(C, G) has not dropped by the margin."""
        return time_s - self.best_time_s

    def stalled(self, time_s: float) -> str | None:
        """Return why the robot counts as stalled, or None."""
        if self._still_xy is None:
            return None
        if self._turned_rad > FULL_TURN_RAD:
            return (f'turned {self._turned_rad / FULL_TURN_RAD:.1f} turns in place without '
                    'moving')
        still = time_s - self._still_time_s
        if still > self.stall_s:
            return f'neither d(C, G) nor the position changed for {still:.1f} s'
        confined = time_s - max(self._place_time_s, self.best_time_s)
        if confined > self.stall_s:
            return (f'stayed within {self.confined_m:.2f} m of one place for {confined:.1f} s '
                    'without getting closer to the goal')
        return None


MAX_VISITED_PLACES = 65536   # rule 4's record of places: at most this many (1 MB)


@dataclass(frozen=True)
class PathRepeat:
    """Rule 13's evidence: the run's path is back at an earlier place, going the same way."""

    place_xy: np.ndarray       # the earlier place
    back_m: float              # the path travelled since it
    best_m: float              # the run's least d(C, G), then and now (within the margin)


class RunPath:
    """The run's path for rule 13: a place per ``spacing_m``, with its way, arc, best d, state.

    The memoryless planner decides from the scan, the pose and a little state, so a path that
    comes back twice to a place it passed, going the same way, without the run's least d(C, G)
    having dropped since and with that state unchanged, is going round a loop it keeps to. The
    state is a count the navigator raises whenever what it would decide from the same scan and
    pose changes for good (a closer look granted, a reversal: rules 3 and 4).
    """

    def __init__(self, spacing_m: float, max_places: int = MAX_VISITED_PLACES):
        self._places = VisitedPlaces(spacing_m, max_places, value_count=4)
        self._last_xy: np.ndarray | None = None
        self.travelled_m = 0.0
        self.best_m = math.inf
        self.state = 0
        self.heading_rad = math.nan          # the way the path went into its last place

    def add(self, c_xy: np.ndarray, d_m: float, state: int = 0) -> None:
        """Feed one cycle's position, d(C, G) and the navigator's state count.

        Each place keeps the way the path went into it: the bearing from the place before
        (a turn in place changes nothing).
        """
        if self._last_xy is not None:
            self.travelled_m += math.hypot(*(c_xy - self._last_xy))
        self._last_xy = np.array(c_xy, dtype=float)
        self.best_m = min(self.best_m, d_m)
        self.state = state
        count = len(self._places.xy)
        if count:
            v = self._last_xy - self._places.xy[count - 1]
            if math.hypot(v[0], v[1]) < self._places.spacing_m:
                return
            self.heading_rad = math.atan2(v[1], v[0])
        self._places.add(self._last_xy, self.heading_rad, self.travelled_m, self.best_m, state)

    def repeat(self, c_xy: np.ndarray, *, radius_m: float, min_back_m: float,
               heading_tolerance_rad: float, margin_m: float) -> PathRepeat | None:
        """Return the earliest earlier place that C repeats, or None.

        A repeat: two earlier passes (places at least min_back_m apart along the path, the
        later one at least min_back_m back), each within radius_m of C, gone into within
        heading_tolerance_rad of the way the path goes now, with the run's least d(C, G) not
        lower by margin_m since and the same state count. One pass again is not enough: the
        memoryless rules keep more state than the count (d_followed, the places looked from),
        and a second look may go on where the first turned back.
        """
        xy, values = self._places.xy, self._places.values
        if not len(xy) or math.isnan(self.heading_rad):
            return None
        way, arc, best, state = values[:, 0], values[:, 1], values[:, 2], values[:, 3]
        turn = np.abs(np.remainder(self.heading_rad - way + math.pi, FULL_TURN_RAD) - math.pi)
        hit = np.flatnonzero((np.hypot(*(xy - c_xy).T) <= radius_m)
                             & (self.travelled_m - arc >= min_back_m)
                             & (turn <= heading_tolerance_rad)
                             & (self.best_m >= best - margin_m)
                             & (state == self.state))
        # Two earlier passes, one path loop apart: the loop has gone round twice the same way.
        if not hit.size or arc[hit[-1]] - arc[hit[0]] < min_back_m:
            return None
        k = int(hit[0])
        return PathRepeat(xy[k].copy(), float(self.travelled_m - arc[k]), float(best[k]))


class VisitedPlaces:
    """The robot's positions in a run, one per ``spacing_m`` of travel (rule 4's record).

    ``nearest_m`` overestimates the true nearest distance by at most ``spacing_m`` / 2. At
    ``max_places`` every second place is dropped and the spacing doubles, so the record stays
    bounded over a run of any length (about 3 km at 5 cm before the first doubling). Each place
    may carry ``value_count`` values (rule 12's path: the arc travelled to it; rule 13's: the
    way the path went into it, the arc, the least d(C, G) so far and the navigator's state
    count).
    """

    def __init__(self, spacing_m: float, max_places: int = MAX_VISITED_PLACES,
                 value_count: int = 1):
        self._spacing_m = float(spacing_m)
        self._xy = np.zeros((min(64, max_places), 2))
        self._values = np.zeros((len(self._xy), value_count))
        self._count = 0
        self._max = int(max_places)

    @property
    def spacing_m(self) -> float:
        return self._spacing_m

    @property
    def xy(self) -> np.ndarray:
        """Return the places recorded, oldest first (a view)."""
        return self._xy[:self._count]

    @property
    def values(self) -> np.ndarray:
        """Return each place's value (a view; one column per value when several)."""
        values = self._values[:self._count]
        return values[:, 0] if values.shape[1] == 1 else values

    def add(self, c_xy: np.ndarray, *values: float) -> None:
        """Record C (with its values) when it is at least the spacing from the last place."""
        if self._count and math.hypot(*(c_xy - self._xy[self._count - 1])) < self._spacing_m:
            return
        if self._count == self._max:
            kept, kept_values = self._xy[:self._count:2].copy(), \
                self._values[:self._count:2].copy()
            self._count = len(kept)
            self._xy[:self._count], self._values[:self._count] = kept, kept_values
            self._spacing_m *= 2.0
        elif self._count == len(self._xy):
            grow = min(len(self._xy), self._max - self._count)
            self._xy = np.vstack((self._xy, np.zeros((grow, 2))))
            self._values = np.vstack((self._values, np.zeros((grow, self._values.shape[1]))))
        self._xy[self._count] = c_xy
        self._values[self._count] = values if values else 0.0
        self._count += 1

    def nearest_m(self, xy: np.ndarray) -> float:
        """Return the distance from xy to the nearest place recorded (inf before any)."""
        if not self._count:
            return math.inf
        return float(np.min(np.hypot(*(self._xy[:self._count] - xy).T)))
