# hexnav parameters (ROS 2 parameter-file format).
# Use with: hexnav run --ros-args --params-file params/hexnav.yaml
#      or:  hexnav replay BAG --params params/hexnav.yaml
# Every key below is the default; a file may give any subset.
# [unit; range]: a value outside its range is refused, with the parameter
# named, whether a file, -p or a live update (ros2 param set) sets it. The
# window edge is grid.size_cells x grid.resolution_m (40 m by default).
hexnav:
  ros__parameters:
    topics:
      # Relative names go under the node's namespace (-r __ns:=/robot1),
      # ~/ under the node's own name: /hexnav/path for node hexnav in /.
      points: points                # input: lidar cloud, sensor_msgs/PointCloud2
      odom: odom                    # input: nav_msgs/Odometry (odom -> base)
      goal: goal_pose               # input: geometry_msgs/PoseStamped (RViz "2D Goal Pose")
      tf: /tf                       # input: tf2_msgs/TFMessage
      tf_static: /tf_static         # input: tf2_msgs/TFMessage (base -> lidar)
      path: ~/path                  # output: nav_msgs/Path
      gait_plan: ~/gait_plan        # output: hexnav_msgs/GaitPlan
      height_map: ~/height_map      # output: grid_map_msgs/GridMap (elevation, count, value)
      status: ~/status              # output: hexnav_msgs/NavigatorStatus
      cmd_vel: ""                   # output: geometry_msgs/Twist from the first gait command (e.g. cmd_vel); "" = off
    frames:
      odom: odom                    # world-fixed frame of the grid and the plans
      base: base_link               # robot body frame
    grid:
      size_cells: 200               # window edge (200 x 0.2 m = 40 m) [cells; 8 to 4096]
      resolution_m: 0.2             # cell edge [m; 0.01 to 10]
      min_points: 1                 # points before a cell's height is known [points; >= 1]
      max_fused_points: 64          # temporal fusion: a cell's mean weighs at most this many points [points; 1 to 65536]
      recentre_distance_m: 1.0      # recentre the window once the robot is this far from its centre [m; 0 to the window edge]
      height_estimate: visible_max  # cell height: mean of its points (the paper's) | visible_max (highest point below the lowest ray over the cell) [mode]
      ground_from_odom: true        # cells the base stood in take the ground under it from odometry (base z - planner.base_height_m) over the lidar [bool]
    filters:
      min_range_m: 0.3              # drop points closer to the lidar [m; 0 to 1000]
      max_range_m: 30.0             # drop points farther from the lidar [m; 0 to 1000]
      body_box_m: [-0.35, 0.35, -0.3, 0.3, -0.4, 0.3]  # robot body in base frame: x_min, x_max, y_min, y_max, z_min, z_max [m; each within +-100]
      height_band_m: [-3.0, 1.5]    # keep points with height relative to base in [low, high] [m; each within +-1000]
      max_cloud_points: 1000000     # a cloud of more points (width x height) is skipped and counted, not fused [points; 1 to 268435456]
      odom_jump_m: 1.0              # consecutive odometry poses farther apart are a jump (a reset, a relocalisation): height map, pose history and plan dropped, the robot stopped until the map is rebuilt; 0 = never [m; 0 to 1000]
    planner:
      kind: cin                     # what plans: cin (capability module + value iteration) | rule (exact |dh| <= climb-limit kernels, no module) | costmap (Nav2-style: traversability filters + Dijkstra, as NavFn) [mode]
      weights: params/capability-hexapod.safetensors  # capability module weights (safetensors) [path]
      max_sweeps: 100000            # value-iteration sweep cap K [sweeps; 1 to 1e7]
      epsilon: 0.001                # early stop at max |dV| below this [value units; > 0, <= 1000]
      gamma: 1.0                    # discount; 1.0 = undiscounted (f32 ties far cells for gamma < 1) [1; > 0, <= 1]
      goal_reward: 10.0             # reward at the goal r_p [reward; > 0, <= 1e6]
      living_cost: -0.5             # living cost r_n per tripod cycle [reward / cycle; >= -1e6, < 0]
      prune_below: 0.02             # drop kernel probabilities below this [probability; >= 0, < 1]
      symmetrise: "off"             # average the module over the square's 8 symmetries: off | uncertain | all (8x network time) [mode]
      replan_period_s: 1.0          # replan at most this often while data arrives; 0 = every cloud [s; 0 to 3600]
      goal_tolerance_m: 0.3         # goal reached within this horizontal distance [m; 0 to the window edge]
      height_quantum_m: 0.01        # heights are rounded to this before planning [m; 0 to 1]
      fill_unknown_m: 0.0           # plan over unknown cells this close to the robot at the height of the ground under it (the lidar's blind ring); 0 = seen cells only [m; 0 to the window edge]
      base_height_m: 0.15           # base frame height above the ground under the feet [m; 0 to 100]
      inpaint_m: 0.0                # then plan over unknown cells this close to known ground at the lowest known height beside them (gaps between lidar rings); 0 = off [m; 0 to the window edge]
      allow_unknown: true           # then plan over the remaining unknown cells as rough ground only the high step crosses (as Nav2 plans through unknown space) [bool]
      refuse_unknown_after_stall: true  # with allow_unknown: a stall on the high step into an unknown cell refuses that cell to every step while it stays unknown (unseen ground the body cannot enter from one side is most often a slope or drop it fits on from none) [bool]
      drop_estimate_m: 0.8          # with allow_unknown: unknown cells this close to a stalled step and to ground reachable through seen cells are guessed at the lowest such ground, and a step down into one from a known cell beyond its gait's limit never succeeds (a ledge's unseen foot); 0 = off [m; 0 to the window edge]
      enforce_climb_limits: true    # a move the map shows beyond its gait's climb limit never succeeds, whatever the module predicts (a safety net at the limits) [bool]
      inflation_m: 0.28             # cells with their centre this close to a wall (a cell higher than the highest step) cannot be entered [m; 0 to 2]
      inflate_drops: false          # inflation closes the cells near a drop too (a cell more than the highest step below: a foot set over a ditch's edge goes down it) [bool]
      max_slope_deg: 0.0            # cells steeper than this cannot be entered (per axis the gentler of the two one-sided height differences: a riser is a step, not a slope); 0 = off [deg; 0 to 90]
      reset_start_ground: true      # the robot's own cell stands at the ground under the base when the map puts it farther off than the highest step [bool]
      unknown_reads_level: true     # with allow_unknown: the module reads a patch's unknown cells as level with its centre (else as filled) [bool]
      stall_timeout_s: 1.5          # a robot whose base has not moved 5 cm in this long has stalled: each first step it was commanded meanwhile (for a cycle or more) is marked failing there, with the weaker gaits, and replanned around; 0 = never [s; 0 to 3600]
      cell_hysteresis_m: 0.0        # the path's first cell stays the robot's cell while the base is this far outside it in a cell off the path (a base swaying across a cell border does not flip the plan); 0 = the cell the base is in [m; 0 to the window edge]
      distrust_after_stalls: 1      # stalls on steps the map shows within the gait's limit into one cell before its lidar height is not trusted (planned as unknown until the robot stands in it: drift smears a ledge's top past its edge, in the ledge's shadow); 0 = never [stalls; >= 0]
      forget_stalls_on_no_path: true   # when no path is left, forget the failed steps and distrusted and refused cells and plan again (as Nav2's recovery clears its costmap) [bool]
    costmap:                        # planner.kind costmap: traversability as elevation_mapping's filters compute it
      window_radius_m: 0.3          # the filters' window around a cell [m; > 0, <= 2]
      critical_slope_rad: 0.7       # a steeper cell cannot be entered [rad; > 0, <= pi/2]
      critical_step_m: 0.4          # a cell with a larger height difference to its window cannot be entered [m; > 0, <= 100]
      critical_roughness_m: 0.15    # a rougher cell (RMS off its fitted plane) cannot be entered [m; > 0, <= 100]
      weights: [0.2, 0.6, 0.2]      # weights of slope, step, roughness in 1 - traversability [1; each 0 to 1000]
      cost_scale: 2.0               # a move costs its cycles x (1 + cost_scale x (1 - traversability)) [1; 0 to 1000]
      unknown_traversability: 0.5   # traversability of unknown cells planned over (allow_unknown) [1; 0 to 1]
    timeouts:
      odom_s: 0.5                   # odometry older than this behind the newest input: stop [s; > 0, <= 3600]
      cloud_s: 1.0                  # no cloud for this long: stop [s; > 0, <= 3600]
      plan_s: 2.0                   # hexnav run's watchdog: a batch of inputs (a plan) running longer than this publishes a stop (state FAULT), and its plan is given up [s; > 0, <= 3600]
      cloud_age_s: 1.0              # a cloud stamped this far behind the clock is too old to plan on: skipped and counted (with cloud_s, the robot stops); 0 = no check (a recording played on wall time) [s; 0 to 3600]
    gaits:                          # triangle gaits, in the order of the capability weights
      step_length_m: [0.1, 0.2, 0.3]  # horizontal distance per tripod cycle [m; each > 0, <= 10; 1 to 8 gaits]
      step_height_m: [0.3, 0.2, 0.1]  # foot lift [m; each 0 to 10]
      rise_m: [0.3, 0.2, 0.1]         # body rise per cycle [m; each 0 to 10]
      cycle_s: 0.5                    # one tripod cycle's duration, for topics.cmd_vel and the stall check (a step commanded this long in a stall is blamed) [s; > 0, <= 3600]
      foot_reach_m: 0.0               # how far the feet step ahead of the body's centre: a move is walked with the highest-lifting gait of the moves ahead whose step lies within this reach of the body during it; 0 = each move its own gait [m; 0 to 10]
    lidar:                          # base_from_lidar when /tf_static and /tf have none, if from_params
      xyz_m: [0.0, 0.0, 0.3]        # lidar origin in the base frame [m; each within +-100]
      rpy_rad: [0.0, 0.0, 0.0]      # lidar roll, pitch, yaw in the base frame [rad; each within +-100]
      from_params: false            # use xyz_m / rpy_rad for a cloud whose frame has no transform to the base; false: such a cloud is skipped and counted
