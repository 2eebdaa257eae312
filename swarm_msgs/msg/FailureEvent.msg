# Robots that failed (were removed from the world) at a tick.

# Header; stamp = sim time of the failure.
std_msgs/Header header

# Tick at which the robots failed.
uint64 tick

# Ids of the failed robots.
uint32[] ids

# Cause of the failure, e.g. "random", "process_lost", "world_stop".
string reason
