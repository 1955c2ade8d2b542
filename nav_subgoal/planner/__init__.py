"""The planner core of Zuo & Chen, free of ROS: numpy only.

The pipeline, each module importing only the ones before it:
types, params -> obstacle_points (eq. 1-3) -> boundaries (eq. 4-6) -> safety (Sec. 3, eq. 7-9)
-> exits (Sec. 5) -> subgoals (Alg. 1-2) -> scan_memory -> controller -> navigator (Alg. 3).
"""
