# Measurement of one assembled substructure at one simulation step (plant -> controller).
# Signals as in MODEL.md section 4; all displacements are along global z.
std_msgs/Header header      # stamp = simulation time of the step
uint32 stage                # assembly stage (number of attached substructures)
uint32 substructure         # substructure index, 1-based
uint64 step                 # simulation step counter k (t_k = k*h)
float64 y                   # m, z displacement of the sensor-frame centroid
float64 ydot                # m/s, z velocity of the sensor-frame centroid
float64 tip_z               # m, z displacement of the tip-frame centroid
float64 tip_zdot            # m/s, z velocity of the tip-frame centroid
uint8[16] mac               # HMAC-SHA256 (first 16 bytes) under the run key (lss_core.auth); zeros: unauthenticated run
