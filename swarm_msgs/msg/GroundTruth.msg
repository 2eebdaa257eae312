# World state for the evaluator and pictures; never sent to robots.
# Units: SI, angles in radians (REP-103); world frame: x east, y north, angles
# counter-clockwise from x. Per-robot arrays have one entry per live robot, in the order of ids.

# Header; stamp = sim time of the tick.
std_msgs/Header header

# Tick number (ticks since the start of the run).
uint64 tick

# Sim time of the tick (s).
float64 time

# Initial number of robots (count).
uint32 robots

# Ids of the live robots.
uint32[] ids

# Robot position x (m, world frame).
float64[] x

# Robot position y (m, world frame).
float64[] y

# Robot heading (rad, world frame, counter-clockwise from x).
float64[] theta

# Robot velocity x (m/s, world frame).
float64[] vx

# Robot velocity y (m/s, world frame).
float64[] vy

# Ids of the leaders, in leader order (leader index 0..L-1).
uint32[] leader_ids

# Per live robot: the boundary flag from its last broadcast.
bool[] boundary

# Radio (communication) range (m).
float64 radio_range

# Robot body radius (m).
float64 robot_radius

# Token of the run (chosen by the world, or given by swarm-launch): an evaluator evaluates
# and stops only the run whose token it holds.
string run
