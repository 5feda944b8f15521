# The planned walk from the robot's cell to the goal: the gait commands in
# execution order and the poses the robot is planned to pass through.

# Stamp of the inputs the plan was made from; frame of `poses` (the grid frame).
std_msgs/Header header

# Walking commands in execution order.
GaitCommand[] commands

# Planned poses in header.frame_id, one per path cell, from the start cell to
# the goal cell; position in [m], orientation = walking direction.
geometry_msgs/Pose[] poses
