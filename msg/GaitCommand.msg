# One walking command for the hexapod: walk `cycles` tripod cycles of one
# triangle gait (step length / step height / rise) in one of the planner's
# eight grid directions.

# Grid direction indices, counter-clockwise from +x of the grid frame.
uint8 DIRECTION_E = 0
uint8 DIRECTION_NE = 1
uint8 DIRECTION_N = 2
uint8 DIRECTION_NW = 3
uint8 DIRECTION_W = 4
uint8 DIRECTION_SW = 5
uint8 DIRECTION_S = 6
uint8 DIRECTION_SE = 7

uint8 direction                # grid direction, one of DIRECTION_* [index 0..7]
uint8 gait                     # triangle gait, index into the planner's gait table [index]
float32 direction_in_body_rad  # walking direction in the body frame, counter-clockwise from body +x [rad]
float32 step_length_m          # horizontal distance per tripod cycle [m]
float32 step_height_m          # how high a swinging foot lifts [m]
float32 rise_m                 # how far the body rises during a cycle [m]
uint32 cycles                  # tripod cycles to walk [cycles]
float32 distance_m             # horizontal distance the command covers [m]
