# Stress world (issue 10): the goal inside an open cup whose mouth faces away from the start.
# Reached: following goes round the cup and into its mouth once the goal is in sight.
name: stress_cup
bounds: [0.0, 0.0, 6.0, 6.0]
start: [0.8, 3.0, 0.0]
goal: [3.1, 3.0]
robot: {body_radius_m: 0.1, safety_clearance_m: 0.03}
laser: {beams: 400, fov_deg: 360, max_range_m: 10.0}
obstacles:
  - rectangle: [2.5, 2.2, 2.62, 3.8]
  - rectangle: [2.5, 2.2, 3.8, 2.32]
  - rectangle: [2.5, 3.68, 3.8, 3.8]
