# Stress world (issue 10): a deep U trap (2.5 m) that opens toward the start, goal behind it.
name: stress_deep_u
bounds: [0.0, 0.0, 8.0, 7.0]
start: [1.0, 3.5, 0.0]
goal: [6.5, 3.5]
robot: {body_radius_m: 0.1, safety_clearance_m: 0.03}
laser: {beams: 400, fov_deg: 360, max_range_m: 10.0}
obstacles:
  - rectangle: [4.5, 1.5, 4.62, 5.5]
  - rectangle: [2.0, 1.5, 4.62, 1.62]
  - rectangle: [2.0, 5.38, 4.62, 5.5]
