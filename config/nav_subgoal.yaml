# Parameters of the nav_subgoal nodes. Load with:
#   ros2 run nav_subgoal planner_node --ros-args --params-file config/nav_subgoal.yaml
# Every value is a float where the parameter is a float (ROS parameters are typed: write 0.0).
planner_node:
  ros__parameters:
    # Robot and planner (PlannerParams; the paper's defaults).
    body_radius_m: 0.10
    safety_clearance_m: 0.03
    exit_clearance_m: 0.02
    rho_factor: 2.0
    range_noise_sigma_m: 0.0  # scanner's 1-sigma range noise (README: SICK, Hokuyo)
    range_average_s: 1.0      # noisy scans: average each beam over this many past seconds (0 = off)
    surface_fit: true         # noisy scans: put returns on the line fitted to a straight surface
    goal_tolerance_m: 0.05
    subgoal_tolerance_m: 0.03
    max_linear_speed_mps: 0.4
    max_angular_speed_radps: 1.5
    max_linear_accel_mps2: 1.0
    max_angular_accel_radps2: 4.0
    heading_tolerance_rad: 0.05
    max_driving_turn_rad: 1.0472  # rule 7: turn in place above this heading error (about pi/3)
    strategy: closer          # left | right | closer (README: why closer)
    scan_memory_s: 10.0       # <360 degree scanners: remember the unseen sector (0 = off)
    # Termination rules of Alg. 3 (README, "Readings").
    progress_margin_m: 0.05   # a decrease of d(C, G) by this much is progress
    progress_timeout_s: 10.0  # no progress for this long while blocked: follow the boundary
    stall_timeout_s: 15.0     # no motion and no change of d(C, G) for this long: a stall
    side_hysteresis_m: 0.2    # 'closer': the held side wins unless the other is this much closer
    max_reversals: 2          # reversals of the following direction per run (an integer)
    # Remembered obstacle field and safe subgoal graph (planning over everything seen).
    speckle_filter: false     # true: lone returns (dust, reflections) count once seen in 3 scans
    memory: false             # true: plan over everything seen (README: memory mode)
    memory_on_repeat: false   # true, memory off: plan over memory once the path repeats itself (rule 13)
    memory_replan_s: 2.0      # memory mode: re-plan this long after the last search, s
    memory_spacing_factor: 0.125  # thinning cell = factor * r
    memory_radius_m: 50.0
    memory_max_points: 200000     # an integer
    memory_corner_step_rad: 0.35
    memory_edge_max_m: 8.0
    memory_unseen_cost: 0.02  # rule 17: extra cost per metre of an edge through unseen space
    memory_search_steps: 400  # search steps per scan, an integer (0: the whole search at once)
    # Laser mount: pose of the scan's frame in base_link.
    laser_x_m: 0.0
    laser_y_m: 0.0
    laser_yaw_rad: 0.0
    # Node.
    scan_timeout_s: 0.2
    odom_timeout_s: 0.2
    scan_odom_skew_s: 0.2     # scan stamp vs newest odometry stamp: farther apart, stop (0 = off)
    watchdog_rate_hz: 50.0
    odom_frame: odom
    base_frame: base_link
    laser_frame: ''           # '' = the first scan's frame; scans in another are refused
    use_stamped_cmd_vel: false
    markers_rate_hz: 5.0      # only while someone subscribes to ~/markers or ~/path
    status_rate_hz: 5.0
    path_spacing_m: 0.05
    path_max_poses: 2000

fake_laser_node:
  ros__parameters:
    mode: sim                 # sim | replay (replay: the bag tools)
    world_file: ''            # '' = the default world (config/worlds/default.yaml)
    seed: 0
    scan_rate_hz: 40.0
    odom_rate_hz: 50.0
    cmd_vel_timeout_s: 0.5
    use_stamped_cmd_vel: false
    publish_clock: false      # true: simulated /clock (run the planner with use_sim_time)
    publish_goal: false       # true: send the world's goal on goal_pose once
    publish_tf: true          # /tf and /tf_static, when tf2_msgs is installed
    laser_frame: laser
    odom_frame: odom
    base_frame: base_link
