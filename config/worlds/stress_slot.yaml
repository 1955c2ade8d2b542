# Stress world (issue 10): the only way is a slot 2.2 r wide in a thin wall.
name: stress_slot
bounds: [0.0, 0.0, 8.0, 6.0]
start: [1.0, 2.0, 0.0]
goal: [7.0, 4.0]
robot: {body_radius_m: 0.1, safety_clearance_m: 0.03}
laser: {beams: 400, fov_deg: 360, max_range_m: 10.0}
obstacles:
  - rectangle: [4.0, 0.0, 4.1, 3.357]
  - rectangle: [4.0, 3.643, 4.1, 6.0]
