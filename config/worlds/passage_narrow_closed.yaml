# The same 0.24 m slot, narrower than 2 r, as the only way to the goal: unreachable.
name: passage_narrow_closed
bounds: [0.0, 0.0, 8.0, 5.0]
walls: true
start: [1.5, 1.5, 0.0]
goal: [6.5, 1.5]
obstacles:
  - rectangle: [3.9, 0.0, 4.1, 1.38]
  - rectangle: [3.9, 1.62, 4.1, 5.0]
