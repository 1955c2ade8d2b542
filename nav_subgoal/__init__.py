"""nav_subgoal: the sensor-based subgoal planner of Zuo & Chen for a disc robot with a 2D laser.

Rooms, from the bottom up (a room imports only the rooms below it):

- ``planner/``: the ROS-free core, scan -> obstacle point field -> boundaries -> safety ->
  subgoals -> navigator -> velocity command;
- ``sim/``: worlds, a SICK-like laser, a differential-drive robot, the closed loop, plots;
- ``ros/``: message conversion, markers, parameters and QoS, planner_node, fake_laser_node;
- ``bag/``: rosbag2 reading, writing, offline replay and DDS replay;
- ``cli.py`` and ``demo.py`` on top.
"""

__version__ = '0.1.0'
