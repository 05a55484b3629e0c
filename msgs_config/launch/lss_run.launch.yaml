# A distributed run: plant, assembly manager (which places the controllers as
# its `deploy` parameter says: a process per substructure, controller-host
# processes it starts, or hosts that announce themselves; lss_core.deployments)
# and the bag recorder, all in namespace /lss.
# `lss run` writes the resolved plan (DIR/plan.resolved.yaml, every node's one
# source of the plan) and the parameters file (DIR/params.yaml: the plan file,
# its sha256 and how the run is carried out), and runs this file with
# `lss launch`; the same parameters file runs under this file alone:
#   lss launch lss_msgs lss_run.launch.yaml params_file:=DIR/params.yaml bag:=DIR/bag2
# and on a ROS 2 Jazzy install
#   ros2 launch lss_msgs lss_run.launch.yaml params_file:=DIR/params.yaml bag:=DIR/bag2
# (with LSS_RUN_KEY_FILE=DIR/run.key for a run with a key).
# Who must read the run from step 0 is said here, not in the parameters file:
# the recorder (record, record_streams) and the watchers (lss run names its monitor).
# The run ends when the assembly manager exits (on_exit: shutdown).
launch:
- arg:
    name: params_file
    description: ROS 2 parameters file for /lss/plant and /lss/assembly_manager (lss run writes it)
- arg:
    name: bag
    default: lss_bag
    description: directory of the rosbag2 (MCAP) recording
- arg:
    name: record
    default: "true"
    description: record /lss/**, /clock and /diagnostics into the bag (the run waits for the recorder)
- arg:
    name: record_streams
    default: "false"
    description: also record the per-substructure measurement and control streams (/lss/plant/step holds every measurement)
- arg:
    name: watchers
    default: none
    description: fully qualified nodes (comma-separated; none = nobody) that must read the assembly state and /diagnostics before the run steps (lss run names its monitor)
- node:
    pkg: sim_node
    exec: plant
    name: plant
    namespace: /lss
    param:
    - from: $(var params_file)
    - name: wait_for_recorder
      value: $(var record)
    - name: record_streams
      value: $(var record_streams)
- node:
    pkg: sim_node
    exec: assembly_manager
    name: assembly_manager
    namespace: /lss
    on_exit: shutdown
    param:
    - from: $(var params_file)
    - name: wait_for_recorder
      value: $(var record)
    - name: record_streams
      value: $(var record_streams)
    - name: watchers
      value: $(var watchers)
- node:
    pkg: sim_node
    exec: recorder
    name: recorder
    namespace: /lss
    if: $(var record)
    param:
    - name: output
      value: $(var bag)
    - name: record_streams
      value: $(var record_streams)
