# State of the assembly; published latched (TRANSIENT_LOCAL durability).
std_msgs/Header header      # stamp = simulation time
uint32 stage                # current stage (number of attached substructures)
SubstructureInfo[] substructures  # attached substructures, in index order
float64 stage_started_at    # s, simulation time at which this stage started
string plan                 # name of the assembly plan (sequence) being run
bool finished               # true once the plan is complete
string plan_hash            # sha256 (hex) of the run's resolved plan file (DIR/plan.resolved.yaml, lss_core.resolved_plan)
uint8[16] mac               # HMAC-SHA256 (first 16 bytes) under the run key (lss_core.auth); zeros: unauthenticated run
