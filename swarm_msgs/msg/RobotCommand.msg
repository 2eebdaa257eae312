# One robot's output for a tick: its desired motion and its new broadcast.
# Units: SI, angles in radians (REP-103); body frame: x forward, y left.

# Header; stamp = sim time of the tick answered.
std_msgs/Header header

# The tick whose local view this command answers.
uint64 tick

# Id of the commanding robot.
uint32 id

# Desired velocity, body frame: linear.x, linear.y (m/s), a holonomic desired-motion vector
# that the world turns into differential-drive motion; all other components unused = 0.
geometry_msgs/Twist cmd_vel

# The robot's public variables to broadcast to its neighbours.
Broadcast broadcast
