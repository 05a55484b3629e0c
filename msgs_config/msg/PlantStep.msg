# All substructures' outputs of one step in one message, published by the plant
# before the per-substructure measurements (the assembly manager's and the
# progress display's input; one delivery instead of one per substructure).
std_msgs/Header header      # stamp = simulation time t_k
uint64 step                 # k
uint32 stage                # number of attached substructures, N
float64[] y                 # m, sensor-frame centroid z of substructures 1..N
float64[] ydot              # m/s
float64[] tip_z             # m, tip-frame centroid z
float64[] u_applied         # N, U of step k-1 as applied over the last step (N values, 0 at k = 0)
string[] laws               # the names law_index points to, each once: a control law's name, "" (no
                            # command yet) or "timeout:<policy>" (the plant's timeout policy stood in)
uint16[] law_index          # per substructure (N values): laws[law_index[i]] gave u_applied[i]
uint8[16] mac               # HMAC-SHA256 (first 16 bytes) under the run key (lss_core.auth); zeros: unauthenticated run
