# A wall with a 0.24 m slot: wider than the robot's body (0.20 m) but narrower than 2 r
# (0.26 m), so it must not be used; the way round is the 1 m opening at the top.
name: passage_narrow
bounds: [0.0, 0.0, 8.0, 5.0]
walls: true
start: [1.5, 1.5, 0.0]
goal: [6.5, 1.5]
obstacles:
  - rectangle: [3.9, 0.0, 4.1, 1.38]
  - rectangle: [3.9, 1.62, 4.1, 4.0]
