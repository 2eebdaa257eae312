# The outputs of a batch of robots for one tick (see RobotCommand.msg).
# Per-robot rows are flattened row-major, row width in brackets.
# Units: SI (REP-103); body frame of each robot: x forward, y left.

# Header; stamp = sim time of the tick answered.
std_msgs/Header header

# The tick whose local views these commands answer.
uint64 tick

# [1] Ids of the commanding robots.
uint32[] ids

# [2] Desired holonomic velocity [vx, vy] (m/s, body frame).
float64[] cmd_vel

# The robots' new broadcasts, one row per robot in the order of ids.
BroadcastBatch broadcast
