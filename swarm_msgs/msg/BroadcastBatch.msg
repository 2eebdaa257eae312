# The broadcasts of many robots in one message: one row per robot, the fields of
# Broadcast.msg as columns. Per-robot rows are flattened row-major; the row width is
# given in brackets ([1] = one value per robot). L = number of leaders (field `leaders`).
# Units: SI, angles in radians (REP-103); vectors are in each sender's body frame
# (x forward, y left, angles counter-clockwise).

# Header; stamp = sim time of the tick these broadcasts belong to.
std_msgs/Header header

# L: number of leaders, i.e. the row width of the per-leader columns.
uint32 leaders

# [1] Sender robot id.
uint32[] id

# [2] Sender velocity from odometry [vx, vy] (m/s, sender body frame).
float64[] velocity

# [2] The motion vector the sender chose this tick [vx, vy] (m/s, sender body frame).
float64[] command

# [1] True if the sender has an open sector (lies on a boundary).
bool[] boundary

# [1] Running average of the open-sector angles along the sender's boundary (rad).
float64[] boundary_angle

# [1] True if the sender's boundary is the exterior or a large hole.
bool[] large_boundary

# [L] Hop count to each leader (hops; 2147483647 = unknown).
int32[] leader_hops

# [2L] Each leader's velocity [vx, vy] per leader (m/s, sender body frame).
float64[] leader_velocity

# [2L] Direction towards each leader [dx, dy] per leader (unit vectors, sender body frame).
float64[] leader_direction

# [L] Help-signal strength towards each leader (dimensionless).
float64[] help

# [1] b(r): hop distance to the nearest boundary robot (hops).
int32[] boundary_hops

# [1] t(r): local thickness of the swarm (hops).
int32[] thickness

# [1] h(r): hop distance to the swarm's centre (hops).
int32[] centre_hops

# [1] Exponential moving average of the thickness (hops).
float64[] thickness_ema

# [1] Robot density measured this tick (robots/m^2).
float64[] density_raw

# [1] Robot density averaged over time and neighbours (robots/m^2).
float64[] density

# [1] Demand for robots at a tense critical link, decaying per hop (strategy stretch).
float64[] demand
