# Stress world (issue 10): the goal at the centre of a square spiral with 0.5 m corridors, the
# start outside it.
name: stress_spiral
bounds: [0.0, 0.0, 8.5, 8.5]
start: [0.5, 0.5, 0.0]
goal: [4.0, 4.0]
robot: {body_radius_m: 0.1, safety_clearance_m: 0.03}
laser: {beams: 400, fov_deg: 360, max_range_m: 10.0}
obstacles:
  - rectangle: [4.25, 4.25, 4.95, 4.35]
  - rectangle: [4.85, 3.65, 4.95, 4.35]
  - rectangle: [3.65, 3.65, 4.95, 3.75]
  - rectangle: [3.65, 3.65, 3.75, 4.95]
  - rectangle: [3.65, 4.85, 5.55, 4.95]
  - rectangle: [5.45, 3.05, 5.55, 4.95]
  - rectangle: [3.05, 3.05, 5.55, 3.15]
  - rectangle: [3.05, 3.05, 3.15, 5.55]
  - rectangle: [3.05, 5.45, 6.15, 5.55]
  - rectangle: [6.05, 2.45, 6.15, 5.55]
  - rectangle: [2.45, 2.45, 6.15, 2.55]
  - rectangle: [2.45, 2.45, 2.55, 6.15]
  - rectangle: [2.45, 6.05, 6.75, 6.15]
  - rectangle: [6.65, 1.85, 6.75, 6.15]
