"""nav_subgoal: the sensor-based subgoal planner of Zuo & Chen for a disc robot with a 2D laser.

Layers, from the bottom up. A module imports only from its own layer and from the layers its
row names; nothing imports upward and no imports form a circle, not even imports deferred
into functions or under TYPE_CHECKING (test/test_imports.py checks both):

===========  ==========================================  ==================================
layer        where                                       may import
===========  ==========================================  ==================================
planner      ``planner/``: the ROS-free core, numpy      (nothing of the package)
             only: scan -> obstacle point field ->
             boundaries -> safety -> subgoals ->
             navigator -> velocity command
sim          ``sim/``: worlds, the SICK-like laser, the  planner
             differential-drive robot, the closed
             loop, plots
storage      ``storage/``: rosbag2 files, read and       (nothing of the package)
             written with rosbags and mcap; no rclpy
ros          ``ros/``: message conversion, markers,      planner, sim, storage
             parameters and QoS, planner_node,
             fake_laser_node, the DDS bag player
bag          ``bag/``: the bag tools on top of the ROS   planner, sim, storage, ros
             side: recording runs, offline replay
top          ``cli.py``, ``sim_cli.py``, ``demo.py``,    every layer
             ``bench/*`` (the benchmark tools)
===========  ==========================================  ==================================

Only ros, bag and top import rclpy or message packages. Every layer may read this package's
``__version__``.
"""

__version__ = '0.1.0'
