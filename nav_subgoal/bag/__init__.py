"""
rosbag2 MCAP bags: recording runs, replaying bags offline and through DDS.

- :mod:`nav_subgoal.bag.io`: open any rosbag2 directory or single .mcap file (BagError).
- :mod:`nav_subgoal.bag.recorder`: write bags atomically (BagWriter, RunRecorder,
  record_sim_run).
- :mod:`nav_subgoal.bag.offline`: the planner core over every scan of a bag (replay).
- :mod:`nav_subgoal.bag.player`: publish a bag's topics with their recorded timing (rclpy).
- :mod:`nav_subgoal.bag.replay_cli`: ``nav-subgoal replay``.
"""
from nav_subgoal.bag.io import BagError, open_bag

__all__ = ['BagError', 'open_bag']
