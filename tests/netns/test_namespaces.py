"""The namespace helper itself: made and fully removed, the veth carries datagrams, link down/up."""

import json
import os
import subprocess
import sys
import time

import pytest
from netns_link import TwoNamespaces, list_namespaces, namespaces_available, remove_leftovers, root_interfaces

PORT = 47911

# Counts the datagrams that reach ADDR:PORT within SECONDS; prints "ready" once bound, then the count.
RECEIVER = """
import json, socket, sys, time
addr, port, seconds = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind((addr, port))
s.settimeout(0.05)
print("ready", flush=True)
got, end = [], time.monotonic() + seconds
while time.monotonic() < end:
    try:
        got.append(s.recv(2048).decode())
    except TimeoutError:
        pass
print(json.dumps(got), flush=True)
"""

# Sends COUNT datagrams "TAG i" to ADDR:PORT, one each 20 ms; a failing send (no route: link down) is
# counted, not fatal.
SENDER = """
import socket, sys, time
addr, port, count, tag = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
failed = 0
for i in range(count):
    try:
        s.sendto(f"{tag} {i}".encode(), (addr, port))
    except OSError:
        failed += 1
    time.sleep(0.02)
print(failed)
"""


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"  # a zombie has ended
    except FileNotFoundError:
        return False


def _gone(pair) -> None:
    names = {pair.a, pair.b}
    assert not names & set(list_namespaces())
    assert not {pair.veth_a, pair.veth_b} & set(root_interfaces())


def send_and_receive(pair, tmp_path, count: int = 10, listen: float = 1.0) -> list:
    """Datagrams sent now from ``a`` to ``b``'s address over the veth that arrived in ``b``.

    Only this call's: a datagram sent while the far end was down can wait in ``a``'s neighbour
    (ARP) queue and arrive once the link is up again, in a later call.
    """
    tag = f"datagram-{time.monotonic_ns()}"
    log = tmp_path / f"receiver-{tag}.log"
    receiver = pair.popen(pair.b, [sys.executable, "-c", RECEIVER, pair.addr_b, PORT, listen], log=log)
    deadline = time.monotonic() + 10
    while not (log.exists() and log.read_text().startswith("ready")):
        assert receiver.poll() is None and time.monotonic() < deadline, log.read_text()
        time.sleep(0.02)
    sent = pair.run(
        pair.a,
        [sys.executable, "-c", SENDER, pair.addr_b, PORT, count, tag],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert sent.returncode == 0, sent.stderr
    assert receiver.wait(30) == 0, log.read_text()
    return [d.split()[1] for d in json.loads(log.read_text().splitlines()[1]) if d.split()[0] == tag]


def test_namespaces_are_made_and_fully_removed():
    with TwoNamespaces() as pair:
        assert {pair.a, pair.b} <= set(list_namespaces())
        assert pair.a != pair.b and all(len(n) <= 15 for n in (pair.veth_a, pair.veth_b))
        assert pair.a.startswith("lsst") and pair.b.startswith("lsst")
        # each namespace has its loopback and its end of the veth, nothing else; the root namespace has neither end
        assert pair.interfaces(pair.a) == sorted(["lo", pair.veth_a])
        assert pair.interfaces(pair.b) == sorted(["lo", pair.veth_b])
        assert not {pair.veth_a, pair.veth_b} & set(root_interfaces())
        addr = pair.run(pair.a, ["ip", "-o", "-4", "addr", "show", "dev", pair.veth_a], capture_output=True, text=True)
        assert f"{pair.addr_a}/30" in addr.stdout
        # no IPv6 inside: the kernel sends nothing on the link by itself
        v6 = pair.run(pair.b, ["cat", "/proc/sys/net/ipv6/conf/all/disable_ipv6"], capture_output=True, text=True)
        assert v6.stdout.strip() in ("1", "")
        sleeper = pair.popen(pair.a, ["sleep", "600"])
    _gone(pair)
    assert sleeper.poll() is not None  # stopped by close()
    pair.close()  # a second close is harmless


def test_namespaces_are_removed_when_the_body_raises():
    with pytest.raises(RuntimeError, match="the body failed"), TwoNamespaces() as pair:
        pair.popen(pair.b, ["sleep", "600"])
        raise RuntimeError("the body failed")
    _gone(pair)
    assert all(p.poll() is not None for p in pair.procs)


def test_a_process_that_left_its_group_is_killed_too(tmp_path):
    pidfile = tmp_path / "escaped.pid"
    with TwoNamespaces() as pair:
        pair.popen(pair.a, ["sh", "-c", f"setsid sleep 600 & echo $! > {pidfile}; wait"])
        deadline = time.monotonic() + 10
        while not (pidfile.exists() and pidfile.read_text().strip()):
            assert time.monotonic() < deadline
            time.sleep(0.02)
        escaped = int(pidfile.read_text())
    _gone(pair)
    assert escaped in pair.strays
    assert not _alive(escaped)


def test_remove_leftovers_deletes_only_namespaces_of_ended_processes():
    ended = subprocess.Popen(["true"])
    ended.wait()
    stale = f"lsst{ended.pid}-1a"  # as a killed run would have left it
    subprocess.run(["ip", "netns", "add", stale], check=True)
    try:
        with TwoNamespaces() as live:
            removed = remove_leftovers()
            assert stale in removed and stale not in list_namespaces()
            assert {live.a, live.b} <= set(list_namespaces())  # this process's own: alive, kept
    finally:
        subprocess.run(["ip", "netns", "del", stale], capture_output=True)
    assert namespaces_available() is None  # root here: the probe works, and leaves nothing
    assert not any(n.startswith(f"lsst{os.getpid()}-0") for n in list_namespaces())


def test_other_address_ranges():
    with TwoNamespaces(net="10.213.9.4/30") as pair:
        assert (pair.addr_a, pair.addr_b) == ("10.213.9.5", "10.213.9.6")
    _gone(pair)
    with pytest.raises(ValueError):
        TwoNamespaces(net="8.8.8.0/30")  # not private: never an address that could exist elsewhere


def test_a_datagram_from_a_to_b_crosses_the_veth_and_is_counted(two_namespaces, tmp_path):
    pair = two_namespaces
    tx0, rx0 = pair.tx_packets(pair.a), pair.rx_packets(pair.b)
    capture = pair.capture(pair.b)
    got = send_and_receive(pair, tmp_path, count=5)
    counted = capture.stop()
    assert got == [str(i) for i in range(5)]
    # the positive control of the counters: five datagrams (and an ARP exchange) went a -> b
    assert pair.tx_packets(pair.a) - tx0 >= 5
    assert pair.rx_packets(pair.b) - rx0 >= 5
    assert counted["in"].get("udp") == 5 and "rtps" not in counted["in"]
    assert counted["udp_ports"] == {f"in udp {pair.addr_b}:{PORT}": 5}


@pytest.mark.parametrize("end", ["a", "b"])
def test_link_down_stops_datagrams_and_link_up_restores_them(two_namespaces, tmp_path, end):
    pair = two_namespaces
    ns = getattr(pair, end)
    assert len(send_and_receive(pair, tmp_path, count=3)) == 3
    pair.link_down(ns)
    assert pair.operstate(pair.a) != "up" and pair.operstate(pair.b) != "up"
    rx0 = pair.rx_packets(pair.b)
    assert send_and_receive(pair, tmp_path, count=10) == []
    assert pair.rx_packets(pair.b) == rx0
    pair.link_up(ns)
    assert pair.operstate(pair.a) == pair.operstate(pair.b) == "up"
    assert len(send_and_receive(pair, tmp_path, count=10)) == 10
