# The goal lies inside an obstacle: unreachable.
name: goal_in_obstacle
bounds: [0.0, 0.0, 8.0, 6.0]
walls: true
start: [1.0, 1.0, 0.0]
goal: [5.5, 4.0]
obstacles:
  - rectangle: [4.8, 3.3, 6.2, 4.7]
  - circle: {center: [3.0, 2.6], radius: 0.4}
