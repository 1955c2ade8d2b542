# A concave U-shaped trap opening toward the start: moving to the goal leads into the U; the
# robot must follow its boundary out and round it.
name: u_trap
bounds: [0.0, 0.0, 10.0, 8.0]
walls: true
start: [1.5, 4.0, 0.0]
goal: [8.5, 4.0]
obstacles:
  - rectangle: [4.0, 5.8, 6.0, 6.0]
  - rectangle: [4.0, 2.0, 6.0, 2.2]
  - rectangle: [5.8, 2.0, 6.0, 6.0]
