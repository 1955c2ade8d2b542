# The paper's experiment (Sec. 8, Fig. 8): a cluttered world between S and G.
# 1 px = 1 cm: r = 13 px -> 0.13 m (0.10 m body + 0.03 m clearance), MAX_ECHO 1000 px -> 10 m
# (then 100 px -> 1 m), N_m = 400 beams per revolution, the sensor off the robot's centre.
# The start scan gives about 14 boundaries: some obstacles break into several boundaries
# (occluded by nearer ones), some boundaries span several obstacles (gaps narrower than rho).
name: paper_fig8
bounds: [0.0, 0.0, 10.0, 8.0]
walls: false
start: [1.0, 1.2, 0.6]
goal: [8.8, 6.8]
robot:
  body_radius_m: 0.10
  safety_clearance_m: 0.03
laser:
  beams: 400
  fov_deg: 360.0
  max_range_m: 10.0
  mount_x_m: 0.06
  mount_y_m: 0.0
obstacles:
  # the blocking L between S and G
  - polygon: [[3.2, 2.2], [5.6, 2.2], [5.6, 4.8], [5.0, 4.8], [5.0, 2.8], [3.2, 2.8]]
  # a row of pillars closer together than rho: one boundary over several obstacles
  - circle: {center: [2.2, 3.6], radius: 0.25}
  - circle: {center: [2.2, 4.2], radius: 0.2}
  - circle: {center: [2.35, 4.75], radius: 0.2}
  # a long wall behind a pillar: one obstacle, several boundaries
  - rectangle: [0.4, 6.2, 4.6, 6.5]
  - circle: {center: [1.6, 5.3], radius: 0.3}
  # clutter on the right
  - rectangle: {center: [7.2, 1.6], size: [1.6, 0.5], yaw: 0.4}
  - polygon: [[6.6, 3.2], [7.8, 3.0], [7.4, 4.2]]
  - rectangle: [8.4, 2.0, 8.8, 4.6]
  - circle: {center: [6.6, 5.6], radius: 0.45}
  - polygon: [[6.0, 6.6], [7.6, 6.6], [7.6, 7.6], [7.3, 7.6], [7.3, 6.9], [6.0, 6.9]]
  - rectangle: {center: [4.3, 5.6], size: [1.2, 0.35], yaw: -0.3}
  - circle: {center: [9.4, 5.6], radius: 0.3}
  - rectangle: [3.8, 0.3, 5.2, 0.7]
  # obstacles in the lanes to both exits of the first blocking boundary (Fig. 11)
  - circle: {center: [2.88, 2.72], radius: 0.2}
  - rectangle: {center: [4.4, 1.75], size: [0.7, 0.25], yaw: 0.2}
  # two more pillars that the lanes to the exits cross: the blocking set grows (Alg. 1-2)
  - circle: {center: [2.72, 3.24], radius: 0.23}
  - circle: {center: [3.85, 2.15], radius: 0.15}
