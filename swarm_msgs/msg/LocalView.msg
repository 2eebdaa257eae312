# What one robot senses this tick, delivered by the world (which is the radio medium).
# Units: SI, angles in radians (REP-103). Body frame of the receiving robot: x forward,
# y left, angles counter-clockwise from x.

# Header; stamp = sim time of the tick.
std_msgs/Header header

# Tick number (ticks since the start of the run).
uint64 tick

# Id of the robot this view belongs to.
uint32 id

# Own velocity from odometry, body frame: linear (m/s), angular.z (rad/s).
geometry_msgs/Twist odometry

# Index of the leader this robot is (0..L-1), -1 if it is not a leader.
int32 leader

# Externally given motion of a leader (m/s, body frame; z unused = 0); zero for non-leaders.
geometry_msgs/Vector3 leader_command

# Ids of the neighbours in radio range, one entry per neighbour.
uint32[] neighbour_ids

# Neighbour position x in this robot's body frame (m), one entry per neighbour.
float64[] rel_x

# Neighbour position y in this robot's body frame (m), one entry per neighbour.
float64[] rel_y

# Neighbour heading minus own heading, wrapped to (-pi, pi] (rad), one entry per neighbour.
float64[] rel_heading

# The neighbours' last broadcasts, one row per neighbour in the order of neighbour_ids.
BroadcastBatch heard
