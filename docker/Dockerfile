# The same packages on the official ROS 2 Jazzy image, built with colcon and
# run with the real `ros2 launch` (see docs/colcon-docker.md).
#
#   docker build -f docker/Dockerfile -t lss .
#   docker run --rm -v $PWD/runs:/runs lss                      # c5 run, bag in ./runs/c5/bag
#   docker run --rm -it lss bash                                 # a shell with the workspace sourced
FROM ros:jazzy-ros-base

# Python dependencies of the packages (their setup.py): from Ubuntu where its version is the one the code
# needs, else from PyPI pinned as requirements.txt pins them (docker/requirements-image.txt; pydantic 2, as
# Ubuntu's python3-pydantic is 1.10). NumPy stays Ubuntu's (1.26): ROS 2 Jazzy's message packages are built
# against it, and the constraint keeps pip from replacing it.
# tests/architecture/test_docker_requirements.py checks this against the project's requirements.
COPY docker/requirements-image.txt /tmp/requirements-image.txt
RUN apt-get update && apt-get install -y --no-install-recommends \
        python3-numpy python3-scipy python3-yaml python3-pip python3-lz4 python3-matplotlib \
        ros-jazzy-rosbag2-storage-mcap ros-jazzy-ros2bag \
    && python3 -c "import numpy; print('numpy==' + numpy.__version__)" > /tmp/keep-numpy.txt \
    && pip3 install --break-system-packages --no-cache-dir -c /tmp/keep-numpy.txt -r /tmp/requirements-image.txt \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /ws
COPY msgs_config src/msgs_config
COPY lss_core src/lss_core
COPY lss_ros src/lss_ros
COPY sim_node src/sim_node
COPY lss_tools src/lss_tools
COPY controller_nodes src/controller_nodes
RUN . /opt/ros/jazzy/setup.sh && colcon build --event-handlers console_direct-

# DDS stays inside the container's loopback unless told otherwise.
ENV ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
COPY docker/entrypoint.sh /entrypoint.sh
ENTRYPOINT ["/entrypoint.sh"]
# `lss run` writes the parameters from the plan and runs msgs_config/launch/lss_run.launch.yaml;
# with the workspace sourced, `ros2 launch lss_msgs lss_run.launch.yaml params_file:=...` runs it directly.
CMD ["ros2", "run", "lss_tools", "lss", "run", "--plan", "c5", "--out", "/runs/c5"]
