"""
rosbag2 storage: reading and writing bag files with rosbags and mcap, without rclpy.

The lowest of the bag rooms, below the ROS side, so that a node (fake_laser_node's replay
mode, through nav_subgoal.ros.player) can read bags without importing the bag tools above it.

- :mod:`nav_subgoal.storage.reader`: open any rosbag2 directory or single .mcap file
  (open_bag, Bag, BagError), decode its messages.
- :mod:`nav_subgoal.storage.writer`: write a rosbag2 MCAP bag atomically (BagWriter).
"""
