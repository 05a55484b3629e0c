"""The project's Fast DDS profile is used unless the user names one, and it is a valid Fast DDS XML file."""

import xml.etree.ElementTree as ET

from lss_core.config_paths import DDS_PROFILE_VARIABLES, dds_profile_environment

NS = {"p": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def test_the_profile_is_set_unless_the_user_set_one():
    env = dds_profile_environment({})
    assert list(env) == [DDS_PROFILE_VARIABLES[0]]
    for var in DDS_PROFILE_VARIABLES:
        assert dds_profile_environment({var: "/my/profile.xml"}) == {}


def test_the_profile_is_a_default_participant_profile_that_only_times_discovery():
    (path,) = dds_profile_environment({}).values()
    root = ET.parse(path).getroot()
    (participant,) = root.findall("p:participant", NS)
    assert participant.get("is_default_profile") == "true"
    discovery = participant.find("p:rtps/p:builtin/p:discovery_config", NS)
    announce = discovery.find("p:leaseAnnouncement", NS)
    assert int(announce.find("p:sec", NS).text) == 0 and int(announce.find("p:nanosec", NS).text) == 500_000_000
    assert participant.find("p:rtps/p:userTransports", NS) is None  # transports stay rmw_fastrtps's


def test_a_node_starts_with_the_profile(tmp_path):
    """rclpy loads it (a malformed profile would make Fast DDS fail the participant)."""
    import os
    import subprocess
    import sys

    code = "import rclpy; rclpy.init(); n = rclpy.create_node('profile_probe'); n.destroy_node(); rclpy.shutdown()"
    env = {**os.environ, **dds_profile_environment({})}
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert res.returncode == 0 and "error" not in res.stderr.lower(), res.stderr
