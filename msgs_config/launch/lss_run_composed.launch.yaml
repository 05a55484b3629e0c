# The whole run in one process (plant, assembly manager, every controller),
# the fastest deployment, plus the bag recorder. Parameters and arguments as in
# lss_run.launch.yaml; the manager's `deploy` parameter must be `composed` (the
# deployment whose launch file this is: lss_core/lss_core/deployments/composed.py).
# The inline parameters reach every node of the process; each takes those it declares.
launch:
- arg:
    name: params_file
    description: ROS 2 parameters file for /lss/plant, /lss/assembly_manager and /lss/controller_container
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
    exec: container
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
