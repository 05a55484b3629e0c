# Sent by the assembly manager for every lockstep step, after it has acted on
# that step's measurements (an append it asked for is then already pending at
# the plant). The plant does not advance past step k before the ack for k.
std_msgs/Header header      # stamp = simulation time of the acknowledged step
uint64 step                 # the step acknowledged
bool finish                 # true: the plan is complete, end the run after this step
uint8[16] mac               # HMAC-SHA256 (first 16 bytes) under the run key (lss_core.auth); zeros: unauthenticated run
