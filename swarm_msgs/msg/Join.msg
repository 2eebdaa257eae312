# A robot process announces the robots it hosts, on /swarm/join (reliable, transient local).
# The world then delivers their local views and waits for their commands.

# Header; stamp = the process's clock when it (re)announced itself.
std_msgs/Header header

# Name of the process; its batch views arrive on /swarm/<name>/views.
string name

# Ids of the robots it hosts.
uint32[] ids

# True: one node per robot, views on /robot_<id>/local_view, commands on /robot_<id>/command.
# False: one node for the batch, LocalViewBatch on /swarm/<name>/views, CommandBatch on
# /swarm/commands.
bool per_robot
