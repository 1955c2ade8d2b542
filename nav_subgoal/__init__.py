"""nav_subgoal: the sensor-based subgoal planner of Zuo & Chen for a disc robot with a 2D laser.

The core (every module here except the ``*_node`` modules and ``ros_conversions``) never
imports rclpy: scan -> obstacle point field -> boundaries -> safety -> subgoals ->
navigator -> velocity command.
"""

__version__ = '0.1.0'
