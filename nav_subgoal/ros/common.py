"""
What both nodes share: parameter declarations and the main() that spins a node.

Parameters: the planner's tunables (PlannerParams) and each node's own settings.

The planner's parameters are declared from ``dataclasses.fields(PlannerParams)``, so a field
added to the core is a ROS parameter at once; it only needs a line in FIELD_DOCS for its
description and range.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
import math
import os
import signal
import sys
import threading
from typing import Callable

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from nav_subgoal.planner.params import INTEGER_FIELDS, PlannerParams, STRATEGIES

#: (description, (low, high) or None) per PlannerParams field.
FIELD_DOCS: dict[str, tuple[str, tuple[float, float] | None]] = {
    'body_radius_m': ('Radius of the robot body (disc), m.', (0.01, 5.0)),
    'safety_clearance_m': ('Clearance added to the body radius: r = body + clearance, m.',
                           (0.0, 2.0)),
    'exit_clearance_m': ('Epsilon: how far past a boundary end an exit is placed, m '
                         '(< r).', (0.0, 2.0)),
    'rho_factor': ('rho = rho_factor * r, the gap below which points join one boundary '
                   '(paper: 2).', (0.1, 20.0)),
    'range_noise_sigma_m': ("1-sigma random range error of the scanner (its datasheet's "
                            'statistical error); u_i, the exits and the contact test allow '
                            '3 sigma for it (0 = paper), m.', (0.0, 0.5)),
    'range_average_s': ('With range noise (told, or read off the scans): average each '
                        'return with the agreeing returns along its beam of this many past '
                        'seconds, noise term 3 sigma / sqrt(n) (0 = off), s.', (0.0, 60.0)),
    'surface_fit': ('With range noise (told, or read off the scans): put a return on a '
                    'straight stretch of surface on the line fitted to its neighbours '
                    '(rule 15); false: each beam for itself.', None),
    'goal_tolerance_m': ('Distance at which the goal counts as reached, m.', (0.001, 10.0)),
    'subgoal_tolerance_m': ('Distance at which a subgoal counts as reached, m.', (0.001, 5.0)),
    'max_linear_speed_mps': ('Largest forward speed commanded, m/s.', (0.001, 10.0)),
    'max_angular_speed_radps': ('Largest yaw rate commanded, rad/s.', (0.001, 20.0)),
    'max_linear_accel_mps2': ('Largest change of forward speed, m/s^2.', (0.001, 100.0)),
    'max_angular_accel_radps2': ('Largest change of yaw rate, rad/s^2.', (0.001, 200.0)),
    'heading_tolerance_rad': ('Turn in place until the heading error is below this, rad.',
                              (0.001, math.pi / 2)),
    'max_driving_turn_rad': ('Turn in place above this heading error; below it, drive while '
                             'turning where the predicted path is safe (rule 7), rad.',
                             (0.001, 3.14)),
    'strategy': ('Which way round a blocking obstacle: ' + ', '.join(STRATEGIES) + '.', None),
    'scan_memory_s': ('How long returns are remembered in the sector a scanner of less than '
                      '360 degrees cannot see (0 = off), s.', (0.0, 3600.0)),
    'progress_margin_m': ('Decrease of d(C, G) that counts as progress toward the goal, m.',
                          (0.001, 10.0)),
    'progress_timeout_s': ('Moving toward the goal without progress for this long starts '
                           'boundary following, s.', (0.1, 3600.0)),
    'stall_timeout_s': ('Neither d(C, G) nor the position changing for this long is a stall, '
                        's.', (0.1, 3600.0)),
    'side_hysteresis_m': ("The 'closer' side holds unless the other subgoal is this much "
                          'closer to the goal, m.', (0.0, 100.0)),
    'max_reversals': ('Reversals of the boundary-following direction allowed per run.',
                      (0, 100)),
    'memory': ("Plan over everything seen (a remembered obstacle field and a safe subgoal "
               "graph); false: the paper's memoryless Alg. 3 (see memory_on_repeat).",
               None),
    'memory_on_repeat': ('Memory off: when the memoryless path comes back a second time to '
                         'a place, going the same way, no closer to the goal, plan over '
                         'memory from there to the end of the run (rule 13).', None),
    'speckle_filter': ('A run of at most 2 returns that no neighbouring beam continues '
                       '(dust, reflections, spurious echoes) counts only once read in 3 '
                       'scans (rule 23; needs range_average_s > 0); false: every return '
                       '(the paper).', None),
    'memory_replan_s': ('Memory mode: re-plan the chain this long after the last search '
                        'ended, s.', (0.05, 3600.0)),
    'memory_spacing_factor': ('Remembered obstacle field: thinning cell = factor * r (one point '
                              'per cell; <= rho_factor / 2).', (0.01, 10.0)),
    'memory_radius_m': ('Remembered points farther than this from the robot are forgotten, m.',
                        (0.1, 1.0e6)),
    'memory_max_points': ('At most this many remembered points (the farthest are forgotten).',
                          (1, 100_000_000)),
    'memory_corner_step_rad': ('Subgoal graph: a node every this much convex turning of a '
                               'boundary, rad.', (0.01, math.pi / 2)),
    'memory_edge_max_m': ('Subgoal graph: longest node-to-node edge tried first (all are tried '
                          'before a goal is called unreachable), m.', (0.1, 1.0e6)),
    'memory_unseen_cost': ('Subgoal graph: an edge costs its length plus this factor times its '
                           'length through space no beam has crossed (rule 17; 0: as seen).',
                           (0.0, 100.0)),
    'memory_search_steps': ('Subgoal graph: at most this many search steps per scan (0: the '
                            'whole search at once); the robot holds still while a search '
                            'without a safe chain goes on.', (0, 1_000_000_000)),
    'laser_x_m': ('Laser mount: x of the laser frame in base_link, m.', (-10.0, 10.0)),
    'laser_y_m': ('Laser mount: y of the laser frame in base_link, m.', (-10.0, 10.0)),
    'laser_yaw_rad': ('Laser mount: yaw of the laser frame in base_link, rad.',
                      (-math.pi, math.pi)),
}


@dataclass(frozen=True)
class NodeParam:
    """A node parameter that is not a planner tunable."""

    name: str
    default: object
    description: str
    range: tuple[float, float] | None = None
    read_only: bool = False


def descriptor(name: str, default: object, description: str,
               value_range: tuple[float, float] | None = None,
               read_only: bool = False, constraints: str = '') -> ParameterDescriptor:
    """Return a ParameterDescriptor with a FloatingPointRange/IntegerRange where given."""
    d = ParameterDescriptor(name=name, description=description, read_only=read_only,
                            additional_constraints=constraints)
    if value_range is not None and isinstance(default, float):
        d.floating_point_range = [FloatingPointRange(from_value=float(value_range[0]),
                                                     to_value=float(value_range[1]),
                                                     step=0.0)]
    elif value_range is not None and isinstance(default, int) and not isinstance(default, bool):
        d.integer_range = [IntegerRange(from_value=int(value_range[0]),
                                        to_value=int(value_range[1]), step=1)]
    return d


def planner_field_names() -> tuple[str, ...]:
    """Return the names of the PlannerParams fields, in declaration order."""
    return tuple(f.name for f in fields(PlannerParams))


def declare_planner_params(node: Node) -> None:
    """Declare one ROS parameter per PlannerParams field, with its default and range."""
    defaults = PlannerParams()
    for f in fields(PlannerParams):
        default = getattr(defaults, f.name)
        text, value_range = FIELD_DOCS.get(f.name, (f.name.replace('_', ' '), None))
        constraints = ('one of ' + ', '.join(STRATEGIES)) if f.name == 'strategy' else ''
        if isinstance(default, int) and not isinstance(default, bool) and \
                f.name not in INTEGER_FIELDS:
            default = float(default)
        node.declare_parameter(f.name, default,
                               descriptor(f.name, default, text, value_range,
                                          constraints=constraints))


def declare_node_params(node: Node, specs: tuple[NodeParam, ...]) -> None:
    """Declare the node's own parameters from their specs."""
    for spec in specs:
        node.declare_parameter(spec.name, spec.default,
                               descriptor(spec.name, spec.default, spec.description, spec.range,
                                          spec.read_only))


def planner_params_from_node(node: Node) -> PlannerParams:
    """Build PlannerParams from the node's declared values (raises ParameterError)."""
    return PlannerParams(**{name: node.get_parameter(name).value
                            for name in planner_field_names()})


def run_node(factory: Callable[[], Node], name: str, args=None) -> int:
    """
    Create a node and spin it until Ctrl-C, SIGTERM, an external shutdown or ``node.finished``.

    rclpy's own signal handlers are not installed: they would shut the context down before
    the node's ``shutdown()`` (the final zero command) could publish. SIGINT and SIGTERM only
    set a flag, checked between spin slices, so a signal never interrupts a callback half way.
    A bad parameter or file (ValueError, ParameterException) is one line on stderr and exit
    code 2, never a traceback.
    """
    stop = threading.Event()

    def request_stop(signum, frame):
        stop.set()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    previous = {sig: signal.signal(sig, request_stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    node = None
    code = 0
    try:
        node = factory()
        if os.environ.get('NAV_SUBGOAL_EXECUTOR', 'events') == 'events':
            # rclpy's EventsExecutor (experimental in Jazzy): a C++ event loop, far less
            # overhead per message than the SingleThreadedExecutor.
            executor = EventsExecutor(context=node.context)
            executor.add_node(node)
            spin_once = executor.spin_once
        else:
            def spin_once(timeout_sec):
                rclpy.spin_once(node, timeout_sec=timeout_sec)
        while node.context.ok() and not stop.is_set() and not getattr(node, 'finished', False):
            spin_once(timeout_sec=0.1)
        code = int(getattr(node, 'exit_code', 0))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException) as error:
        print(f'{name}: {error}', file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            node.shutdown()
            node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return code
