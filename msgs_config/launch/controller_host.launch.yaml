# A controller host for runs deployed with `lss run --deploy external`: one process that loads the
# controllers of the substructures it serves when the run's assembly manager (on this machine or
# another, found through DDS discovery) asks for them. `lss host` runs this file; on a ROS 2 Jazzy
# install the same file runs with
#   LSS_RUN_KEY_FILE=run.key ros2 launch lss_msgs controller_host.launch.yaml substructures:=1-5
# (the run's key, handed over outside DDS: the run.key that lss run wrote in its output directory).
# The host announces the substructures on /lss/controller_hosts and exits when the run is over.
launch:
- arg:
    name: substructures
    description: the substructures this host serves, e.g. 1-5, 10-18 or 1,3,5-7
- arg:
    name: name
    default: controller_host
    description: the host's node name, unique on the domain (/lss/NAME)
- arg:
    name: exit_when_run_ends
    default: "true"
    description: exit once the run's assembly state says it is finished
- arg:
    name: node_parameter_services
    default: get_parameters
    description: parameter services of each hosted controller node (get_parameters for ros2 param get; add list_parameters for ros2 param list and dump, at a start-up cost at large N)
- node:
    pkg: controller_nodes
    exec: controller_host
    name: $(var name)
    namespace: /lss
    on_exit: shutdown
    param:
    - name: substructures
      value: $(var substructures)
    - name: exit_when_run_ends
      value: $(var exit_when_run_ends)
    - name: node_parameter_services
      value: $(var node_parameter_services)
