"""The ROS 2 side: message conversion, markers, parameters and QoS, the two nodes, the player.

Modules: ``conversions`` (messages <-> the core's types), ``markers`` (RViz markers: one
description, the rclpy message and the hand-made CDR derived from it), ``common`` (parameters,
spinning), ``player`` (a bag published through DDS, as ``ros2 bag play``), ``planner_node`` and
``fake_laser_node``. With the bag tools and the command line above it, this is the only layer
that imports rclpy or the message packages. The nodes convert messages, hold parameters and
call the core.
"""
