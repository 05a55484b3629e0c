#!/usr/bin/env bash
# Build ros2_ws with colcon and the pip toolchain in a venv of its own
# (ros2_ws/.venv-colcon: one lss_msgs per venv, see ros2_ws/README.md), then
# check the install: the interfaces import, the node executables are where
# `ros2 run` looks for them, and `lss simulate` runs from the install.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
venv=$root/ros2_ws/.venv-colcon
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
[[ -x $venv/bin/python ]] || python3 -m venv "$venv"
"$venv/bin/pip" install --disable-pip-version-check -q -r "$root/requirements.txt" \
    -r "$root/msgs_config/build-requirements.txt" colcon-common-extensions==0.3.0
# shellcheck disable=SC1091
source "$venv/bin/activate"
cd "$root/ros2_ws"
start=$SECONDS
colcon build --event-handlers console_cohesion- >colcon.log 2>&1 || { tail -50 colcon.log; exit 1; }
echo "colcon build: $((SECONDS - start)) s"
set +u
# shellcheck disable=SC1091
source install/setup.bash
set -u
for exe in sim_node/lib/sim_node/plant sim_node/lib/sim_node/assembly_manager lss_tools/lib/lss_tools/lss \
           controller_nodes/lib/controller_nodes/controller controller_nodes/lib/controller_nodes/controller_host; do
    [[ -x install/$exe ]] || { echo "missing install/$exe"; exit 1; }
done
python -c "import lss_msgs.msg, lss_msgs.srv, sim_node.plant_node, controller_nodes.controller_node; print('imports: ok')"
for launch in lss_run.launch.yaml lss_run_composed.launch.yaml controller_host.launch.yaml; do
    [[ -f install/lss_msgs/share/lss_msgs/launch/$launch ]] || { echo "launch file $launch not installed"; exit 1; }
done
LSS_DATABASE=$(mktemp -d)/db.sqlite install/lss_tools/lib/lss_tools/lss simulate c5 --t-end 1 --out "$(mktemp -d)/c5.npz"
echo "colcon workspace: ok"
