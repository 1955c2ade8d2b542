# Stress world (issue 10): the goal at the centre of a solid 1 m disc. Unreachable: found by a
# lap of the disc (a full turn around the goal), not by circling until the time limit.
name: stress_disc
bounds: [0.0, 0.0, 6.0, 6.0]
start: [0.8, 3.0, 0.0]
goal: [3.0, 3.0]
robot: {body_radius_m: 0.1, safety_clearance_m: 0.03}
laser: {beams: 400, fov_deg: 360, max_range_m: 10.0}
obstacles:
  - circle: {center: [3.0, 3.0], radius: 0.5}
  - rectangle: [1.5, 0.8, 1.8, 1.6]
