# Evaluation of one run: whether and when the swarm disconnected, and how much survived.
# Units: SI (REP-103); world frame: x east, y north.

# Header; stamp = sim time of the report.
std_msgs/Header header

# Tick of the report.
uint64 tick

# Sim time of the report (s).
float64 time

# True if the live robots no longer form one connected radio graph.
bool disconnected

# First tick at which the leaders were in different components (0 = never).
uint64 leaders_split_tick

# Initial number of robots (count).
uint32 robots

# Number of live robots (count).
uint32 alive

# Number of connected components of the live robots' radio graph (count).
uint32 components

# Leader positions in leader order (m, world frame; z = 0).
geometry_msgs/Point[] leader_positions

# Length of a Euclidean Steiner tree connecting the leader positions (m).
float64 steiner_length

# Evaluation ratio taken over the live robots (dimensionless); the exact definition is
# the one computed by swarm_eval's evaluator.
float64 ratio_alive

# The same ratio taken over all initial robots (dimensionless).
float64 ratio_all

# Name of the control strategy evaluated.
string strategy

# Random seed of the run.
uint64 seed

# Robot failure rate per robot (1/s).
float64 failure_rate

# Token of the run evaluated (GroundTruth.run): a world stops only on a report of its own run.
string run
