# A distributed run: plant, assembly manager (which places the controllers as
# its `deploy` parameter says: a process per substructure, controller-host
# processes it starts, or hosts that announce themselves; lss_core.deployments)
# and the bag recorder, all in namespace /lss.
# `lss run` writes the parameters file from an assembly plan and runs this
# file with `lss launch`; on a ROS 2 Jazzy install the same file runs with
#   ros2 launch lss_msgs lss_run.launch.yaml params_file:=PARAMS.yaml bag:=DIR/bag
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
    description: record /lss/**, /clock and /diagnostics into the bag
- arg:
    name: record_streams
    default: "false"
    description: also record the per-substructure measurement and control streams (/lss/plant/step holds every measurement)
- node:
    pkg: sim_node
    exec: plant
    name: plant
    namespace: /lss
    param:
    - from: $(var params_file)
- node:
    pkg: sim_node
    exec: assembly_manager
    name: assembly_manager
    namespace: /lss
    on_exit: shutdown
    param:
    - from: $(var params_file)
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
