"""lss_ros.run_domain: a run already on a domain is seen before a second one starts (issue 21 item 5)."""

import subprocess
import sys
import time

from lss_ros.run_domain import LOOK_FOR, refusal, run_nodes_on_domain

#: A stand-in for a run's plant: a node /lss/plant that spins until its stdin closes.
FAKE_PLANT = """
import sys, rclpy
rclpy.init()
node = rclpy.create_node("plant", namespace="/lss")
print("up", flush=True)
sys.stdin.readline()
"""


def _domain() -> int:
    import os

    return 150 + os.getpid() % 50


def test_a_plant_on_the_domain_is_seen_at_once_and_an_empty_domain_after_the_look():
    import os

    domain = _domain()
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    t0 = time.monotonic()
    assert run_nodes_on_domain(domain) == []
    assert time.monotonic() - t0 >= LOOK_FOR
    plant = subprocess.Popen([sys.executable, "-c", FAKE_PLANT], env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    try:
        assert plant.stdout.readline().strip() == b"up"
        t0 = time.monotonic()
        assert run_nodes_on_domain(domain) == ["/lss/plant"]
        assert time.monotonic() - t0 < LOOK_FOR
        assert run_nodes_on_domain(domain + 1) == []  # another domain is not this one
    finally:
        plant.stdin.close()
        plant.wait(10)


def test_the_refusal_names_the_other_run_and_the_fix():
    text = refusal(7, ["/lss/assembly_manager", "/lss/plant"])
    assert "ROS domain 7" in text and "/lss/plant" in text and "--domain" in text
