# A square spiral trap: the robot starts at its centre, the goal is outside. Walls 0.12 m
# thick, corridors 0.78 m wide.
name: spiral
bounds: [1.5, 0.5, 8.8, 7.0]
walls: true
start: [5.0, 4.0, 0.0]
goal: [8.0, 6.3]
obstacles:
  - rectangle: [4.49, 3.49, 5.51, 3.61]
  - rectangle: [5.39, 3.49, 5.51, 4.51]
  - rectangle: [3.59, 4.39, 5.51, 4.51]
  - rectangle: [3.59, 2.59, 3.71, 4.51]
  - rectangle: [3.59, 2.59, 6.41, 2.71]
  - rectangle: [6.29, 2.59, 6.41, 5.41]
  - rectangle: [2.69, 5.29, 6.41, 5.41]
  - rectangle: [2.69, 1.69, 2.81, 5.41]
  - rectangle: [2.69, 1.69, 7.31, 1.81]
