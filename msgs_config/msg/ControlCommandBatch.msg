# The commands of the controllers one controller host runs, in one message (published by the hosts of
# lss run --deploy hosts:K and external on /lss/controller_commands, read by the plant): one delivery on
# the plant's critical path instead of one per controller. Every command is also published on its own
# /lss/substructure_<i>/control topic as a ControlCommand with the same values (the bag, ros2 topic echo).
std_msgs/Header header      # stamp = simulation time of the step the commands answer
string host                 # the publishing host's fully qualified node name
uint32[] hosted             # substructures whose controllers the host has loaded now: the plant reads no
                            # control topic for these
uint32[] substructure       # per command: its substructure, 1-based
uint64[] step               # per command: the step of the measurements it answers
float64[] u                 # per command: N, U of Eq. 23 (the plant applies the force -U)
string[] law                # per command: the name of the control law that computed it
uint8[16] mac               # HMAC-SHA256 (first 16 bytes) under the run key over every field above, the
                            # header's stamp too, not its frame_id (lss_core.auth); zeros: unauthenticated run
