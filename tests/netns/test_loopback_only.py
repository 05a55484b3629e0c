"""With the project's default settings no DDS packet leaves loopback.

``lss run`` in namespace ``a``, which has a second interface with an address (the veth to ``b``)
that DDS could use: nothing goes out on the veth while the run is on, also when the caller's
environment asks for a wider discovery range (``lss run`` sets the range of every process it
starts, its own monitor included, from ``--discovery``). The controls show that the check can fail:
the same run with ``--discovery subnet``, or with ``--peer`` the address of ``b``, does send RTPS
on the veth.
"""

import sys

from system_conftest import ros_env

from lss_core.config_paths import dds_profile_environment


def _lss_run(pair, tmp_path, domain, *options, **env_extra):
    """``lss run --plan c5 --t-end 0.5`` inside namespace ``a``; what its veth carried meanwhile."""
    out = tmp_path / "run"
    env = ros_env(domain, LSS_DATABASE=tmp_path / "substructures.sqlite", **dds_profile_environment())
    env.update(env_extra)
    lo_tx0 = pair.tx_packets(pair.a, "lo")
    tx0, rx0 = pair.tx_packets(pair.a), pair.rx_packets(pair.b)
    capture = pair.capture(pair.a)  # counts what crosses the veth end of a, by kind (RTPS, IGMP, ARP...)
    cmd = [sys.executable, "-m", "lss_cli.main", "run", "--plan", "c5", "--t-end", "0.5", "--out", out]
    res = pair.run(
        pair.a, [*cmd, "--no-record", "--no-plots", *options], env=env, capture_output=True, text=True, timeout=180
    )
    seen = capture.stop()
    launch_log = out / "launch.log"
    return {
        "returncode": res.returncode,
        "veth_tx": pair.tx_packets(pair.a) - tx0,
        "veth_rx_b": pair.rx_packets(pair.b) - rx0,
        "lo_tx": pair.tx_packets(pair.a, "lo") - lo_tx0,
        "captured_out": seen["out"],
        "captured_udp": seen["udp_ports"],
        "summary": (out / "summary.json").is_file(),
        "detail": res.stdout + res.stderr + (launch_log.read_text() if launch_log.exists() else ""),
    }


def _assert_nothing_on_the_veth(run):
    assert run["returncode"] == 0, run["detail"]
    assert run["summary"]
    assert run["lo_tx"] > 100, run  # DDS did run, on the namespace's loopback
    assert run["veth_tx"] == 0 and run["veth_rx_b"] == 0, run
    assert run["captured_out"] == {}, run


def test_lss_run_with_default_settings_sends_nothing_off_loopback(two_namespaces, tmp_path, domain):
    pair = two_namespaces
    assert pair.interfaces(pair.a) == sorted(["lo", pair.veth_a])  # the veth is the only way out
    _assert_nothing_on_the_veth(_lss_run(pair, tmp_path, domain))


def test_a_wider_range_in_the_callers_environment_does_not_widen_lss_run(two_namespaces, tmp_path, domain):
    pair = two_namespaces
    run = _lss_run(pair, tmp_path, domain, ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET", ROS_STATIC_PEERS=pair.addr_b)
    _assert_nothing_on_the_veth(run)


def test_control_discovery_subnet_does_send_dds_on_the_veth(two_namespaces, tmp_path, domain):
    pair = two_namespaces
    run = _lss_run(pair, tmp_path, domain, "--discovery", "subnet")
    assert run["returncode"] == 0, run["detail"]
    assert run["captured_out"].get("rtps", 0) > 0, run
    assert any(k.startswith("out rtps 239.255.0.1:") for k in run["captured_udp"]), run  # SPDP multicast
    assert run["veth_tx"] >= run["captured_out"]["rtps"], run
    assert run["veth_rx_b"] == run["veth_tx"], run  # what a sent, b received: the veth is a real link


def test_control_a_static_peer_does_send_dds_on_the_veth(two_namespaces, tmp_path, domain):
    pair = two_namespaces
    run = _lss_run(pair, tmp_path, domain, "--peer", pair.addr_b)
    assert run["returncode"] == 0, run["detail"]
    assert run["captured_out"].get("rtps", 0) > 0, run
    assert any(k.startswith(f"out rtps {pair.addr_b}:") for k in run["captured_udp"]), run  # to the peer
    assert not any("239.255" in k for k in run["captured_udp"]), run  # localhost range: no multicast
