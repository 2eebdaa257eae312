# The local views of a batch of robots in one message (see LocalView.msg).
# Per-robot rows are flattened row-major, row width in brackets. The neighbour relation is
# stored as a list of directed edges: edge k is heard by robot ids[edge_robot[k]] and comes
# from robot neighbour_ids[k]. Units: SI, angles in radians (REP-103); body frame of the
# hearing robot: x forward, y left, angles counter-clockwise.

# Header; stamp = sim time of the tick.
std_msgs/Header header

# Tick number (ticks since the start of the run).
uint64 tick

# [1] Ids of the robots in this batch.
uint32[] ids

# [2] Own velocity from odometry [vx, vy] (m/s, body frame).
float64[] velocity

# [1] Own angular velocity from odometry (rad/s, counter-clockwise).
float64[] omega

# [1] Index of the leader the robot is (0..L-1), -1 if not a leader.
int32[] leader

# [2] Externally given motion of a leader [vx, vy] (m/s, body frame); zero for non-leaders.
float64[] leader_command

# [per edge] Index into ids of the robot that hears this edge; ascending.
uint32[] edge_robot

# [per edge] Id of the neighbour (the sender) of this edge.
uint32[] neighbour_ids

# [per edge] Neighbour position x in the hearing robot's body frame (m).
float64[] rel_x

# [per edge] Neighbour position y in the hearing robot's body frame (m).
float64[] rel_y

# [per edge] Neighbour heading minus the hearing robot's heading, wrapped to (-pi, pi] (rad).
float64[] rel_heading

# [per edge] Row of `heard` that holds the broadcast this edge carries.
uint32[] heard_row

# The distinct broadcasts heard in the batch, one row each; an edge hears row heard_row[k].
# (Each neighbour's last broadcast is sent once even when several robots hear it; a
# neighbour whose newer messages some receivers lost also has the older row they heard.)
BroadcastBatch heard
