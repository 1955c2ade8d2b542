# Stress world (issue 10): the only way is a corridor 2.2 r wide (0.286 m, r = 0.13 m) and 1 m
# long, 3 m from the start: from there u_i = r_i delta closes it, so it must be looked at from closer.
name: stress_corridor
bounds: [0.0, 0.0, 8.0, 6.0]
start: [1.0, 3.0, 0.0]
goal: [7.0, 3.0]
robot: {body_radius_m: 0.1, safety_clearance_m: 0.03}
laser: {beams: 400, fov_deg: 360, max_range_m: 10.0}
obstacles:
  - rectangle: [4.0, 0.0, 5.0, 2.857]
  - rectangle: [4.0, 3.143, 5.0, 6.0]
