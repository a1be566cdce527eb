# The heartbeat of one end of a bond.
std_msgs/Header header
string id           # the bond's id (nav2: the managed node's name)
string instance_id  # this end's unique id
bool active

# Both ends' timeouts in every message make a mismatch between them easy to see.
float32 heartbeat_timeout
float32 heartbeat_period
