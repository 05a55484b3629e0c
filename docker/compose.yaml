# The plant and a controller host in two containers on one bridge network: the two-machine run of
# docs/external-hosts.md, the way tests/netns/test_two_hosts.py runs it in two
# network namespaces. Build the image first (docker/Dockerfile), then:
#
#   docker build -f docker/Dockerfile -t lss .
#   docker compose -f docker/compose.yaml up
#
# The run's key is handed over outside DDS: `lss run --key` creates /keys/run.key in a volume that
# only these two containers mount; the host waits for it. The volume outlives the run, and the next
# `up` uses the same key: each run still signs with a key of its own (the key file's and a new run id,
# docs/security.md), and the host joins the run of the first load that names its incarnation, so an
# earlier run's recorded traffic is refused in a later one. The bag lands in ./runs/c5-external.
# Discovery: LOCALHOST plus a static peer each way (--peer), so each container finds the other at
# its fixed address and nothing else (data goes over UDP: each container has its own /dev/shm and
# addresses, so Fast DDS does not try shared memory between them).
name: lss-two-hosts

x-ros-env: &ros-env
  ROS_DOMAIN_ID: "7"

services:
  plant:
    image: lss
    hostname: plant
    environment: *ros-env
    networks:
      lssnet:
        ipv4_address: 172.28.5.10
    volumes:
      - keys:/keys
      - ./../runs:/runs
    command: >-
      ros2 run lss_tools lss run --plan c5 --deploy external --key /keys/run.key
      --peer 172.28.5.11 --host-wait 120 --out /runs/c5-external
  controllers:
    image: lss
    hostname: controllers
    environment: *ros-env
    networks:
      lssnet:
        ipv4_address: 172.28.5.11
    volumes:
      - keys:/keys:ro
    depends_on: [plant]
    command: >-
      bash -c 'until test -s /keys/run.key; do sleep 0.5; done;
      exec ros2 run lss_tools lss host --substructures 1-5 --name controller_host_controllers
      --key /keys/run.key --peer 172.28.5.10'

networks:
  lssnet:
    driver: bridge
    ipam:
      config:
        - subnet: 172.28.5.0/24

volumes:
  keys:
