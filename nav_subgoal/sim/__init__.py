"""A 2D world and SICK-like laser simulator for closed-loop runs of the navigator (no rclpy).

Modules: ``world`` (worlds and map_server maps), ``laser`` (vectorised ray casting),
``robot`` (differential drive with contacts), ``runner`` (closed loop), ``plot`` (pictures like
the paper's Fig. 8-13), ``figures`` (the paper's figures in one command) and ``cli`` (the
``nav-subgoal sim`` subcommand).
"""
