"""
Bag tools on top of the ROS side: recording runs and replaying bags offline.

Files are read and written by :mod:`nav_subgoal.storage` (below the ROS side); bags are played
through DDS by :mod:`nav_subgoal.ros.player`.

- :mod:`nav_subgoal.bag.feed`: the planner fed with recorded messages, as planner_node is fed.
- :mod:`nav_subgoal.bag.recorder`: record runs (RunRecorder, TopicRecorder, record_sim_run).
- :mod:`nav_subgoal.bag.offline`: the planner core over every scan of a bag (replay).
- :mod:`nav_subgoal.bag.replay_cli`: ``nav-subgoal replay``.
"""
