"""A safe subgoal graph over the remembered obstacle field: the paper's vocabulary made global.

Nodes are subgoal candidates placed as the paper places exits (Sec. 5, with epsilon), but taken
from every scan's boundaries (eq. 4-6) and kept:

- **End arcs.** The two end points of each scan-ordered boundary get point exits (Fig. 5) all
  round them: nodes on the circle (O_end, r + u + epsilon) from the boundary's outward normal
  round the end to its back, every arc step (Sec. 5's left / right exits seen from every side;
  what lies beyond an end is unseen), and one more node ``EXTENSION_FACTOR`` r further along
  the unseen back face, the way round a thin wall into what lies behind it (unknown space is
  free; a maze needs it to turn back behind a wall's end). An end that the memory continues
  (a remembered point within 0.45 rho just beyond it) is a break of this scan's view, not an
  end: no arc.
- **Corner nodes.** A boundary that turns convexly (clockwise while its points run
  counter-clockwise) gets a node every ``memory_corner_step_rad`` of turning, at
  O_i + (r + u_i + epsilon) n, with n the outward normal at the crossing: the expanded circle of
  a corner is sampled round its turn, and a round obstacle gets nodes all round it. Headings are
  taken over chords of at least ``CHORD_FACTOR`` r, so that range noise on a straight wall does
  not look like turning. Memoryless exits from C are not enough in a maze, where every wall is
  one boundary: corners are what a chain through a maze needs.
- **Corner nodes under range noise.** The range noise sigma is read off each scan's own
  boundaries (boundary_noise_m: how far each point lies off the line through its neighbours,
  over the cosine of its beam's incidence; the median, as a sigma; 0 on straight walls without
  noise). Chords are then at least ``NOISE_CHORD_SIGMAS`` sigma long, and a level that the
  heading falls below is crossed again only after it has risen ``HYSTERESIS_SIGMAS`` heading
  sigmas over it (held_headings: a backlash), so that the heading's jitter along a straight
  wall crosses each level once, not at every chord. A real convex turn is a fall and is
  followed at once. A corner node stands on the outermost point along its normal of the
  boundary between its vertex's two neighbours (outermost_points), not on the vertex, which
  can lie a chord from the corner: every point there is at least r + u + epsilon from it.
- **Passage nodes** (rule 21). Where a return's nearest return of another boundary lies
  closer than 2 (r + u + epsilon) but not closer than 2 r + u_i + u_j (eq. 4 kept them apart),
  the passage between them is too narrow for a node with epsilon: a node stands at the middle
  of the pair, with a margin of PASSAGE_MIN_MARGIN_M in place of epsilon. In a corridor 2.2 r
  wide these are a chain of nodes along its axis, each centred where it stands.
- A node is kept only if it lies outside every remembered point's circle (O_i, r + u_i); a node
  nearer than r + u_i + epsilon to one is pushed out along its normal (``PUSH_OUT`` passes),
  and dropped if it is still unsafe. The remembered points stand for the returns up to 0.18 r
  away (one per thinning cell), more than epsilon: each scan's own returns, at full resolution,
  push its new nodes out and drop the live nodes they leave without epsilon (else a node inside
  r + u_i of a seen return is an S_1 whose lane from C, checked against the scan, is safe or
  not as the beams sample the surface). There is one node per anchor cell
  (``ANCHOR_CELL_FACTOR`` r) and normal direction (directions are whole multiples of the arc
  step), so that seeing a corner again adds nothing and every arc stays whole: the chord
  between two neighbouring nodes of an arc clears the corner, which a merge by position would
  break. A node is dropped when the point it was built on is cleared from the memory, or when
  new points leave it without its epsilon (the scans that see its corner again build it anew,
  pushed clear).

Edges are segments whose lane is safe (Sec. 3) against the remembered points with r + u_i, u_i
of eq. 2 seen from the current C (ObstacleMemory.uncertainty_from); edges from C are also
checked against the current scan's own OPF at full resolution. Unknown space is free. An edge
touches only the points of the coarse cells within r + max u_i of it (the memory's sorted
keys). A lane test that fails names the point that blocks it, a *witness*: each node keeps
the witnesses of its lanes (and its anchor point) during a search, and they are tried on its
other candidate edges at once, vectorised, before any full test; the witness of a blocked
edge is kept across searches (by its memory cell) and tried first next time. A witness is a
point of the very test it stands for, with its r + u_i from the current C, so the verdicts are
those of the full test: only the number of full tests changes.

Search is lazy A* (edges are checked when a node is taken off the open list, which is where
A* needs them): the cheapest safe chain C -> S_1 -> ... -> G, an edge costing its length plus
``memory_unseen_cost`` times its length through space no beam has crossed (rule 17,
seen_space.py; 0: the shortest chain). The heuristic is the larger of |n G| and the way to G
round the remembered walls (rule 20, free_space_bound.py: a raster of the cells no lane may
enter, searched breadth-first from G), plus that factor times the part of |n G| inside the
unseen disc round G, which every way to G crosses: a lower bound. That raster also keeps from
the open list the edges that run through a wall (their ends' levels differ too much), and the
nodes it finds cut off from G. The bound is not consistent, so a node closed once is re-opened
when a cheaper way to it turns up, by an edge checked at once (its children keep a true
ancestor). Node-to-node
edges are first tried up to ``memory_edge_max_m``; only if that finds no chain are all pairs
tried, so a verdict never rests on the length limit. When no chain exists, the same search
with every u_i = 0 (pure r) tells whether only the uncertainty closes the way (issue 10: such
a gap must be looked at from closer), and the first edge of that relaxed chain that u closes
names the gap: the nearest blocking point on each side of it.

A search can be spread over several cycles (start_search, advance_search: at most so many
steps per call). It keeps its C, C's scan and a snapshot of the memory, so that it ends with
the chain a whole search from C would have given then; the caller checks that chain against
what was seen since (navigator._joined).
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
import heapq
import math

import numpy as np

from nav_subgoal.planner.boundaries import BoundaryField
from nav_subgoal.planner.exits import LEFT, RIGHT
from nav_subgoal.planner.free_space_bound import FreeSpaceBound, may_be_safe
from nav_subgoal.planner.obstacle_memory import (
    angular_term,
    cell_indices,
    cell_keys,
    dilate_coarse,
    lane_prefix_share,
    lane_sq_distances,
    MemoryUpdate,
    ObstacleMemory,
    pairs_near_keys,
)
from nav_subgoal.planner.obstacle_points import ObstaclePointField, uncertainty_from_term
from nav_subgoal.planner.params import PlannerParams
from nav_subgoal.planner.range_average import triple_noise_sigma_m
from nav_subgoal.planner.safety import LANE_TOLERANCE_M, lane_distances

CHORD_FACTOR = 0.5       # corner headings over chords of at least 0.5 r
NOISE_CHORD_SIGMAS = 16.0  # and of at least 16 sigma of the boundaries' own range noise
HYSTERESIS_SIGMAS = 2.0   # a level is crossed again after a rise of 2 heading sigmas over it
EXTENSION_FACTOR = 4.0   # an end's last arc node is extended 4 r along the unseen back face
ANCHOR_CELL_FACTOR = 0.5  # one node per direction for the anchors within a cell of 0.5 r
LEVEL_SNAP = 1e-9         # a heading this close to a whole arc step (in steps) is on it
PUSH_OUT = 3             # passes that push a too-close node out along its normal
PASSAGE_CELL_FACTOR = 0.25  # rule 21 pairs one return per cell of r / 4 across a passage
PASSAGE_PARTNER_FACTOR = 0.125  # with one return per cell of r / 8 on the other side
PASSAGE_MIN_MARGIN_M = 0.002  # rule 21: a passage node keeps at least this over r + u_i
PASSAGE_NOISE_SIGMAS = 3.0  # and is made only where the passage leaves 3 range sigmas more
_PASSAGE_BINS = 1 << 14   # sets a passage node's direction bins apart from the arcs' ones
_KEY_OFFSET = 1 << 23     # shifts anchor cells to non-negative in a node key
_START, _GOAL = -1, -2   # edge-cache ids of C and G
WITNESS_SLOTS = 4          # blocking points kept per node during a search (the first: its anchor)
CACHE_REACH_SLACK = 0.5   # a safe lane is cached with the cells within r + max u + 0.5 r
CACHE_MAX_EDGES = 500_000  # blocked edges remembered across searches (then forgotten at once)
REOPEN_MARGIN_M = 1e-9    # a closed node is re-opened for a way cheaper by more than this
# Dropped nodes are removed from the node arrays between searches once there are this many
# and at least as many as live ones (nodes come and go with every scan: without it the arrays
# grow by the nodes dropped, about 10 a scan in a maze, for as long as the robot runs).
COMPACT_MIN_DROPPED = 1024


@dataclass(frozen=True)
class Gap:
    """The nearest pair of points that closes a chain only through their uncertainty."""

    segment_xy: np.ndarray      # (2, 2): the edge of the u = 0 chain that u closes
    points_xy: np.ndarray       # (2, 2): the blocking point left of the edge, then right
    uncertainty_m: np.ndarray   # (2,): their u_i (NaN where a side has no point)
    width_m: float              # |O_left O_right| (inf when one side is open)
    distance_m: float           # from C to the nearer of the pair


@dataclass(frozen=True)
class ChainPlan:
    """The shortest safe chain C -> S_1 -> ... -> G, or the verdict that there is none."""

    found: bool
    waypoints_xy: np.ndarray             # (K, 2) S_1 .. S_K = G (C not included)
    length_m: float                      # |C S_1| + ... + |S_K-1 G|; inf when not found
    # G and every place within the goal tolerance of it lie in some circle (O_i, r less the
    # point's noise margin): u_i = 0, the points alone prove it (rule 19; u_i: a closer look)
    goal_inside: bool = False
    start_inside: bool = False           # C lies in some circle (O_i, r) (contact)
    # Only when no chain is found (None otherwise):
    chain_without_uncertainty: bool | None = None   # a chain exists with every u_i = 0
    relaxed_waypoints_xy: np.ndarray | None = None  # that chain
    gap: Gap | None = None               # where u closes it (the first such edge from C)
    expansions: int = 0                  # nodes taken off the open list (all searches)
    edge_checks: int = 0                 # lanes evaluated (not answered by the cache)
    center_xy: np.ndarray | None = None  # the C the search started from

    @property
    def subgoal_xy(self) -> np.ndarray | None:
        """Return S_1, the subgoal the controller tracks next (None when not found)."""
        return self.waypoints_xy[0] if self.found and len(self.waypoints_xy) else None


def _unseen_cost(seen, search: '_Witnesses', a: int, b: int, unseen_cost: float) -> float:
    """Return rule 17's extra cost of the edge from node a to node b (search indices).

    It is the factor times the edge's length through space no beam has crossed.
    """
    return unseen_cost * seen.unseen_length_m(search.xy(a), search.xy(b))


class SubgoalGraph:
    """Subgoal nodes over an ObstacleMemory, with cached lazy edges and A* (module docstring)."""

    def __init__(self, memory: ObstacleMemory, params: PlannerParams):
        self.memory = memory
        self._xy = np.zeros((0, 2))
        self._anchor = np.zeros(0, dtype=np.int64)      # memory cell key of the anchor point
        self._alive = np.zeros(0, dtype=bool)
        # per node, its serial number: the edge cache's id of it (never reused, so that the
        # arrays can drop dead nodes without touching the cache)
        self._serial = np.zeros(0, dtype=np.int64)
        self._next_serial = 0
        # per node, its (anchor cell of ANCHOR_CELL_FACTOR r, normal direction bin) key
        self._key = np.zeros(0, dtype=np.int64)
        # per node, an upper bound of max(r + u_i + epsilon - |node O_i|) over the remembered
        # points (exact when the node was made or last checked; new points raise it)
        self._crowding = np.zeros(0)
        # per node, epsilon less its own margin: 0, but epsilon - PASSAGE_MIN_MARGIN_M for a
        # passage node (rule 21); its crowding is measured with its own margin
        self._slack = np.zeros(0)
        self._cache: dict[tuple, tuple[bool, int, np.ndarray]] = {}
        self._goal_key: tuple[float, float] | None = None
        self._search = None                 # the search in progress (start_search)
        self.edge_checks = 0

    # ----------------------------------------------------------------- nodes
    @property
    def nodes_xy(self) -> np.ndarray:
        """Return the positions of the live nodes (V, 2)."""
        return self._xy[self._alive]

    @property
    def node_count(self) -> int:
        """Return the number of live nodes."""
        return int(self._alive.sum())

    @property
    def stored_count(self) -> int:
        """Return the number of nodes held in the arrays, live or dropped (see compact)."""
        return int(self._alive.size)

    def clear(self) -> None:
        """Forget every node and cached edge."""
        self._xy = np.zeros((0, 2))
        self._anchor = np.zeros(0, dtype=np.int64)
        self._alive = np.zeros(0, dtype=bool)
        self._serial = np.zeros(0, dtype=np.int64)
        self._key = np.zeros(0, dtype=np.int64)
        self._crowding = np.zeros(0)
        self._slack = np.zeros(0)
        self._cache.clear()
        self._search = None

    def add_scan(self, opf: ObstaclePointField, obf: BoundaryField, params: PlannerParams,
                 update: MemoryUpdate, reading_sigma_m: float = 0.0) -> int:
        """Update the nodes after ``memory.update`` with this scan; return the nodes added.

        Drops nodes whose anchor was cleared and nodes that new points make unsafe, then adds
        the end exits, corner nodes and passage nodes of the scan's boundaries.
        ``reading_sigma_m``: the range noise of one reading when the field's points are
        averaged or fitted (rules 9, 14, 15), which leave some of them (corners, rims) as noisy
        as that; 0: read off the boundaries.
        """
        self._drop_stale(update, params)
        returns = _own_returns(opf, params, self.memory)
        self._drop_crowded_by_scan(returns, params)
        self._compact()
        own = opf.size - opf.remembered_count
        if own == 0 or obf.count == 0:
            return 0
        runs = _Runs(opf.points_xy, obf, own)
        if runs.count == 0:
            return 0
        # the observation's angular term (>= the memory's smallest), as the nodes' u
        angular = angular_term(opf.range_m, opf.angular_resolution_rad, params,
                               opf.noise_margin_m)
        # range noise read off the scan's own boundaries (README: corner nodes under range
        # noise), or one reading's
        noise = max(boundary_noise_m(runs, opf.sensor_pose.xy), reading_sigma_m)
        xy, normals, anchors, anchor_xy = self._candidates(opf, obf, runs, angular, noise,
                                                           params)
        added = self._add_nodes(xy, normals, anchors, anchor_xy, params, returns)
        return added + self._add_passages(runs, angular, noise, params, returns)

    def _add_nodes(self, xy, normals, anchors, anchor_xy, params: PlannerParams,
                   returns: _KeyedPoints) -> int:
        """Add the candidates whose key no live node has, pushed clear (PUSH_OUT)."""
        if xy.shape[0] == 0:
            return 0
        bins = np.round(np.arctan2(normals[:, 1], normals[:, 0])
                        / _arc_step(params.memory_corner_step_rad)).astype(np.int64)
        near = np.floor(anchor_xy / (ANCHOR_CELL_FACTOR * params.effective_radius_m))
        keys = _node_keys(near.astype(np.int64), bins)
        # the first candidate of each key that no live node has yet
        unique, first = np.unique(keys, return_index=True)
        fresh = np.sort(first[~np.isin(unique, self._key[self._alive])])
        if fresh.size == 0:
            return 0
        xy, keep, crowding = self._push_out(xy[fresh], normals[fresh], params, returns)
        new = np.flatnonzero(keep)
        added = int(new.size)
        if added:
            self._append(xy[new], anchors[fresh[new]], keys[fresh[new]], crowding[new],
                         np.zeros(added))
        return added

    def _append(self, xy, anchors, keys, crowding, slack) -> None:
        added = xy.shape[0]
        self._xy = np.vstack((self._xy, xy))
        self._anchor = np.concatenate((self._anchor, anchors.astype(np.int64)))
        self._key = np.concatenate((self._key, keys))
        self._crowding = np.concatenate((self._crowding, crowding))
        self._slack = np.concatenate((self._slack, slack))
        self._alive = np.concatenate((self._alive, np.ones(added, dtype=bool)))
        self._serial = np.concatenate((self._serial, self._next_serial + np.arange(added)))
        self._next_serial += added

    def _add_passages(self, runs: _Runs, angular: np.ndarray, noise_m: float,
                      params: PlannerParams, returns: _KeyedPoints) -> int:
        """Add nodes on the middle line of passages too narrow for epsilon (rule 21).

        A return P of the scan whose nearest return Q of another boundary lies at w with
        2 r + u_P + u_Q <= w < 2 (r + u + epsilon) (u the larger of the two) bounds a passage
        the disc passes (eq. 4 kept the two apart) but where no node keeps epsilon: a node at
        the middle of [P Q] keeps w / 2 - r - u from both (as the memoryless "Narrow gaps"
        exits share their margin). Its own margin is PASSAGE_MIN_MARGIN_M in place of epsilon:
        it is made, and kept while every remembered point and return (each with its u_i, which
        a farther view widens) leaves it that much over r + u_i; in a corridor 2.2 r wide the
        middles of its walls' returns are a chain of nodes along its axis, each centred where
        it stands (an edge from a node before the mouth to one after the exit must run within
        a few mm of the axis over the whole length). Under range noise (``noise_m``, the
        sigma the corner nodes use too) a middle is off the axis by as much as its pair's
        noise: the passage must leave PASSAGE_NOISE_SIGMAS sigma more.
        """
        if runs.count < 2:
            return 0
        r, eps = params.effective_radius_m, params.exit_clearance_m
        found = _passage_middles(runs, angular[runs.idx], r, eps,
                                 PASSAGE_MIN_MARGIN_M + PASSAGE_NOISE_SIGMAS * noise_m)
        if found is None:
            return 0
        xy, axis, at = found
        bins = np.round(np.mod(np.arctan2(axis[:, 1], axis[:, 0]), math.pi)
                        / _arc_step(params.memory_corner_step_rad)).astype(np.int64)
        near = np.floor(xy / (ANCHOR_CELL_FACTOR * r)).astype(np.int64)
        keys = _node_keys(near, bins + _PASSAGE_BINS)
        unique, first = np.unique(keys, return_index=True)
        fresh = np.sort(first[~np.isin(unique, self._key[self._alive])])
        if fresh.size == 0:
            return 0
        xy = xy[fresh]
        over = np.maximum(self._intrusion(xy, params), self._intrusion_of(xy, returns, params,
                                                                          0.0))
        crowding = over + PASSAGE_MIN_MARGIN_M
        new = np.flatnonzero(crowding <= LANE_TOLERANCE_M)
        if new.size == 0:
            return 0
        anchors = self.memory.cell_keys_of(runs.q[at[fresh[new]]])
        self._append(xy[new], anchors, keys[fresh[new]], crowding[new],
                     np.full(new.size, eps - PASSAGE_MIN_MARGIN_M))
        return int(new.size)

    def _compact(self) -> None:
        """Remove the dropped nodes from the arrays, between searches (bounded memory).

        Only when no search runs (a search holds node indices) and the dropped nodes are at
        least COMPACT_MIN_DROPPED and as many as the live ones, so that the copy costs O(1)
        per node dropped. The live nodes keep their order and their serials, the cache's
        ids, so nothing a search decides changes.
        """
        dropped = self._alive.size - int(self._alive.sum())
        if self._search is not None or dropped < max(COMPACT_MIN_DROPPED,
                                                       self._alive.size - dropped):
            return
        keep = self._alive
        self._xy, self._anchor, self._key = self._xy[keep], self._anchor[keep], self._key[keep]
        self._crowding, self._serial = self._crowding[keep], self._serial[keep]
        self._slack = self._slack[keep]
        self._alive = np.ones(self._xy.shape[0], dtype=bool)

    def _drop_stale(self, update: MemoryUpdate, params: PlannerParams) -> None:
        """Drop the nodes whose anchor was cleared, and those new points crowd (see below).

        Nodes in or next to a coarse cell where points were inserted or removed are checked
        again: a node that the points leave without its epsilon goes (its chords would no
        longer clear them); the scans that see its corner again build it anew, pushed clear.
        Each node's crowding bound is raised by the points inserted near it; removed and
        sharpened points only lower the true value, so a node whose bound clears is clear,
        one that a new point crowds is crowded, and only the others are measured again.
        """
        alive = np.flatnonzero(self._alive)
        if alive.size == 0:
            return
        dead = alive[np.isin(self._anchor[alive], update.removed_keys)]
        raised = self._crowding.copy()
        by_new = self._crowded_by(update.inserted_keys, alive, params) - self._slack[alive]
        raised[alive] = np.maximum(raised[alive], by_new)
        if update.changed_coarse.size:
            near = np.flatnonzero(np.isin(self.memory.coarse_cells_of(self._xy[alive]),
                                          dilate_coarse(update.changed_coarse)))
            unsure = near[(raised[alive[near]] > LANE_TOLERANCE_M)
                          & ~(by_new[near] > LANE_TOLERANCE_M)]
            if unsure.size:
                raised[alive[unsure]] = self._intrusion(self._xy[alive[unsure]], params,
                                                        params.exit_clearance_m) \
                    - self._slack[alive[unsure]]
            crowded = alive[near[raised[alive[near]] > LANE_TOLERANCE_M]]
            dead = np.union1d(dead, crowded)
        self._crowding = raised
        self._alive[dead] = False

    def _crowded_by(self, keys: np.ndarray, nodes: np.ndarray,
                    params: PlannerParams) -> np.ndarray:
        """Return, per node, max(r + u_i + epsilon - |node O_i|) over the points of ``keys``."""
        memory = self.memory
        if keys.size == 0 or nodes.size == 0 or memory.size == 0:
            return np.full(nodes.size, -np.inf)
        pos = np.minimum(np.searchsorted(memory.keys, keys), memory.size - 1)
        pos = pos[memory.keys[pos] == keys]          # inserted and still remembered (sorted)
        points = _KeyedPoints(memory.points_xy[pos], memory.angular_m[pos], memory.keys[pos])
        return self._intrusion_of(self._xy[nodes], points, params, params.exit_clearance_m)

    def _drop_crowded_by_scan(self, returns: _KeyedPoints,
                              params: PlannerParams) -> None:
        """Drop the live nodes that a return of this scan leaves without their epsilon.

        The memory keeps one point per thinning cell, up to 0.18 r from the returns it stands
        for, more than epsilon: a node clear of the remembered points by epsilon may lie inside
        (O_i, r + u_i) of a return the scan sees. The lane [C S_1] is checked against the scan
        at full resolution, so such a node is a first subgoal whose lane is safe or not as the
        beams happen to sample the surface near it: the chain flips to a node on the other
        side of C and back, and the robot turns in place for ever. Scans that see its corner
        again build it anew, pushed clear of the returns as well.
        """
        alive = np.flatnonzero(self._alive)
        if alive.size == 0 or returns.xy.shape[0] == 0:
            return
        crowded = self._intrusion_of(self._xy[alive], returns, params,
                                       params.exit_clearance_m) - self._slack[alive] \
            > LANE_TOLERANCE_M
        self._alive[alive[crowded]] = False

    def _intrusion_of(self, xy: np.ndarray, points: _KeyedPoints, params: PlannerParams,
                      extra_m: float) -> np.ndarray:
        """Return, per position, max(r + u_i + extra - |P O_i|) over some points (O_i, u_i).

        The points are a scan's own returns or some remembered points, with their angular
        terms as u_i. Every pair nearer than r + extra + max u_i is measured (and some farther
        ones, whose value is negative): only the positions in reach of the points' box, and
        the fewer of those and the points are the queries. Where no point is near, -inf.
        """
        out = np.full(xy.shape[0], -np.inf)
        if xy.shape[0] == 0 or points.xy.shape[0] == 0:
            return out
        memory = self.memory
        extra = params.effective_radius_m + extra_m
        reach = extra + points.angular_max
        at = np.flatnonzero(((xy >= points.lo_xy - reach) & (xy <= points.hi_xy + reach))
                            .all(axis=1))
        q = xy[at]
        if at.size <= points.xy.shape[0]:
            n, point = pairs_near_keys(points.keys, memory.spacing_m, q, reach)
        else:
            keys = memory.cell_keys_of(q)
            order = np.argsort(keys, kind='stable')
            point, k = pairs_near_keys(keys[order], memory.spacing_m, points.xy, reach)
            n = order[k]
        if n.size == 0:
            return out
        o = points.xy
        value = extra + points.angular[point] - np.hypot(q[n, 0] - o[point, 0],
                                                         q[n, 1] - o[point, 1])
        np.maximum.at(out, at[n], value)
        return out

    def _candidates(self, opf: ObstaclePointField, obf: BoundaryField, runs: _Runs,
                    angular: np.ndarray, noise: float,
                    params: PlannerParams) -> tuple[np.ndarray, ...]:
        """Return candidate node positions, outward normals, anchor cell keys and anchors.

        Per boundary of ``runs`` (the scan's own points of ``obf``), in order: its right end's
        arc, its left end's arc (Sec. 5's point exits; none for a closed ring round C, none
        where the memory continues the outline), its corner nodes; all boundaries at once.
        ``angular`` is each OPF point's angular term, ``noise`` the scan's range sigma.
        """
        r, eps = params.effective_radius_m, params.exit_clearance_m
        step = _arc_step(params.memory_corner_step_rad)
        # under range noise, chords long enough that it does not read as turning, and a level
        # the heading is taken back over is held; without noise, 0.5 r chords, no hysteresis
        chord = max(CHORD_FACTOR * r, NOISE_CHORD_SIGMAS * noise)
        band = HYSTERESIS_SIGMAS * math.sqrt(2.0) * noise / chord / step    # in arc steps
        parts = []                          # (run, kind, xy, normal, OPF index) per part
        if not obf.closed:                  # a closed ring round C has no ends
            ends = [_end_arcs(runs, side, opf.sensor_pose.xy, angular, r, eps, chord, step)
                    for side in (RIGHT, LEFT)]
            end = np.concatenate([e[0] for e in ends])
            xy = np.concatenate([e[1] for e in ends])
            q_end = runs.q[end]
            # the memory has the outline beyond an end: no arc
            seen = self._continued(q_end, xy[:, xy.shape[1] // 2] - q_end, params)
            for kind, (end, xy, normal) in enumerate(ends):
                arcs = np.flatnonzero(~seen[kind * runs.count:(kind + 1) * runs.count])
                per = xy.shape[1]
                parts.append((np.repeat(arcs, per), kind, xy[arcs].reshape(-1, 2),
                              normal[arcs].reshape(-1, 2),
                              np.repeat(runs.idx[end[arcs]], per)))
        run, xy, normal, at = _corners(runs, angular, r, eps, chord, step, band)
        parts.append((run, 2, xy, normal, at))
        run = np.concatenate([part[0] for part in parts])
        kind = np.concatenate([np.full(part[0].size, part[1]) for part in parts])
        order = np.lexsort((kind, run))     # stable: within a part, its own order
        xy = np.concatenate([part[2] for part in parts])[order]
        n = np.concatenate([part[3] for part in parts])[order]
        i = np.concatenate([part[4] for part in parts]).astype(np.int64)[order]
        from_opf = opf.points_xy[i]
        anchors = self.memory.cell_keys_of(from_opf)
        return xy, n, anchors, from_opf

    def _continued(self, end_xy: np.ndarray, ahead: np.ndarray,
                   params: PlannerParams) -> np.ndarray:
        """Return, per boundary end, whether remembered points continue the outline beyond it.

        Beyond the end (``ahead``: the middle of its arc) lies a disc of radius
        0.45 rho centred 0.5 rho ahead: a remembered point in it joins the end (eq. 4 with
        u = 0), so the end is a break of this scan's view (a grazing angle, an occluder),
        not the end of the outline, and needs no arc.
        """
        rho = params.rho_m
        out = np.zeros(end_xy.shape[0], dtype=bool)
        norm = np.hypot(ahead[:, 0], ahead[:, 1])
        ok = np.flatnonzero(norm >= 1e-12)
        if ok.size == 0 or self.memory.size == 0:
            return out
        centre = end_xy[ok] + (0.5 * rho / norm[ok])[:, None] * ahead[ok]
        query, pts = self.memory.pairs_near(centre, 0.45 * rho)
        o = self.memory.points_xy[pts]
        hit = np.hypot(o[:, 0] - centre[query, 0], o[:, 1] - centre[query, 1]) < 0.45 * rho
        out[ok[np.unique(query[hit])]] = True
        return out

    def _intrusion(self, xy: np.ndarray, params: PlannerParams, extra_m: float = 0.0,
                   also_m: float | None = None):
        """Return, per point, max(r + u_i + extra - |P O_i|) over the remembered points.

        With ``also_m`` (<= extra_m) also the same with that extra, from the same points (a
        point farther than r + u_i + also_m gives a negative value, as none would).
        """
        r = params.effective_radius_m
        reach = r + float(self._max_angular()) + extra_m
        outs = [np.full(xy.shape[0], -np.inf) for _ in range(1 if also_m is None else 2)]
        query, pts = self.memory.pairs_near(xy, reach)
        if pts.size:
            o = self.memory.points_xy[pts]
            d = np.hypot(xy[query, 0] - o[:, 0], xy[query, 1] - o[:, 1])
            starts = np.flatnonzero(np.diff(query, prepend=-1))  # query is non-decreasing
            for out, extra in zip(outs, (extra_m, also_m)):
                value = r + self.memory.angular_m[pts] + extra - d
                out[query[starts]] = np.maximum.reduceat(value, starts)
        return outs[0] if also_m is None else outs

    def _push_out(self, xy: np.ndarray, normals: np.ndarray, params: PlannerParams,
                  returns: _KeyedPoints | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Move nodes that are too close out along their normal (up to PUSH_OUT passes).

        Too close: nearer than r + u_i + epsilon to a remembered point or, with ``returns``
        (the scan's own returns and their angular terms), to one of those. Returns the
        positions, whether each lies outside every circle (O_i, r + u_i) of the memory and
        clears the returns by epsilon (:meth:`_drop_crowded_by_scan` keeps no other), and
        its intrusion with epsilon (the crowding of a new node).
        """
        eps = params.exit_clearance_m

        def measure(at: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            intrusion, flat = self._intrusion(at, params, eps, also_m=0.0)
            if returns is not None:
                by_scan = self._intrusion_of(at, returns, params, eps)
                intrusion, flat = np.maximum(intrusion, by_scan), np.maximum(flat, by_scan)
            return intrusion, flat

        xy = xy.copy()
        intrusion, flat = measure(xy)
        for _ in range(PUSH_OUT):
            bad = np.flatnonzero(intrusion > LANE_TOLERANCE_M)
            if bad.size == 0:
                break
            xy[bad] += normals[bad] * intrusion[bad, None]
            # only the moved nodes see other distances
            intrusion[bad], flat[bad] = measure(xy[bad])
        return xy, flat <= LANE_TOLERANCE_M, intrusion

    def _max_angular(self) -> float:
        return self.memory.angular_max_m

    # ----------------------------------------------------------------- edges
    def segment_is_safe(self, a_xy: np.ndarray, b_xy: np.ndarray, params: PlannerParams,
                        center_xy: np.ndarray, opf: ObstaclePointField | None = None,
                        with_uncertainty: bool = True) -> bool:
        """Return True if [AB] is safe for every remembered point (and ``opf``'s), Sec. 3.

        u_i is eq. 2's seen from ``center_xy``; ``with_uncertainty`` False uses u_i = 0.
        """
        self.edge_checks += 1
        lanes = _Lanes(self.memory, center_xy, params, opf, with_uncertainty)
        return lanes.blocker(np.asarray(a_xy, dtype=float), np.asarray(b_xy, dtype=float),
                             with_opf=True) is None

    def safe_share(self, a_xy: np.ndarray, b_xy: np.ndarray, params: PlannerParams,
                   center_xy: np.ndarray, opf: ObstaclePointField | None = None) -> float:
        """Return the largest t in [0, 1] with the lane of [A, A + t (B - A)] safe (Sec. 3).

        For the remembered points (and ``opf``'s) as :meth:`segment_is_safe` tests them, u_i
        seen from ``center_xy``: rule 18's farthest point of a lane, exactly.
        """
        a, b = np.asarray(a_xy, dtype=float), np.asarray(b_xy, dtype=float)
        lanes = _Lanes(self.memory, center_xy, params, opf, True)
        share = 1.0
        if lanes.opf is not None:
            share = lane_prefix_share(lanes.opf_x, lanes.opf_y, lanes.opf_l2, a[0], a[1],
                                      b[0], b[1])
        idx = self.memory.lane_indices(a, b, lanes.reach)
        if idx.size:
            p = lanes.xy[idx]
            share = min(share, lane_prefix_share(p[:, 0], p[:, 1], lanes.limits2(idx), a[0],
                                                 a[1], b[0], b[1]))
        return share

    def _cells_near(self, a: np.ndarray, b: np.ndarray, reach: float) -> np.ndarray:
        """Coarse cells whose square comes within ``reach`` of [AB] (exactly, by centre)."""
        size = self.memory.coarse_cell_m
        lo = np.minimum(a, b) - reach
        hi = np.maximum(a, b) + reach
        cells = self.memory.coarse_cells_in_box(lo, hi)
        if cells.size <= 4:
            return cells
        centres = self.memory.coarse_centres(cells)
        d = lane_distances(centres, a, b)
        return cells[d <= reach + size * math.sqrt(0.5)]

    # ----------------------------------------------------------------- search
    def plan(self, center_xy: np.ndarray, goal_xy: np.ndarray, params: PlannerParams,
             opf: ObstaclePointField | None = None) -> ChainPlan:
        """Return the shortest safe chain from C to G over the nodes (see the module docstring).

        ``opf`` is the current scan's field: the first segment [C S_1] is also checked
        against it at full resolution. The whole search runs now; see :meth:`start_search`
        for one spread over several cycles.
        """
        self.start_search(center_xy, goal_xy, params, opf)
        return self.advance_search(0)

    @property
    def searching(self) -> bool:
        """Return True while a search started by :meth:`start_search` has not finished."""
        return self._search is not None

    def start_search(self, center_xy: np.ndarray, goal_xy: np.ndarray, params: PlannerParams,
                     opf: ObstaclePointField | None = None) -> None:
        """Begin the search of :meth:`plan` from C; :meth:`advance_search` runs it.

        The search keeps C, its scan and a snapshot of the memory as it is at the search's
        first step (the first :meth:`advance_search`), so its result is the one :meth:`plan`
        would give then, whatever the memory learns meanwhile (ChainPlan.center_xy says from
        where; the caller checks it against what came since). A search still running is
        dropped.
        """
        self._search = self._search_steps(np.array(center_xy, dtype=float),
                                          np.array(goal_xy, dtype=float), params, opf)

    def advance_search(self, max_steps: int) -> ChainPlan | None:
        """Run the search for up to ``max_steps`` steps (0: to its end); None if unfinished.

        A step is one node taken off the open list (expanded, or its edge tested and found
        unsafe) or one of the few tests around the searches; its cost grows with the number
        of nodes (each step is vectorised over them).
        """
        if self._search is None:
            raise RuntimeError('no search was started')
        try:
            for _ in (range(max_steps) if max_steps > 0 else iter(int, 1)):
                next(self._search)
        except StopIteration as done:
            self._search = None
            return done.value
        return None

    def cancel_search(self) -> None:
        """Drop the search in progress, if any."""
        self._search = None

    def _search_steps(self, c: np.ndarray, g: np.ndarray, params: PlannerParams,
                      opf: ObstaclePointField | None):
        """Run the search of :meth:`plan` as a generator that yields after each step."""
        memory = self.memory.snapshot()
        goal_key = (float(g[0]), float(g[1]))
        if goal_key != self._goal_key:         # edges to G were cached for another goal
            self._cache = {k: v for k, v in self._cache.items() if _GOAL not in k}
            self._goal_key = goal_key
        if len(self._cache) > CACHE_MAX_EDGES:
            self._cache.clear()
        checks0 = self.edge_checks
        lanes = _Lanes(memory, c, params, opf, True)
        flat = _Lanes(memory, c, params, opf, False)
        start_inside = flat.blocker(c, c, with_opf=True) is not None
        goal_inside = flat.covers(g, params.goal_tolerance_m)               # rule 19
        expansions = 0
        ids = np.flatnonzero(self._alive)
        # a node the robot stands on is not a subgoal (it is reached)
        ids = ids[np.hypot(self._xy[ids, 0] - c[0], self._xy[ids, 1] - c[1])
                  > params.subgoal_tolerance_m]
        xy = np.vstack((self._xy[ids], c, g))
        px, py = np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1])
        # one set of witnesses for both passes: the lanes are the same, only longer edges
        search = _Witnesses(lanes, px, py, self._anchor[ids], ids.size)
        yield
        # the way round the remembered walls bounds every chain from below (A*'s heuristic);
        # its radius is the least lane limit of both passes (with u_i, and u_i = 0)
        free = FreeSpaceBound(lanes.xy, lanes.r + min(lanes.floor_m, 0.0) - LANE_TOLERANCE_M,
                              g, xy)
        search.bound, search.level, search.level_cell_m = \
            free.lower_bound_m(xy), free.levels(xy), free.cell_m
        yield
        for limit in (params.memory_edge_max_m, math.inf):
            chain, n = yield from self._astar(ids, xy, search, limit, params.memory_unseen_cost)
            expansions += n
            if chain is not None or params.memory_edge_max_m == math.inf:
                break
        if chain is not None:
            length = chain_length_m(c, chain)
            return ChainPlan(True, chain, length, goal_inside, start_inside,
                             expansions=expansions, edge_checks=self.edge_checks - checks0,
                             center_xy=c)
        relaxed, n = yield from self._astar(ids, xy, search.relaxed(flat), math.inf,
                                            params.memory_unseen_cost)
        expansions += n
        yield
        gap = self._gap(c, relaxed, params, opf, memory) if relaxed is not None else None
        return ChainPlan(False, np.zeros((0, 2)), math.inf, goal_inside, start_inside,
                         chain_without_uncertainty=relaxed is not None,
                         relaxed_waypoints_xy=relaxed, gap=gap, expansions=expansions,
                         edge_checks=self.edge_checks - checks0, center_xy=c)

    def _astar(self, ids: np.ndarray, xy: np.ndarray, search: _Witnesses, edge_max: float,
               unseen_cost: float = 0.0):
        """Lazy A* (a generator: it yields once per step and returns (chain, expansions)).

        An edge is checked when its far node is taken off the open list, and so is its cost:
        its length plus ``unseen_cost`` times its length through space no beam has crossed
        (rule 17, the memory's seen space). The open list holds each node at the cost through
        its best tentative parent among the closed nodes, the Euclidean length for an edge not
        yet checked (a lower bound, so the search stays exact).

        When a node's edge turns out unsafe, or dearer than its length, the next best closed
        parent is found (vectorised, each parent at the cost known so far) and the node goes
        back on the list, so the result is the cheapest chain of safe edges. The points that
        block a node's edges (its witnesses, and every node's anchor point) are tried on its
        other candidate parents at once, before any of them gets the full lane test: a
        witness in a lane is a point of the lane test, so this never changes a verdict.
        ``xy`` holds the nodes ``ids``, then C, then G.
        """
        m = ids.size
        start, goal = m, m + 1
        px, py = search.px, search.py
        seen = search.lanes.memory.seen_space
        euclid = np.hypot(px - xy[goal, 0], py - xy[goal, 1])
        h = np.maximum(euclid, search.bound)   # round the walls (free_space_bound.py)
        if unseen_cost > 0.0:          # any way to G crosses the unseen disc round it
            h += unseen_cost * np.minimum(euclid, seen.unseen_radius_m(xy[goal]))
        h[start] = euclid[start]       # C may stand in a blocked cell (then no lane is safe)
        to_goal = np.isfinite(h)       # a node the bound finds cut off from G has no chain
        closed = np.zeros(m + 2, dtype=bool)
        # closed once: such a node is re-opened only by a parent whose edge is checked at
        # once (the bound is not consistent), so a node with children never gets a parent
        # that is not yet known safe, and no chain runs back through its own children
        settled = np.zeros(m + 2, dtype=bool)
        best = np.full(m + 2, np.inf)
        parent = np.full(m + 2, -1, dtype=np.int64)
        charged = np.zeros(m + 2, dtype=bool)  # best[n] holds its edge's full cost
        extra: dict[int, dict[int, float]] = {}  # per node, the unseen cost of edges checked
        # per node, a lower bound of its cost through any closed parent but its own: an edge
        # whose unseen cost keeps it below this needs no search for another parent
        runner_up = np.full(m + 2, np.inf)
        best[start] = 0.0
        heap = [(float(h[start]), start)]
        cache_id = np.concatenate((self._serial[ids], [_START, _GOAL])).tolist()
        expansions = 0
        while heap:
            f, n = heapq.heappop(heap)
            if closed[n] or not abs(f - (best[n] + h[n])) <= 1e-9 * (1.0 + f):
                continue                       # closed already, or a stale entry
            yield                              # one step: this node's edge, or its expansion
            par = int(parent[n])
            if par >= 0 and not charged[n]:
                known = extra.setdefault(n, {})
                if unseen_cost > 0.0 and par not in known:     # the edge's cost first
                    known[par] = _unseen_cost(seen, search, par, n, unseen_cost)
                    best[n] += known[par]
                    if best[n] > runner_up[n]:     # another parent may now be cheaper
                        self._reparent(n, closed, best, parent, charged, runner_up, known,
                                       search, edge_max, start, goal, h, heap,
                                       unseen_cost, seen)
                        continue
                if not self._edge_ok(par, n, cache_id, search, start):
                    search.bad(n)[par] = True
                    self._reparent(n, closed, best, parent, charged, runner_up, known,
                                   search, edge_max, start, goal, h, heap, unseen_cost, seen)
                    continue
                charged[n] = True
                if heap and best[n] + h[n] > heap[0][0]:
                    heapq.heappush(heap, (float(best[n] + h[n]), n))
                    continue                   # no longer the cheapest open node
            closed[n] = settled[n] = True
            if n == goal:
                break
            expansions += 1
            d = np.hypot(px - px[n], py - py[n])
            gk = best[n] + d
            offered = to_goal.copy()
            if n != start:
                offered[:m] &= d[:m] <= edge_max
            offered[start] = False
            if search.level[n] >= 0:           # an edge through a wall is not offered
                offered &= may_be_safe(search.level, search.level[n], d, search.level_cell_m)
            again = np.flatnonzero(offered & settled & (gk < best - REOPEN_MARGIN_M))
            if again.size:
                again = again[~search.prefilter(again, n)]
                for k in again.tolist():
                    self._reopen(k, n, gk, best, parent, closed, charged, extra, search,
                                 cache_id, start, h, heap, unseen_cost, seen)
            offered &= ~settled
            better = offered & (gk < best)
            # the parent that loses, or this one, is the other way for the runner-up
            np.minimum(runner_up, np.where(better, best, gk), out=runner_up, where=offered)
            improved = np.flatnonzero(better)
            if improved.size:                  # edges a known witness blocks are not tried
                improved = improved[~search.prefilter(improved, n)]
            best[improved] = gk[improved]
            parent[improved] = n
            charged[improved] = False
            for k, fk in zip(improved.tolist(), (gk[improved] + h[improved]).tolist()):
                heapq.heappush(heap, (fk, k))  # one push per improved node
        if not closed[goal]:
            return None, expansions
        path = []
        n = goal
        while n != start:
            path.append(xy[n])
            n = int(parent[n])
        return np.array(path[::-1]), expansions

    def _reopen(self, k: int, n: int, gk: np.ndarray, best: np.ndarray, parent: np.ndarray,
                closed: np.ndarray, charged: np.ndarray, extra: dict, search: _Witnesses,
                cache_id: list, start: int, h: np.ndarray, heap: list, unseen_cost: float,
                seen) -> None:
        """Give node k, closed once, parent n if that edge is safe and cheaper; re-open it.

        The edge's unseen cost and lane are checked now, so k's cost stays that of a chain
        known safe (charged) and it is never re-parented: its children keep a true ancestor.
        """
        known = extra.setdefault(k, {})
        if n not in known:
            known[n] = _unseen_cost(seen, search, n, k, unseen_cost) if unseen_cost > 0.0 \
                else 0.0
        cost = float(gk[k]) + known[n]
        if cost >= best[k] - REOPEN_MARGIN_M or search.bad(k)[n]:
            return
        if not self._edge_ok(n, k, cache_id, search, start):
            search.bad(k)[n] = True
            return
        best[k], parent[k], closed[k], charged[k] = cost, n, False, True
        heapq.heappush(heap, (float(cost + h[k]), k))

    @staticmethod
    def _reparent(n: int, closed: np.ndarray, best: np.ndarray, parent: np.ndarray,
                  charged: np.ndarray, runner_up: np.ndarray, extra: dict[int, float],
                  search: _Witnesses, edge_max: float, start: int, goal: int, h: np.ndarray,
                  heap: list, unseen_cost: float, seen) -> None:
        """Give node ``n`` its cheapest closed parent not known to be unsafe, and requeue it.

        Each parent at best + length + the unseen cost of its edge (``extra``, per parent),
        worked out for the cheapest until the cheapest has it: the node's cost is then exact
        and only the lane test of its edge is left. The runner-up becomes the next cheapest.
        """
        px, py = search.px, search.py
        bad = search.bad(n)
        cl = np.flatnonzero(closed & ~bad)
        d = np.hypot(px[cl] - px[n], py[cl] - py[n])
        ok = may_be_safe(search.level[cl], search.level[n], d, search.level_cell_m)
        if n != goal:
            ok &= (d <= edge_max) | (cl == start)
        cl, d = cl[ok], d[ok]
        best[n], parent[n], charged[n], runner_up[n] = np.inf, -1, False, np.inf
        cost = best[cl] + d
        exact = np.zeros(cl.size, dtype=bool)
        if extra:
            known = np.fromiter(extra.keys(), dtype=np.int64, count=len(extra))
            pos = np.searchsorted(cl, known)
            hit = pos < cl.size
            hit[hit] = cl[pos[hit]] == known[hit]
            cost[pos[hit]] += np.fromiter(extra.values(), dtype=float, count=len(extra))[hit]
            exact[pos[hit]] = True
        if cl.size == 0:
            return
        # the witnesses go to every parent, those whose unseen cost is known too: a witness
        # found since that cost was worked out may block its edge, and a parent left to the
        # lane test costs a search step (and a re-parenting) for each such edge
        blocked = search.prefilter(cl, n)
        if blocked.any():
            bad[cl[blocked]] = True
            cost[blocked] = np.inf
        while True:
            j = int(np.argmin(cost))
            if exact[j] or unseen_cost <= 0.0 or not np.isfinite(cost[j]):
                break
            extra[int(cl[j])] = e = _unseen_cost(seen, search, int(cl[j]), n, unseen_cost)
            cost[j] += e
            exact[j] = True
        if not np.isfinite(cost[j]):
            return
        best[n], parent[n] = cost[j], cl[j]
        if cost.size > 1:
            runner_up[n] = np.partition(cost, 1)[1]
        heapq.heappush(heap, (float(cost[j] + h[n]), n))

    def _edge_ok(self, par: int, n: int, cache_id: list, search: _Witnesses,
                 start: int) -> bool:
        """Return True if the edge from node ``par`` to node ``n`` is safe (Sec. 3).

        From an earlier search: a node-to-node lane safe from any C while no point was
        inserted near it since, or the point that blocked it if that still does; else the
        full lane test, whose blocking point becomes a witness of both ends (and its memory
        cell key the edge's cache entry).
        """
        i, j = cache_id[par], cache_id[n]
        key = (i, j) if i < j else (j, i)
        lanes = search.lanes
        if par != start:
            cached = self._cache.get(key)
            if isinstance(cached, tuple):
                if self._still_safe(cached, lanes):
                    return True
            elif cached is not None:
                w = lanes.point(cached)
                if w is not None and search.blocks(w, par, n):
                    search.add(n, w)
                    return False
        self.edge_checks += 1
        a, b = search.xy(par), search.xy(n)
        w = lanes.blocker(a, b, with_opf=par == start, robust=par != start)
        if w is None:
            if par != start and lanes.robust:
                memory = lanes.memory
                reach = lanes.r + memory.angular_max_m + CACHE_REACH_SLACK * lanes.r
                self._cache[key] = (lanes.with_u, memory.update_index, reach,
                                    memory.lane_cells(a, b, reach))
            return True
        search.add(par, w)
        if w[3] >= 0:                  # a scan point is a witness for lanes from C only
            search.add(n, w)
            if par != start:
                self._cache[key] = w[3]
        return False

    def _still_safe(self, cached: tuple, lanes: _Lanes) -> bool:
        """Return True if a lane found safe from any C is still safe (no new points near it).

        Only points inserted since can spoil it: in the cells within ``reach`` of it, or
        farther, when a larger angular term than any so far widens the reach.
        """
        with_u, stamp, reach, cells = cached
        memory = lanes.memory
        return (with_u or not lanes.with_u) and \
            lanes.r + memory.angular_max_m <= reach and \
            not memory.changed_since(cells, stamp, inserted=True, removed=False)

    @staticmethod
    def _gap(c, relaxed: np.ndarray, params, opf, memory: ObstacleMemory) -> Gap | None:
        """Name the gap: the first edge of the relaxed chain that u closes, and its jaws."""
        r = params.effective_radius_m
        pts = np.vstack((c, relaxed))
        for a, b in zip(pts[:-1], pts[1:]):
            idx = memory.indices_near_segment(a, b, r + memory.angular_max_m)
            o = memory.points_xy[idx]
            u = memory.uncertainty_from(c, idx, params)
            if opf is not None and opf.size and a is pts[0]:
                o = np.vstack((o, opf.points_xy))
                u = np.concatenate((u, opf.uncertainty_m))
            if o.shape[0] == 0:
                continue
            d = lane_distances(o, a, b)
            intrusion = r + u - d
            if not (intrusion > LANE_TOLERANCE_M).any():
                continue
            ab = b - a
            side = np.sign(ab[0] * (o[:, 1] - a[1]) - ab[1] * (o[:, 0] - a[0]))
            jaws, us = np.full((2, 2), np.nan), np.full(2, np.nan)
            for row, s in enumerate((1.0, -1.0)):
                on = side == s
                if not on.any():
                    continue
                # the point of this side that intrudes most (or comes nearest the lane)
                k = int(np.flatnonzero(on)[np.argmax(intrusion[on])])
                jaws[row], us[row] = o[k], u[k]
            width = float(np.hypot(*(jaws[0] - jaws[1]))) if np.isfinite(jaws).all() \
                else math.inf
            near = np.nanmin(np.hypot(jaws[:, 0] - c[0], jaws[:, 1] - c[1]))
            return Gap(np.array([a, b]), jaws, us, width, float(near))
        return None

    def chain_cells(self, center_xy: np.ndarray, waypoints_xy: np.ndarray,
                    params: PlannerParams) -> np.ndarray:
        """Return the coarse cells whose points the lanes of C -> waypoints could meet.

        Re-plan when a MemoryUpdate's ``changed_coarse`` meets them (``np.isin``): new or
        cleared points near the chain can spoil it or open a shorter one.
        """
        pts = np.vstack((np.asarray(center_xy, dtype=float), waypoints_xy))
        reach = params.effective_radius_m + self._max_angular()
        cells = [self._cells_near(a, b, reach) for a, b in zip(pts[:-1], pts[1:])]
        return np.unique(np.concatenate(cells)) if cells else np.zeros(0, dtype=np.int64)

    def chain_is_safe(self, center_xy: np.ndarray, waypoints_xy: np.ndarray,
                      params: PlannerParams, opf: ObstaclePointField | None = None) -> bool:
        """Return True if every segment of C -> waypoints is still safe (for re-planning)."""
        pts = np.vstack((np.asarray(center_xy, dtype=float), waypoints_xy))
        return all(self.segment_is_safe(a, b, params, center_xy, opf if k == 0 else None)
                   for k, (a, b) in enumerate(zip(pts[:-1], pts[1:])))


class _Lanes:
    """Sec. 3's lane test seen from one centre C, for one search or one segment.

    A lane [AB] is unsafe when some remembered point O_i lies nearer to the segment than
    r + u_i (less LANE_TOLERANCE_M), u_i of eq. 2 seen from C (ObstacleMemory.uncertainty_from)
    or 0 when ``with_u`` is False; a lane from C is also tested against C's own scan (``opf``,
    its u_i). Each test returns the point that blocks it, a *witness* (x, y, limit^2, cell
    key, -1 for a scan point): any later lane that a witness enters is unsafe too.
    """

    def __init__(self, memory: ObstacleMemory, center_xy: np.ndarray, params: PlannerParams,
                 opf: ObstaclePointField | None, with_u: bool):
        self.memory = memory
        self.c = np.asarray(center_xy, dtype=float)
        self.r = params.effective_radius_m
        self.with_u = with_u
        self.floor_m = params.contact_radius_m - params.effective_radius_m   # eq. 2's floor
        self.xy = memory.points_xy
        self.keys = memory.keys
        self.reach = self.r + (memory.angular_max_m if with_u else 0.0)
        self.flat2 = max(self.r - LANE_TOLERANCE_M, 0.0) ** 2        # u_i = 0
        self.opf = opf if opf is not None and opf.size else None
        if self.opf is not None:
            scan = self.opf
            self.opf_x, self.opf_y = scan.derived(('lane_xy',), lambda: (
                np.ascontiguousarray(scan.points_xy[:, 0]),
                np.ascontiguousarray(scan.points_xy[:, 1])))
            if with_u:          # (r + u_i - tolerance)^2 of the scan's points, once a cycle
                self.opf_l2 = scan.derived(('lane_limit2', self.r), lambda: np.maximum(
                    scan.expanded_radius_m(params) - LANE_TOLERANCE_M, 0.0) ** 2)
            else:
                self.opf_l2 = np.full(scan.size, self.flat2)

    def limits2(self, idx: np.ndarray) -> np.ndarray:
        """Return (r + u_i - tolerance)^2 of the remembered points ``idx``, seen from C."""
        if not self.with_u:
            return np.full(idx.shape, self.flat2)
        p = self.xy[idx]
        d = np.hypot(p[..., 0] - self.c[0], p[..., 1] - self.c[1])
        lim = np.maximum(self.r + uncertainty_from_term(self.memory.angular_m[idx], d, self.r,
                                                        self.floor_m)
                         - LANE_TOLERANCE_M, 0.0)
        return lim * lim

    def find(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the index of the remembered point of each cell key, and whether it exists."""
        if self.keys.size == 0:
            return np.zeros(keys.shape, dtype=np.int64), np.zeros(keys.shape, dtype=bool)
        pos = np.minimum(np.searchsorted(self.keys, keys), self.keys.size - 1)
        return pos, self.keys[pos] == keys

    def point(self, key: int) -> tuple | None:
        """Return the remembered point of a cell key as a witness, or None if it is gone."""
        pos, found = self.find(np.array([key], dtype=np.int64))
        if not found[0]:
            return None
        i = int(pos[0])
        return (float(self.xy[i, 0]), float(self.xy[i, 1]),
                float(self.limits2(pos)[0]), key)

    def covers(self, xy: np.ndarray, margin_m: float) -> bool:
        """Return True if the disc of ``margin_m`` round ``xy`` lies in one point's circle.

        The circle of a remembered point O_i is its lane's (r + u_i, less the tolerance), less
        the point's noise margin (how far the kept point itself may lie short, rule 9):
        |O_i X| + margin < that radius for some point.
        """
        xy = np.asarray(xy, dtype=float)
        idx = self.memory.lane_indices(xy, xy, self.reach)
        if idx.size == 0:
            return False
        p = self.xy[idx]
        d = np.hypot(p[:, 0] - xy[0], p[:, 1] - xy[1])
        radius = np.sqrt(self.limits2(idx)) - self.memory.noise_margin_m[idx]
        return bool((d + margin_m < radius).any())

    def blocker(self, a: np.ndarray, b: np.ndarray, with_opf: bool,
                robust: bool = False) -> tuple | None:
        """Return the point that blocks the lane of [AB] most, or None if it is safe.

        With ``robust``, :attr:`robust` tells whether a safe lane is also safe with every
        u_i at its angular term (its largest, from any C): a verdict that only new points
        can change.
        """
        self.robust = False
        ax, ay, bx, by = float(a[0]), float(a[1]), float(b[0]), float(b[1])
        if with_opf and self.opf is not None:
            over = self.opf_l2 - lane_sq_distances(self.opf_x, self.opf_y, ax, ay, bx, by)
            k = int(np.argmax(over))
            if over[k] > 0.0:
                return (float(self.opf_x[k]), float(self.opf_y[k]), float(self.opf_l2[k]), -1)
        idx = self.memory.lane_indices(a, b, self.reach)
        if idx.size == 0:
            self.robust = True
            return None
        p = self.xy[idx]
        l2 = self.limits2(idx)
        d2 = lane_sq_distances(p[:, 0], p[:, 1], ax, ay, bx, by)
        over = l2 - d2
        k = int(np.argmax(over))
        if over[k] > 0.0:
            return (float(p[k, 0]), float(p[k, 1]), float(l2[k]), int(self.keys[idx[k]]))
        if robust:
            if self.with_u:
                lim = np.maximum(self.r + self.memory.angular_m[idx] - LANE_TOLERANCE_M, 0.0)
                self.robust = not bool((d2 < lim * lim).any())
            else:
                self.robust = True
        return None


class _Witnesses:
    """The points known to block lanes during one search over nodes ``px``, ``py``.

    Each node keeps up to WITNESS_SLOTS points: its anchor (the remembered point it was built
    on, if it is still there) and the last blocking points the search found for its lanes;
    C keeps every point found in its lanes (points of its own scan are witnesses of lanes from
    C only). A witness in a lane is one of the points of that lane's test, so a lane it
    enters is unsafe: trying them first, on many candidate edges at once, changes no
    verdict, it only spares full lane tests.
    """

    def __init__(self, lanes: _Lanes, px: np.ndarray, py: np.ndarray,
                 anchor_keys: np.ndarray, start: int):
        self.lanes = lanes
        self.px, self.py = px, py
        self.start = start
        size = px.size
        self.wx = np.zeros((size, WITNESS_SLOTS))
        self.wy = np.zeros((size, WITNESS_SLOTS))
        self.wl2 = np.full((size, WITNESS_SLOTS), -1.0)   # an empty slot blocks nothing
        self.fill = np.ones(size, dtype=np.int64)         # witnesses added per node, + 1
        pos, found = lanes.find(anchor_keys)
        at = np.flatnonzero(found)
        if at.size:
            idx = pos[at]
            self.wx[at, 0], self.wy[at, 0] = lanes.xy[idx, 0], lanes.xy[idx, 1]
            self.wl2[at, 0] = lanes.limits2(idx)
        self._from_c: list[tuple] = []
        self._c_arrays: tuple | None = None
        self._bad: dict[int, np.ndarray] = {}
        self.bound = np.zeros(size)      # per node, a lower bound of its way to G (0: none)
        self.level = np.full(size, -1, dtype=np.int64)   # its free-space level (-1: none)
        self.level_cell_m = math.inf

    def relaxed(self, lanes: _Lanes) -> _Witnesses:
        """Return the same witnesses for a search with every u_i = 0 (``lanes``).

        A point in a lane is a point of the test whatever its radius: each keeps its place
        with the radius r (less the tolerance). Found-unsafe parents do not carry over.
        """
        out = copy.copy(self)
        out.lanes = lanes
        out.wx, out.wy, out.fill = self.wx.copy(), self.wy.copy(), self.fill.copy()
        out.wl2 = np.where(self.wl2 >= 0.0, lanes.flat2, -1.0)
        out._from_c = [(w[0], w[1], lanes.flat2, w[3]) for w in self._from_c]
        out._c_arrays = None
        out._bad = {}
        return out

    def xy(self, n: int) -> tuple[float, float]:
        return float(self.px[n]), float(self.py[n])

    def bad(self, n: int) -> np.ndarray:
        """Return the mask of the candidate parents of n found unsafe in this search."""
        mask = self._bad.get(n)
        if mask is None:
            mask = self._bad[n] = np.zeros(self.px.size, dtype=bool)
        return mask

    def add(self, n: int, w: tuple) -> None:
        """Remember that witness w blocks a lane of node n (the oldest found goes first)."""
        if n == self.start:
            self._from_c.append(w)
            self._c_arrays = None
            return
        k = int(self.fill[n])
        slot = 1 + (k - 1) % (WITNESS_SLOTS - 1)
        self.wx[n, slot], self.wy[n, slot], self.wl2[n, slot] = w[0], w[1], w[2]
        self.fill[n] = k + 1

    def blocks(self, w: tuple, a: int, b: int) -> bool:
        """Return True if witness w lies in the lane between nodes a and b."""
        return bool(lane_sq_distances(w[0], w[1], self.px[a], self.py[a], self.px[b],
                                      self.py[b]) < w[2])

    def prefilter(self, cand: np.ndarray, n: int) -> np.ndarray:
        """Return, per candidate node, whether a known witness blocks its edge to node n."""
        ax, ay = self.px[cand][:, None], self.py[cand][:, None]
        bx, by = float(self.px[n]), float(self.py[n])
        k = cand.size
        # the candidates' own witnesses, then n's (one row, broadcast over the candidates)
        hit = (lane_sq_distances(self.wx[cand], self.wy[cand], ax, ay, bx, by)
               < self.wl2[cand]).any(axis=1)
        hit |= (lane_sq_distances(self.wx[n][None, :], self.wy[n][None, :], ax, ay, bx, by)
                < self.wl2[n][None, :]).any(axis=1)
        if self._from_c:
            rows = np.arange(k) if n == self.start else np.flatnonzero(cand == self.start)
            if rows.size:
                if self._c_arrays is None:
                    self._c_arrays = tuple(np.array([w[i] for w in self._from_c])[None, :]
                                           for i in range(3))
                cx, cy, c2 = self._c_arrays
                d2 = lane_sq_distances(cx, cy, ax[rows], ay[rows], bx, by)
                hit[rows] |= (d2 < c2).any(axis=1)
        return hit


def chain_length_m(center_xy: np.ndarray, waypoints_xy: np.ndarray) -> float:
    """Return |C S_1| + |S_1 S_2| + ... of a chain from C."""
    pts = np.vstack((center_xy, waypoints_xy))
    return float(np.hypot(*np.diff(pts, axis=0).T).sum())


@dataclass(frozen=True)
class _KeyedPoints:
    """Points with their angular terms, sorted by thinning-cell key (``keys``), and their box."""

    xy: np.ndarray
    angular: np.ndarray
    keys: np.ndarray
    lo_xy: np.ndarray = field(init=False)
    hi_xy: np.ndarray = field(init=False)
    angular_max: float = field(init=False)

    def __post_init__(self):
        size = self.xy.shape[0]
        object.__setattr__(self, 'lo_xy', self.xy.min(axis=0) if size else np.zeros(2))
        object.__setattr__(self, 'hi_xy', self.xy.max(axis=0) if size else np.zeros(2))
        object.__setattr__(self, 'angular_max', float(self.angular.max()) if size else 0.0)


def _own_returns(opf: ObstaclePointField, params: PlannerParams,
                 memory: ObstacleMemory) -> _KeyedPoints:
    """Return a scan's own returns (not those merged from a memory) and their angular terms.

    They come sorted by the memory's thinning cells, as :meth:`SubgoalGraph._intrusion_of`
    queries them.
    """
    own = opf.size - opf.remembered_count
    keys = memory.cell_keys_of(opf.points_xy[:own])
    order = np.argsort(keys, kind='stable')
    return _KeyedPoints(opf.points_xy[:own][order],
                        angular_term(opf.range_m[:own], opf.angular_resolution_rad, params,
                                     None if opf.noise_margin_m is None
                                     else opf.noise_margin_m[:own])[order], keys[order])


def _passage_middles(runs: _Runs, u: np.ndarray, r: float, eps: float,
                     least_m: float = PASSAGE_MIN_MARGIN_M):
    """Return rule 21's passage middles: (xy, axis, point into runs.q), or None.

    ``u`` per point of runs.q. Each query point is paired with its nearest point of another
    boundary (pairs_near_keys over the thinned points); a pair is taken if the margin it
    leaves is under epsilon and at least ``least_m``.
    """
    rows = np.arange(runs.count)
    run_of = np.repeat(rows, runs.length)
    # one query per cell of PASSAGE_CELL_FACTOR r (nodes are one per 0.5 r cell anyway),
    # paired with one point per cell of PASSAGE_PARTNER_FACTOR r: across two parallel walls
    # the middle stays on their middle line whichever points of a cell are taken
    _, queries = np.unique(cell_keys(*cell_indices(runs.q, PASSAGE_CELL_FACTOR * r)),
                           return_index=True)
    spacing = PASSAGE_PARTNER_FACTOR * r
    keys, partners = np.unique(cell_keys(*cell_indices(runs.q, spacing)), return_index=True)
    reach = 2.0 * (r + float(u.max()) + eps)
    at, pos = pairs_near_keys(keys, spacing, runs.q[queries], reach)
    query, other = queries[at], partners[pos]
    keep = run_of[other] != run_of[query]
    query, other = query[keep], other[keep]
    if query.size == 0:
        return None
    d = np.hypot(*(runs.q[query] - runs.q[other]).T)
    nearest = np.lexsort((d, query))
    first = nearest[np.flatnonzero(np.diff(query[nearest], prepend=-1))]
    p, q, w = query[first], other[first], d[first]
    top = np.maximum(u[p], u[q])
    margin = 0.5 * w - r - top
    # the margin this view leaves: under epsilon, and at least what the node keeps
    ok = (w >= 2.0 * r + u[p] + u[q]) & (margin < eps) & (margin >= least_m)
    if not ok.any():
        return None
    p, q, w = p[ok], q[ok], w[ok]
    along = (runs.q[q] - runs.q[p]) / w[:, None]
    return 0.5 * (runs.q[p] + runs.q[q]), np.column_stack((-along[:, 1], along[:, 0])), p


def _node_keys(near: np.ndarray, bins: np.ndarray) -> np.ndarray:
    """Return one int64 per (anchor cell x, anchor cell y, direction bin).

    Anchor cells within +-2^23 of the origin (545 km at r = 0.13 m) and bins within +-2^15.
    """
    return (((near[:, 0] + _KEY_OFFSET) << 40) | ((near[:, 1] + _KEY_OFFSET) << 16)
            | (bins + (1 << 15)))


def _levels(turns: np.ndarray) -> np.ndarray:
    """Return headings in arc steps, those within LEVEL_SNAP of a whole step on it.

    A straight wall along a direction that is a whole number of steps (the axes of a grid
    map: 0 and pi) has headings that rounding puts on either side of the level: on it, they
    must not read as a turn across it at every chord (nor turn an end's arc by a step).
    """
    whole = np.rint(turns)
    return np.where(np.abs(turns - whole) < LEVEL_SNAP, whole, turns)


def held_headings(levels: np.ndarray, band: float) -> np.ndarray:
    """Return headings (in arc steps, one row per boundary) held with a hysteresis of band.

    The held heading follows every fall (a clockwise turn) at once and a rise only beyond
    ``band`` (a backlash): a level that noise takes the heading back over is crossed again only
    once the heading has risen more than band above it. band 0: the headings as they are.
    """
    if band <= 0.0 or levels.shape[1] < 2:
        return levels
    held = np.empty_like(levels)
    held[:, 0] = levels[:, 0]
    for k in range(1, levels.shape[1]):     # along the chords, every boundary at once
        held[:, k] = np.minimum(levels[:, k], np.maximum(held[:, k - 1], levels[:, k] - band))
    return held


def boundary_noise_m(runs: _Runs, sensor_xy: np.ndarray) -> float:
    """Return the range noise sigma read off the boundaries' own points (0: none read).

    The triples are three neighbouring points of a boundary (range_average's
    :func:`triple_noise_sigma_m`, the one reading of noise).
    """
    if runs.count == 0:
        return 0.0
    pts = runs.q[runs.pos]                                  # (count, width, 2)
    return triple_noise_sigma_m(pts[:, :-2], pts[:, 1:-1], pts[:, 2:], sensor_xy,
                                runs.valid[:, 2:])


def outermost_points(points_xy: np.ndarray, first: np.ndarray, last: np.ndarray,
                     normals: np.ndarray) -> np.ndarray:
    """Return per span of points_xy (first[j] .. last[j]) its point farthest along normals[j].

    A node at that point O plus d normals[j] is at least d from every point p of its span:
    |O + d n - p| >= n . (O + d n - p) = d + n . (O - p) >= d.
    """
    span = first[:, None] + np.arange(int((last - first).max(initial=0)) + 1)[None, :]
    span = np.minimum(span, last[:, None])
    reach = np.einsum('nwk,nk->nw', points_xy[span], normals)
    return span[np.arange(span.shape[0]), np.argmax(reach, axis=1)]


def _arc_step(step_rad: float) -> float:
    """Return the angular step of the arcs: pi divided into whole steps of at most step_rad."""
    return math.pi / math.ceil(math.pi / step_rad)


class _Runs:
    """The boundaries' own points, one boundary per row of (count, longest) arrays.

    Row k holds boundary ``which[k]``'s points counter-clockwise (``length[k]`` of them, the
    rest of the row repeats its last point); ``arc`` is the arc length from its first point,
    ``arc_back`` from its last point, each summed in its own direction as a single boundary's
    would be.
    """

    def __init__(self, points_xy: np.ndarray, obf: BoundaryField, own: int):
        members = [m[m < own] for m in obf.boundaries]
        sizes = np.array([m.size for m in members], dtype=np.int64)
        self.which = np.flatnonzero(sizes)
        self.count = int(self.which.size)
        if self.count == 0:
            return
        self.idx = np.concatenate([members[k] for k in self.which])     # OPF indices
        self.length = sizes[self.which]
        self.first = np.cumsum(self.length) - self.length                # into idx
        self.last = self.first + self.length - 1
        self.q = points_xy[self.idx]
        width = int(self.length.max())
        col = np.arange(width)
        self.valid = col[None, :] < self.length[:, None]
        self.pos = self.first[:, None] + np.minimum(col[None, :], self.length[:, None] - 1)
        pts = self.q[self.pos]                                           # (count, width, 2)
        step = np.hypot(*np.moveaxis(np.diff(pts, axis=1), -1, 0))        # padding: 0
        self.arc = _accumulate(step)
        back = np.maximum(self.length[:, None] - 2 - col[None, :width - 1], 0)
        self.arc_back = _accumulate(np.where(self.valid[:, 1:], np.take_along_axis(
            step, back, axis=1), 0.0))


def _accumulate(step: np.ndarray) -> np.ndarray:
    """Return [0, step_0, step_0 + step_1, ...] along each row."""
    out = np.zeros((step.shape[0], step.shape[1] + 1))
    np.cumsum(step, axis=1, out=out[:, 1:])
    return out


def _end_arcs(runs: _Runs, side: int, sensor_xy: np.ndarray, angular: np.ndarray, r: float,
              eps: float, chord_m: float, step: float):
    """Nodes round the expanded circle of each boundary's end, from its normal to its far side.

    The outline beyond an end is unseen: the end is treated as a convex corner that turns half
    a circle (Sec. 5's exits, all round the end point's circle r + u + epsilon). Returns the
    ends (into runs.q) and, per end, the arc's nodes and outward normals (ends, steps + 2, 2).
    """
    rows = np.arange(runs.count)
    last = runs.length - 1
    # the outline's heading at the end: over a chord of at least chord_m back from it
    arc = runs.arc if side == LEFT else runs.arc_back
    reach = arc[rows, last] - chord_m
    back = np.clip(((arc <= reach[:, None]) & runs.valid).sum(axis=1) - 1, 0, last)
    if side == LEFT:
        end, back = runs.last, runs.first + back
    else:
        end, back = runs.first, runs.first + last - back
    d = runs.q[end] - runs.q[back]
    flat = np.flatnonzero(np.hypot(d[:, 0], d[:, 1]) < 1e-9)
    if flat.size:                          # a single point: the outline runs across the ray
        ray = runs.q[end[flat]] - sensor_xy
        d[flat] = np.column_stack((-ray[:, 1], ray[:, 0])) * (1.0 if side == LEFT else -1.0)
    heading = np.arctan2(d[:, 1], d[:, 0])  # the outline's direction of travel at the end
    # ccw end: from the left normal clockwise round the front; cw end: the mirror image. The
    # directions are whole multiples of the step, so that the same end seen again gives the
    # same nodes (one per anchor cell and direction).
    level = _levels((heading + side * 0.5 * math.pi) / step)
    first = np.floor(level) if side == LEFT else np.ceil(level)
    turns = int(round(math.pi / step))
    angles = (first[:, None] - side * np.arange(turns + 1)[None, :]) * step
    normal = np.stack((np.cos(angles), np.sin(angles)), axis=-1)
    radius = r + angular[runs.idx[end]] + eps
    q_end = runs.q[end]
    xy = q_end[:, None, :] + radius[:, None, None] * normal
    # and one step along the unseen back face (the way round a thin wall's end into what
    # lies behind it): EXTENSION_FACTOR r back from the last node, against the heading
    back_dir = -np.column_stack((np.cos(heading), np.sin(heading)))
    ext = xy[:, -1] + EXTENSION_FACTOR * r * back_dir
    v = ext - q_end
    ext_dir = v / np.maximum(np.hypot(v[:, 0], v[:, 1]), 1e-12)[:, None]
    return (end, np.concatenate((xy, ext[:, None, :]), axis=1),
            np.concatenate((normal, ext_dir[:, None, :]), axis=1))


def _corners(runs: _Runs, angular: np.ndarray, r: float, eps: float, chord_m: float,
             step: float, band: float = 0.0):
    """Corner nodes of the counter-clockwise boundaries (see the module docstring).

    ``band`` (in arc steps) is the hysteresis of the level crossings (held_headings).
    Returns per node its row in ``runs``, position, outward normal and OPF index.
    """
    empty = (np.zeros(0, dtype=np.int64), np.zeros((0, 2)), np.zeros((0, 2)),
             np.zeros(0, dtype=np.int64))
    # resample by arc length so that each chord is at least chord_m long
    bins = np.floor(runs.arc / chord_m).astype(np.int64)
    fresh = runs.valid.copy()
    fresh[:, 1:] &= bins[:, 1:] != bins[:, :-1]
    picks = fresh.sum(axis=1)
    rows = np.flatnonzero((runs.length >= 3) & (picks >= 3))
    if rows.size == 0:
        return empty
    fresh = fresh[rows]
    count = picks[rows]
    width = int(count.max())
    rank = np.cumsum(fresh, axis=1) - 1                 # pick number of each fresh column
    at = np.zeros((rows.size, width), dtype=np.int64)   # into runs.q, padded by the last
    r_i, c_i = np.nonzero(fresh)
    at[r_i, rank[r_i, c_i]] = runs.pos[rows][r_i, c_i]
    col = np.arange(width)
    at = np.where(col[None, :] < count[:, None], at,
                  np.take_along_axis(at, (count - 1)[:, None], axis=1))
    q = runs.q[at]
    dq = np.diff(q, axis=1)
    raw = np.arctan2(dq[..., 1], dq[..., 0])            # (rows, width - 1)
    turn = (np.diff(raw, axis=1) + np.pi) % (2 * np.pi) - np.pi
    heading = np.empty_like(raw)                        # unwrapped along each boundary
    heading[:, 0] = raw[:, 0]
    np.cumsum(turn, axis=1, out=heading[:, 1:])
    heading[:, 1:] += raw[:, :1]
    # vertex k (1 .. m-2) of the resampled chain turns from heading[k-1] to heading[k];
    # a clockwise turn (convex for a boundary seen from its counter-clockwise side) crosses
    # the levels j * step strictly below heading[k-1], down to heading[k]
    levels = held_headings(_levels(heading / step), band)
    hi, lo = np.floor(levels[:, :-1]), np.floor(levels[:, 1:])
    vertex_ok = col[None, 1:width - 1] <= (count - 2)[:, None]
    crossings = np.where(vertex_ok, np.maximum(hi - lo, 0), 0).astype(np.int64)
    total = int(crossings.sum())
    if total == 0:
        return empty
    flat = crossings.ravel()
    which = np.repeat(np.arange(flat.size), flat)
    first = hi.ravel()[which]
    offset = np.arange(total) - np.repeat(np.cumsum(flat) - flat, flat)
    level = (first - offset) * step                     # the heading at each crossing
    normal = np.column_stack((np.cos(level + 0.5 * math.pi), np.sin(level + 0.5 * math.pi)))
    row, k = np.divmod(which, width - 2)
    # anchored on the boundary between the vertex's two neighbours, not on the vertex (which
    # can lie up to a chord from the corner it stands for)
    pos = outermost_points(runs.q, at[row, k], at[row, k + 2], normal)
    opf_i = runs.idx[pos]
    xy = runs.q[pos] + (r + angular[opf_i] + eps)[:, None] * normal
    return rows[row], xy, normal, opf_i
