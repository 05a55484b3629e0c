# A controller host says which substructures it serves (latched on /lss/controller_hosts, one sample per
# host). The assembly manager of `lss run --deploy external` waits for these before step 0 and asks the
# host that serves substructure i to load its controller (lss_msgs/srv/LoadController).
string node                 # the host's fully qualified node name, e.g. /lss/controller_host_b
string substructures        # as the host was given them, e.g. 1-5 or 1,3,5-7
uint32[] served             # the same, expanded and sorted (empty: any substructure)
uint64 incarnation          # random per host process: a new value is a restarted host (load again)
uint8[16] mac               # HMAC-SHA256 (first 16 bytes) under the run key (lss_core.auth); zeros: unauthenticated run
