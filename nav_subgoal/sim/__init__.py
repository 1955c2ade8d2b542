"""A 2D world and SICK-like laser simulator for closed-loop runs of the navigator (no rclpy).

Modules, from the bottom up: ``laser_settings`` (the scanner's settings), ``world`` (worlds
and map_server maps), ``laser`` (vectorised ray casting in a world), ``robot`` (differential
drive with contacts), ``runner`` (closed loop), ``plot`` (pictures like the paper's Fig. 8-13)
and ``figures`` (the paper's figures in one command). The ``nav-subgoal sim`` subcommand is
``nav_subgoal/sim_cli.py``, above the simulator and the bag tools, because ``--bag`` records
the run.
"""
