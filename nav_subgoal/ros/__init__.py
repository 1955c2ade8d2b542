"""The ROS 2 side: message conversion, markers, parameters and QoS, and the two nodes.

This is the only room that imports rclpy or the message packages, apart from the bag tools
that need message types. The nodes convert messages, hold parameters and call the core.
"""
