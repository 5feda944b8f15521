# What the navigator is doing and how its last plan went.

uint8 IDLE = 0          # no goal
uint8 PLANNING = 1      # planning toward the goal
uint8 FOLLOWING = 2     # a plan exists and is being followed
uint8 REACHED = 3       # the robot is at the goal
uint8 NO_PATH = 4       # no path to the goal through the current grid
uint8 STALE_INPUT = 5   # the point cloud or odometry is too old to plan on
uint8 GOAL_CLIPPED = 6  # goal outside the window: planning toward the nearest window cell
uint8 FAULT = 7         # the planner failed (panicked, or a plan overran timeouts.plan_s): the robot was sent a stop

std_msgs/Header header      # stamp of the inputs the state is based on; frame of `goal`
uint8 state                 # one of the constants above
string reason               # human-readable detail for the state, empty if none
float32 planning_time_ms    # time the last plan took [ms]
uint32 iterations           # value-iteration sweeps of the last plan (prioritised: backups / states) [sweeps]
uint32 path_cells           # cells on the planned path, start and goal included; 0 without a plan [cells]
float32 distance_to_goal_m  # straight-line horizontal distance from the robot to the goal; NaN without a goal [m]
uint32 cycles_to_goal       # tripod cycles the plan needs to reach the goal; 0 without a plan [cycles]
geometry_msgs/Point goal    # the goal planned toward, in header.frame_id (the clipped goal when GOAL_CLIPPED) [m]
