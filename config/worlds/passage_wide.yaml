# A wall across the room with one passage 0.40 m wide: just wider than the robot's lane
# (2 r = 0.26 m plus the range uncertainty and the exit clearance). The only way through.
name: passage_wide
bounds: [0.0, 0.0, 8.0, 5.0]
walls: true
start: [1.5, 2.0, 0.0]
goal: [6.5, 3.0]
obstacles:
  - rectangle: [3.9, 0.0, 4.1, 2.3]
  - rectangle: [3.9, 2.7, 4.1, 5.0]
