# One robot's public variables: what it broadcasts each tick to the neighbours in radio range.
# Units: SI, angles in radians (REP-103). Sender body frame: x forward, y left,
# angles counter-clockwise from x. L = number of leaders.

# Sender robot id.
uint32 id

# Sender's own velocity from odometry [vx, vy] (m/s, sender body frame).
float64[2] velocity

# The motion vector the sender chose this tick [vx, vy] (m/s, sender body frame).
float64[2] command

# True if the sender has an open sector, i.e. lies on a boundary (exterior or hole).
bool boundary

# Running average of the open-sector angles along the sender's boundary (rad).
float64 boundary_angle

# True if the sender's boundary is the exterior or a large hole.
bool large_boundary

# Hop count to each leader, length L (hops; 2147483647 = unknown).
int32[] leader_hops

# Each leader's velocity as known to the sender, flattened [vx0, vy0, vx1, vy1, ...],
# length 2L (m/s, sender body frame).
float64[] leader_velocity

# Direction towards each leader, flattened [dx0, dy0, dx1, dy1, ...], length 2L
# (unit vectors, sender body frame).
float64[] leader_direction

# Help-signal strength towards each leader, length L (dimensionless).
float64[] help

# b(r): hop distance to the nearest boundary robot (hops).
int32 boundary_hops

# t(r): local thickness of the swarm at the sender (hops).
int32 thickness

# h(r): hop distance to the swarm's centre, i.e. to the robots of maximal thickness (hops).
int32 centre_hops

# Exponential moving average of the thickness t(r) (hops).
float64 thickness_ema

# Robot density measured this tick (robots/m^2).
float64 density_raw

# Robot density averaged over time and neighbours (robots/m^2).
float64 density

# Demand for robots at a tense critical link, decaying per hop (dimensionless, strategy stretch).
float64 demand
