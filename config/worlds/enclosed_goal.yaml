# The goal is inside a closed ring of walls: unreachable.
name: enclosed_goal
bounds: [0.0, 0.0, 8.0, 6.0]
walls: true
start: [1.0, 1.0, 0.0]
goal: [5.5, 3.5]
obstacles:
  - rectangle: [4.5, 2.5, 6.5, 2.65]
  - rectangle: [4.5, 4.35, 6.5, 4.5]
  - rectangle: [4.5, 2.5, 4.65, 4.5]
  - rectangle: [6.35, 2.5, 6.5, 4.5]
