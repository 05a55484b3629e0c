# Control force for one substructure at one simulation step (controller -> plant).
std_msgs/Header header      # stamp = simulation time of the step this answers
uint32 substructure         # substructure index, 1-based
uint64 step                 # step of the measurement this command answers
float64 u                   # N, U of Eq. 23; the plant applies the force -U
string law                  # name of the control law that computed u
uint8[16] mac               # HMAC-SHA256 (first 16 bytes) under the run key (lss_core.auth); zeros: unauthenticated run
