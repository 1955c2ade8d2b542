# The built-in default world (the demo and `nav-subgoal sim` without a WORLD use it):
# a walled 8 m x 6 m room, moderately cluttered, with the goal in the far corner.
name: default
bounds: [0.0, 0.0, 8.0, 6.0]
walls: true
start: [1.0, 1.0, 0.0]
goal: [7.0, 5.0]
obstacles:
  - rectangle: [2.4, 0.0, 2.7, 2.6]
  - circle: {center: [3.6, 3.4], radius: 0.45}
  - polygon: [[4.6, 1.2], [5.8, 1.0], [5.4, 2.2]]
  - rectangle: {center: [5.6, 4.0], size: [1.6, 0.3], yaw: 0.5}
  - circle: {center: [1.6, 4.3], radius: 0.35}
  - rectangle: [6.6, 2.4, 7.0, 3.4]
