"""The planner's tunables in one validated dataclass, with units in the names."""
from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
import math

STRATEGIES = ('left', 'right', 'closer')  # Fig. 12 (a)-(c)
BOOLEAN_FIELDS = ('memory', 'memory_on_repeat', 'speckle_filter', 'surface_fit')
# k of the noise margin k * sigma: a Gaussian range reading lies within 3 sigma of the truth
# 99.73 % of the time, so that a surface the path keeps r + u_i from is read inside r by noise
# alone in about one beam in 10^4 cycles near it (see PlannerParams.range_noise_margin_m).
RANGE_NOISE_SIGMAS = 3.0


class ParameterError(ValueError):
    """An invalid parameter value; the message names the parameter."""

    def __init__(self, name: str, message: str):
        super().__init__(f'{name}: {message}')
        self.name = name


@dataclass(frozen=True)
class PlannerParams:
    """Every tunable of the planner core.

    The defaults are the paper's: r = body radius + safety clearance, rho = 2 r (eq. 5),
    a scanner without range noise (eq. 2 as written).

    Range errors of a real scanner are of two kinds, and each has one place here (its datasheet
    gives both): the *systematic* error (a bias that is the same scan after scan) is a constant
    margin around the body, i.e. part of ``safety_clearance_m``; the *statistical* error (1
    sigma, new in every reading) is ``range_noise_sigma_m``, which widens u_i (eq. 2
    extended), the exits and the contact test by ``range_noise_margin_m`` = 3 sigma.
    """

    body_radius_m: float = 0.10
    safety_clearance_m: float = 0.03
    exit_clearance_m: float = 0.02          # epsilon of Sec. 5
    rho_factor: float = 2.0                 # rho = rho_factor * r (eq. 5)
    range_noise_sigma_m: float = 0.0        # 1-sigma random range error; 0 = paper-faithful
    # Rule 9: each beam's return is averaged with the agreeing returns along it of this many
    # past seconds, its noise term k sigma / sqrt(n) (0 = off); rule 14: with sigma 0, the
    # noise the scans show sets the agreement gate (scans with under 2 mm are left alone).
    range_average_s: float = 1.0
    # Rule 15: a noisy return on a straight stretch of surface is put on the line fitted to
    # its neighbours (planner/surface_fit.py); False: each beam's return stands for itself.
    surface_fit: bool = True
    goal_tolerance_m: float = 0.05
    subgoal_tolerance_m: float = 0.03
    max_linear_speed_mps: float = 0.4
    max_angular_speed_radps: float = 1.5
    max_linear_accel_mps2: float = 1.0
    max_angular_accel_radps2: float = 4.0
    heading_tolerance_rad: float = 0.05     # turn in place until the heading error is below
    # Rule 7: above this heading error the robot turns in place; below it, it may drive while
    # it turns where the path it would take is checked safe. The default is the lane slack's
    # own limit, pi/3; 1.57 (about pi/2) rounds far right-angled turns while driving (README,
    # "Rule 7's wider turn": a little faster in memory mode, fewer runs reached memoryless).
    max_driving_turn_rad: float = 1.0472      # rad, about pi/3
    strategy: str = 'closer'                # Fig. 12 (c); README: why the default
    # Seconds to remember returns in the sector a <360 degree scanner cannot see (0 = off).
    scan_memory_s: float = 10.0
    # Termination rules of Alg. 3 (ours; README "Readings"): progress is a decrease of
    # d(C, G) by progress_margin_m within progress_timeout_s; a stall is no change of d(C, G)
    # or of the position for stall_timeout_s; the 'closer' side holds unless the other side's
    # subgoal is closer to the goal by side_hysteresis_m; the following direction is reversed
    # at most max_reversals times per run.
    progress_margin_m: float = 0.05
    progress_timeout_s: float = 10.0
    stall_timeout_s: float = 15.0
    side_hysteresis_m: float = 0.2
    max_reversals: int = 2
    # memory True: plan over everything seen (issue 12), a remembered obstacle field and a
    # safe subgoal graph; False: the paper's memoryless Alg. 3. The chain is re-planned when its
    # first segment becomes unsafe, when new points spoil it, and memory_replan_s after the
    # last search ended.
    memory: bool = False
    # Rule 13, memory False: when the memoryless path comes back a second time to a place,
    # going the same way, no closer to the goal, the run plans over memory from there on
    # (False, the default: the paper's memoryless Alg. 3 to the end; memory mode's cost per
    # scan is not bounded under range noise, README: Known limits).
    memory_on_repeat: bool = False
    # Rule 23, True: a return in a run of at most 2 that no neighbouring beam continues (a
    # speckle: dust, a reflection) is an obstacle point only once read in 3 scans along its
    # beam (rule 9's window, range_average_s); False: every valid return is one (the paper).
    speckle_filter: bool = False
    memory_replan_s: float = 2.0
    # The remembered obstacle field and the safe subgoal graph (planner/obstacle_memory.py,
    # planner/subgoal_graph.py). Thinning cell = memory_spacing_factor * r: 1/8 keeps every
    # seen return within sqrt(2) r / 8 = 0.18 r of its cell's remembered point, far below
    # rho = 2 r (eq. 4 joins the remembered points as it joins a scan's).
    memory_spacing_factor: float = 0.125
    memory_radius_m: float = 50.0          # points farther from C than this are forgotten
    memory_max_points: int = 200_000       # at most this many remembered points (the farthest go)
    # A boundary that turns convexly gets a subgoal node every this much turning (Sec. 5 exits
    # around corners and round obstacles).
    memory_corner_step_rad: float = 0.35
    memory_edge_max_m: float = 8.0         # longest node-to-node edge tried first by the search
    # Rule 17: an edge of the chain search costs its length plus this factor times its length
    # through space no beam has crossed (planner/seen_space.py); 0: unknown space costs as
    # seen free space does.
    memory_unseen_cost: float = 0.02
    # At most this many search steps per cycle (0: the whole search at once); a longer search
    # goes on over the next cycles, and the robot holds still if its chain is not safe meanwhile.
    memory_search_steps: int = 400
    # Mounting pose of the laser on the robot (base_link), as in Sec. 8 (off-centre sensor).
    laser_x_m: float = 0.0
    laser_y_m: float = 0.0
    laser_yaw_rad: float = 0.0

    def __post_init__(self):
        self.validate()

    @property
    def effective_radius_m(self) -> float:
        """Return r: body radius plus safety clearance (eq. 2)."""
        return self.body_radius_m + self.safety_clearance_m

    @property
    def range_noise_margin_m(self) -> float:
        """Return k sigma (k = RANGE_NOISE_SIGMAS): how far noise may move a reading.

        Eq. 2 extended: u_i = min(r_i delta + k sigma, |C O_i| - r). The paper's u_i covers
        where a return may lie between two beams (r_i delta); a noisy range moves it along its
        beam as well, by up to k sigma. The exits keep epsilon outside that (Sec. 5, via
        ``exit_margin_m``) and the contact test allows it (``contact_radius_m``).
        """
        return RANGE_NOISE_SIGMAS * self.range_noise_sigma_m

    @property
    def exit_margin_m(self) -> float:
        """Return how far outside r + u_i an exit is placed: epsilon + k sigma (Sec. 5).

        A re-check of the segment to an exit against the next scan sees the same surface with
        new noise; with epsilon alone, a reading a little nearer than the one the exit was
        placed from makes the segment unsafe at once (a re-plan every few cycles). The exit
        keeps epsilon beyond the noise band instead. Equal to epsilon without noise.
        """
        return self.exit_clearance_m + self.range_noise_margin_m

    @property
    def contact_radius_m(self) -> float:
        """Return the distance from C inside which a return means contact (recovery).

        The paper's reading is r: a return inside the safety clearance. With range noise, a
        return up to k sigma inside r may be a surface at r read short, so contact is
        r - k sigma, but never less than the body radius (a reading inside the body is a
        contact whatever the noise). A return between this radius and r gets u_i = |C O_i| - r
        < 0 (eq. 2's second term): its circle passes through C, so the robot may move away
        from it but not toward it. Equal to r without noise.
        """
        return max(self.effective_radius_m - self.range_noise_margin_m, self.body_radius_m)

    @property
    def rho_m(self) -> float:
        """Return the partition constant rho (eq. 5)."""
        return self.rho_factor * self.effective_radius_m

    @property
    def memory_spacing_m(self) -> float:
        """Return the thinning cell of the remembered obstacle field (one point per cell)."""
        return self.memory_spacing_factor * self.effective_radius_m

    def validate(self) -> None:
        """Raise ParameterError naming the first invalid parameter."""
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in BOOLEAN_FIELDS:
                if not isinstance(value, bool):
                    raise ParameterError(f.name, f'must be true or false, got {value!r}')
                continue
            if f.name == 'strategy':
                if value not in STRATEGIES:
                    raise ParameterError(f.name, f'must be one of {", ".join(STRATEGIES)}, '
                                                 f'got {value!r}')
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f.name, f'must be a number, got {value!r}')
            if not math.isfinite(value):
                raise ParameterError(f.name, f'must be finite, got {value!r}')
        positive = ('body_radius_m', 'exit_clearance_m', 'rho_factor', 'goal_tolerance_m',
                    'subgoal_tolerance_m', 'max_linear_speed_mps', 'max_angular_speed_radps',
                    'max_linear_accel_mps2', 'max_angular_accel_radps2',
                    'heading_tolerance_rad', 'max_driving_turn_rad', 'progress_margin_m',
                    'progress_timeout_s',
                    'stall_timeout_s', 'memory_replan_s', 'memory_spacing_factor',
                    'memory_radius_m', 'memory_corner_step_rad', 'memory_edge_max_m')
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise ParameterError(name, f'must be > 0, got {getattr(self, name)!r}')
        for name in ('safety_clearance_m', 'range_noise_sigma_m', 'range_average_s',
                     'scan_memory_s', 'side_hysteresis_m', 'max_reversals',
                     'memory_unseen_cost'):
            if getattr(self, name) < 0.0:
                raise ParameterError(name, f'must be >= 0, got {getattr(self, name)!r}')
        if int(self.max_reversals) != self.max_reversals:
            raise ParameterError('max_reversals', f'must be a whole number, got '
                                                  f'{self.max_reversals!r}')
        if not isinstance(self.memory_search_steps, int) or self.memory_search_steps < 0:
            raise ParameterError('memory_search_steps',
                                 f'must be an integer >= 0, got {self.memory_search_steps!r}')
        if not isinstance(self.memory_max_points, int) or self.memory_max_points < 1:
            raise ParameterError('memory_max_points',
                                 f'must be an integer >= 1, got {self.memory_max_points!r}')
        if self.memory_spacing_factor > 0.5 * self.rho_factor:
            raise ParameterError('memory_spacing_factor',
                                 f'must be <= rho_factor / 2 ({0.5 * self.rho_factor:g}): the '
                                 f'thinning cell must stay well below rho')
        if self.memory_corner_step_rad > math.pi / 2:
            raise ParameterError('memory_corner_step_rad', 'must be <= pi/2')
        if self.heading_tolerance_rad >= math.pi / 2:
            raise ParameterError('heading_tolerance_rad', 'must be < pi/2')
        if self.max_driving_turn_rad >= math.pi:
            raise ParameterError('max_driving_turn_rad', 'must be < pi')
        if self.speckle_filter and self.range_average_s <= 0.0:
            raise ParameterError('speckle_filter', 'needs range_average_s > 0: a lone return '
                                 'counts once the scans of that window read it again')
        if self.exit_clearance_m >= self.effective_radius_m:
            raise ParameterError('exit_clearance_m',
                                 'must be smaller than the effective radius r')

    def with_changes(self, **changes) -> 'PlannerParams':
        """Return a validated copy with some values changed; unknown names are refused."""
        known = {f.name for f in fields(self)}
        for name in changes:
            if name not in known:
                raise ParameterError(name, 'unknown parameter')
        return replace(self, **changes)

    def as_dict(self) -> dict:
        """Return the parameters as a plain dict."""
        return asdict(self)


#: The PlannerParams fields that are whole numbers (ROS declares them INTEGER, the rest DOUBLE).
INTEGER_FIELDS = frozenset(f.name for f in fields(PlannerParams) if f.type == 'int')

#: The node names under which a ROS 2 parameter file's section applies to every node.
ROS_WILDCARD_NODES = ('/**', '**')


def planner_changes_from_ros_parameters(document: object, node_name: str = 'planner_node'
                                        ) -> tuple[dict, list[str]]:
    """Return (PlannerParams values, other names) of a parsed ROS 2 parameter file.

    The file is what ``--ros-args --params-file`` reads: ``{node: {ros__parameters: {...}}}``,
    where node is the node's name, its fully qualified name (``/ns/planner_node``, or nested:
    ``{/ns: {planner_node: ...}}``) or a wildcard (``/**``). Wildcard sections apply first,
    the node's own (in any namespace) after them. The values of PlannerParams fields are
    returned, unvalidated (``with_changes`` validates them); the other parameter names (the
    node's topics and frames) are listed, sorted. Raises ValueError when the document is not
    a parameter file.
    """
    if not isinstance(document, dict):
        raise ValueError('a ROS 2 parameter file maps node names to {ros__parameters: {...}}')
    known = {f.name for f in fields(PlannerParams)}
    sections = list(_sections(document))
    wildcard = [(k, v) for k, v in sections if k in ROS_WILDCARD_NODES]
    own = [(k, v) for k, v in sections if k not in ROS_WILDCARD_NODES
           and k.rstrip('/').rsplit('/', 1)[-1] == node_name]
    if not wildcard and not own:
        raise ValueError(f"no section for {node_name} (nor /**) among the file's nodes: "
                         f'{", ".join(sorted(k for k, _ in sections)) or "none"}')
    changes, others = {}, set()
    for key, values in wildcard + own:
        if not isinstance(values, dict):
            raise ValueError(f'{key}: expected a ros__parameters mapping')
        for name, value in _flattened(values):
            if name in known:
                changes[name] = value
            else:
                others.add(name)
    return changes, sorted(others)


def _sections(document: dict, namespace: str = ''):
    """Yield (node name, its ros__parameters) of a parameter file, namespaces nested or not."""
    for key, value in document.items():
        name = f'{namespace.rstrip("/")}/{str(key).lstrip("/")}' if namespace else str(key)
        if isinstance(value, dict) and 'ros__parameters' in value:
            yield name, value['ros__parameters']
        elif isinstance(value, dict) and value and all(isinstance(v, dict)
                                                       for v in value.values()):
            yield from _sections(value, name)              # a namespace
        else:
            raise ValueError(f'{name}: expected a ros__parameters mapping')


def _flattened(values: dict, prefix: str = ''):
    """Yield (dotted name, value) of a nested ROS parameter mapping."""
    for name, value in values.items():
        if isinstance(value, dict):
            yield from _flattened(value, f'{prefix}{name}.')
        else:
            yield f'{prefix}{name}', value


def parse_assignments(items: list[str]) -> dict:
    """Return the PlannerParams values of ``NAME:=VALUE`` items (``-p`` of ros2 run's --ros-args).

    NAME=VALUE is taken too. Values are typed as the field is: text, true / false, a whole
    number for the INTEGER_FIELDS, else a number; unvalidated (``with_changes`` validates).
    Raises ValueError naming the bad item.
    """
    known = PlannerParams().as_dict()
    out = {}
    for item in items:
        name, sep, value = item.partition(':=')
        if not sep:
            name, sep, value = item.partition('=')
        name, value = name.strip(), value.strip()
        if not sep or name not in known:
            raise ValueError(f'-p {item}: expected NAME:=VALUE with NAME one of the planner '
                             f'parameters ({", ".join(known)})')
        if isinstance(known[name], str):
            out[name] = value
        elif isinstance(known[name], bool):
            if value.lower() not in ('true', 'false'):
                raise ValueError(f'-p {item}: {name} must be true or false')
            out[name] = value.lower() == 'true'
        elif name in INTEGER_FIELDS:
            try:
                out[name] = int(value)
            except ValueError:
                raise ValueError(f'-p {item}: {name} must be a whole number') from None
        else:
            try:
                out[name] = float(value)
            except ValueError:
                raise ValueError(f'-p {item}: {name} must be a number') from None
    return out
