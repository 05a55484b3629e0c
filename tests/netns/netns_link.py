"""Two network namespaces joined by a veth pair, for tests of what DDS sends off loopback.

``TwoNamespaces`` creates namespaces ``a`` and ``b`` (names ``lsst<pid>-<n>a`` / ``...b``) and a veth
pair created directly inside them (neither end is ever in the root namespace), with a /30 of its
own (10.213.7.1/30 in ``a``, .2 in ``b`` by default). Nothing else is in the namespaces but their
``lo``: no route leads out, so whatever a process inside sends reaches only its own loopback or the
other namespace. IPv6 is disabled inside both, so the kernel itself sends nothing on the link (no
router solicitations, no MLD); the veth's packet counters then count only what processes send.

Run as a script, the module is also a small packet counter for one interface (``sniff``), which
``TwoNamespaces.capture`` starts inside a namespace: it tells RTPS (DDS) datagrams from other
traffic (IGMP, ARP), which the bare counters do not.

Needs root (CAP_NET_ADMIN and CAP_SYS_ADMIN) and ``ip`` (iproute2); ``namespaces_available()``
says why not, for skip messages. No pytest import here: the module is usable from a plain script.
"""

from __future__ import annotations

import atexit
import contextlib
import errno
import ipaddress
import itertools
import json
import os
import re
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

PREFIX = "lsst"
IFNAMSIZ = 15  # the kernel's limit on an interface name (16 with the NUL)
_counter = itertools.count(1)
_open: set = set()  # TwoNamespaces not yet closed; closed at exit if a test was interrupted


def _ip(*args: str, ns: str | None = None, check: bool = True, timeout: float = 10) -> subprocess.CompletedProcess:
    cmd = ["ip", "netns", "exec", ns, "ip", *args] if ns else ["ip", *args]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if check and res.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({res.returncode}): {res.stderr.strip()}")
    return res


def list_namespaces() -> list[str]:
    """Names of the network namespaces ``ip netns`` knows (``/run/netns``)."""
    out = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True, timeout=10).stdout
    return [line.split()[0] for line in out.splitlines() if line.strip()]


def root_interfaces() -> list[str]:
    """Interface names of the root (this process's) namespace."""
    out = _ip("-o", "link", "show").stdout
    return [m.group(1).split("@")[0] for m in re.finditer(r"^\d+:\s+(\S+):", out, re.M)]


def _names(pid: int, n: int) -> tuple[str, str]:
    """Namespace (and veth end) names for instance ``n`` of process ``pid``, within IFNAMSIZ."""
    base = f"{PREFIX}{pid}-{n}"
    if len(base) + 1 > IFNAMSIZ:
        base = f"{PREFIX}{pid:x}-{n % 0x1000:x}"
    return base + "a", base + "b"


def _sysctl(ns: str, key: str, value: str) -> None:
    res = subprocess.run(
        ["ip", "netns", "exec", ns, "sysctl", "-q", "-w", f"{key}={value}"], capture_output=True, text=True, timeout=10
    )
    if res.returncode != 0:
        raise RuntimeError(f"sysctl {key}={value} in {ns} failed: {res.stderr.strip()}")


def _ipv6_present(ns: str) -> bool:
    res = subprocess.run(
        ["ip", "netns", "exec", ns, "test", "-d", "/proc/sys/net/ipv6/conf/all"], capture_output=True, timeout=10
    )
    return res.returncode == 0


def _pids_in_namespaces(inodes: dict) -> list[tuple[str, int]]:
    """(name, pid) of the processes whose network namespace is one of ``inodes`` ({name: inode})."""
    by_link = {f"net:[{ino}]": name for name, ino in inodes.items()}
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                link = os.readlink(f"/proc/{entry}/ns/net")
            except OSError:
                continue
            if link in by_link:
                found.append((by_link[link], int(entry)))
    return found


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_leftovers(prefix: str = PREFIX) -> list[str]:
    """Delete namespaces (and root-namespace links) named ``<prefix><pid>-<n>a|b`` whose process is gone.

    Those are left by a run that was killed before it could clean up (SIGKILL, a crash); processes
    still inside them (of that run) are killed first. The namespaces of a live process (another test
    session) and names this module does not make are left alone. Returns what it deleted.
    """
    removed = []
    pattern = re.compile(rf"^{re.escape(prefix)}([0-9a-f]+)-[0-9a-f]+[ab]$")

    def stale(name: str) -> bool:
        m = pattern.match(name)
        if not m:
            return False
        owners = {int(m.group(1), 16)}
        if m.group(1).isdigit():
            owners.add(int(m.group(1)))
        return not any(_pid_alive(p) for p in owners)

    for name in list_namespaces():
        if stale(name):
            pids = subprocess.run(["ip", "netns", "pids", name], capture_output=True, text=True, timeout=10).stdout
            for pid in map(int, pids.split()):
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)
            subprocess.run(["ip", "netns", "del", name], capture_output=True, timeout=10)
            removed.append(name)
    for name in root_interfaces():
        if stale(name):
            _ip("link", "del", name, check=False)
            removed.append(name)
    return removed


def namespaces_available() -> str | None:
    """None when two namespaces and a veth can be made here, else the reason (for a skip message)."""
    if not sys.platform.startswith("linux"):
        return f"network namespaces need Linux (this is {sys.platform})"
    if os.geteuid() != 0:
        return "network namespaces need root (CAP_NET_ADMIN, CAP_SYS_ADMIN); not running as root"
    if shutil.which("ip") is None:
        return "the ip command (iproute2) is not installed"
    probe = _names(os.getpid(), 0)[0]  # instance 0: never one of TwoNamespaces' own
    try:
        res = subprocess.run(["ip", "netns", "add", probe], capture_output=True, text=True, timeout=10)
        if res.returncode != 0:
            return f"cannot create a network namespace: {res.stderr.strip() or res.returncode}"
        res = _ip("link", "add", "lsstp0", "type", "veth", "peer", "name", "lsstp1", ns=probe, check=False)
        if res.returncode != 0:
            return f"cannot create a veth pair: {res.stderr.strip() or res.returncode}"
    except (OSError, subprocess.SubprocessError) as e:
        return f"cannot create a network namespace: {e}"
    finally:
        subprocess.run(["ip", "netns", "del", probe], capture_output=True, timeout=10)
    return None


class Capture:
    """A packet counter running on one interface inside a namespace; ``stop()`` returns its counts."""

    def __init__(self, proc: subprocess.Popen, out: Path, log: Path):
        self.proc, self.out, self.log = proc, out, log

    def stop(self, timeout: float = 5) -> dict:
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, signal.SIGINT)
        try:
            self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait()
            raise AssertionError("the packet counter did not stop on SIGINT") from None
        if self.proc.returncode != 0 or not self.out.is_file():
            raise AssertionError(f"the packet counter failed (exit {self.proc.returncode}): {self.log.read_text()}")
        return json.loads(self.out.read_text())


class TwoNamespaces:
    """Namespaces ``a`` and ``b`` joined by a veth pair (``veth_a`` in ``a``, ``veth_b`` in ``b``).

    A context manager; ``close()`` (also at exit) stops every process started through it and deletes
    both namespaces, which deletes the veth, and then checks that nothing of them is left.
    """

    def __init__(self, net: str = "10.213.7.0/30", workdir: str | Path | None = None):
        network = ipaddress.ip_network(net)
        hosts = list(network.hosts())
        if network.version != 4 or len(hosts) < 2 or not network.is_private:
            raise ValueError(f"need a private IPv4 network with two host addresses, not {net}")
        self.prefixlen = network.prefixlen
        self.addr_a, self.addr_b = str(hosts[0]), str(hosts[1])
        self.a, self.b = _names(os.getpid(), next(_counter))
        self.veth_a, self.veth_b = self.a, self.b  # one end per namespace: the names cannot clash
        self.workdir = Path(workdir) if workdir else None  # the captures' files (default: a temporary dir)
        self._tmp: Path | None = None
        self.procs: list[subprocess.Popen] = []
        self.strays: list[int] = []  # processes found inside after their groups were stopped (and killed)
        self._closed = False
        self._created: list[str] = []
        _open.add(self)
        try:
            self._create()
        except BaseException:
            self.close()
            raise

    # -- set-up and tear-down ------------------------------------------------------------------

    def _create(self) -> None:
        for ns in (self.a, self.b):
            subprocess.run(["ip", "netns", "add", ns], check=True, capture_output=True, timeout=10)
            self._created.append(ns)
            if _ipv6_present(ns):
                # before any interface is up (the veth is created below and inherits "default")
                for scope in ("all", "default", "lo"):
                    _sysctl(ns, f"net.ipv6.conf.{scope}.disable_ipv6", "1")
        # created straight inside the two namespaces: never an interface of the root namespace
        _ip("link", "add", self.veth_a, "netns", self.a, "type", "veth", "peer", "name", self.veth_b, "netns", self.b)
        for ns, veth, addr in ((self.a, self.veth_a, self.addr_a), (self.b, self.veth_b, self.addr_b)):
            if _ipv6_present(ns):
                _sysctl(ns, f"net.ipv6.conf.{veth}.disable_ipv6", "1")
            _ip("addr", "add", f"{addr}/{self.prefixlen}", "dev", veth, ns=ns)
            _ip("link", "set", "lo", "up", ns=ns)
            _ip("link", "set", veth, "up", ns=ns)
        self._wait_oper(True)

    def close(self) -> None:
        """Stop the processes, delete the namespaces, check that none of it is left. Idempotent."""
        if self._closed:
            return
        self._closed = True
        _open.discard(self)
        errors = []
        try:
            self.stop_all()
        except Exception as e:  # still delete the namespaces
            errors.append(f"stopping processes: {e}")
        inodes = {}
        for ns in self._created:
            with contextlib.suppress(OSError):
                inodes[ns] = os.stat(f"/run/netns/{ns}").st_ino
            res = subprocess.run(["ip", "netns", "del", ns], capture_output=True, text=True, timeout=10)
            if res.returncode != 0 and ns in list_namespaces():
                errors.append(f"ip netns del {ns}: {res.stderr.strip()}")
        # a namespace (and the veth in it) goes with its last reference: its name (deleted above) and
        # its processes (none left: stop_all); nothing may still hold it, nor may its names be anywhere
        deadline = time.monotonic() + 5
        while True:
            left = [n for n in list_namespaces() if n in (self.a, self.b)]
            left += [f"interface {i}" for i in root_interfaces() if i in (self.veth_a, self.veth_b)]
            left += [f"pid {pid} in {ns}" for ns, pid in _pids_in_namespaces(inodes)]
            if not left or time.monotonic() > deadline:
                break
            time.sleep(0.05)
        if left:
            errors.append(f"left behind: {left}")
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
        if errors:
            raise RuntimeError("; ".join(errors))

    def __enter__(self) -> TwoNamespaces:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- processes -----------------------------------------------------------------------------

    def _check_ns(self, ns: str) -> str:
        if ns not in (self.a, self.b):
            raise ValueError(f"{ns!r} is not one of this pair's namespaces ({self.a}, {self.b})")
        if self._closed:
            raise RuntimeError("the namespaces are closed")
        return ns

    def popen(self, ns: str, argv: list, env: dict | None = None, log: str | Path | None = None) -> subprocess.Popen:
        """Start ``argv`` inside namespace ``ns``, in a process group of its own; output to ``log``."""
        cmd = ["ip", "netns", "exec", self._check_ns(ns), *map(str, argv)]
        out = open(log, "wb") if log is not None else subprocess.DEVNULL
        try:
            proc = subprocess.Popen(cmd, env=env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
        finally:
            if log is not None:
                out.close()  # the child has its own copy
        self.procs.append(proc)
        return proc

    def run(self, ns: str, argv: list, **kwargs) -> subprocess.CompletedProcess:
        """``subprocess.run(argv, **kwargs)`` inside namespace ``ns``."""
        return subprocess.run(["ip", "netns", "exec", self._check_ns(ns), *map(str, argv)], **kwargs)

    def stop_all(self, timeout: float = 5) -> None:
        """SIGINT to every process group started here, SIGKILL to those still running after ``timeout``;
        then SIGKILL to any process still inside the namespaces (one that left its group)."""
        for p in self.procs:
            if p.poll() is None:  # not reaped: its pid, the group's id, cannot have been reused
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGINT)
        end = time.monotonic() + timeout
        for p in self.procs:
            try:
                p.wait(max(0.1, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGKILL)
                p.wait()
        self.strays += self._kill_inside()

    def _pids_inside(self) -> list[int]:
        pids = []
        for ns in self._created:
            res = subprocess.run(["ip", "netns", "pids", ns], capture_output=True, text=True, timeout=10)
            pids += [int(x) for x in res.stdout.split()]
        return pids

    def _kill_inside(self, grace: float = 2, timeout: float = 5) -> list[int]:
        """Stop every process still in the namespaces (all are this pair's): SIGINT, after ``grace``
        SIGKILL; wait until they are gone. Returns their pids."""
        pids = self._pids_inside()
        for sig, wait in ((signal.SIGINT, grace), (signal.SIGKILL, timeout)):
            for pid in self._pids_inside():
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, sig)
            deadline = time.monotonic() + wait
            while self._pids_inside() and time.monotonic() < deadline:
                time.sleep(0.02)
        return pids

    # -- the link ------------------------------------------------------------------------------

    def _veth(self, ns: str) -> str:
        return self.veth_a if self._check_ns(ns) == self.a else self.veth_b

    def _read(self, ns: str, path: str) -> str:
        res = self.run(ns, ["cat", path], capture_output=True, text=True, timeout=10)
        if res.returncode != 0:
            raise RuntimeError(f"cat {path} in {ns}: {res.stderr.strip()}")
        return res.stdout.strip()

    def operstate(self, ns: str, ifname: str | None = None) -> str:
        return self._read(ns, f"/sys/class/net/{ifname or self._veth(ns)}/operstate")

    def _wait_oper(self, up: bool, timeout: float = 10) -> None:
        """Until both ends are operationally up (or both not): the kernel's link watch lags by up to 1 s."""
        deadline = time.monotonic() + timeout
        while True:
            states = {ns: self.operstate(ns) for ns in (self.a, self.b)}
            if all((s == "up") == up for s in states.values()):
                return
            if time.monotonic() > deadline:
                raise RuntimeError(f"veth not {'up' if up else 'down'} after {timeout} s: {states}")
            time.sleep(0.02)

    def link_down(self, ns: str, timeout: float = 10) -> None:
        """Take ``ns``'s veth end down; returns when neither end is operationally up (no carrier)."""
        _ip("link", "set", self._veth(ns), "down", ns=ns)
        self._wait_oper(False, timeout)

    def link_up(self, ns: str, timeout: float = 10) -> None:
        """Bring ``ns``'s veth end up again; returns when both ends are operationally up."""
        _ip("link", "set", self._veth(ns), "up", ns=ns)
        self._wait_oper(True, timeout)

    def interfaces(self, ns: str) -> list[str]:
        """The interfaces of namespace ``ns`` (``lo`` and its veth end), from ``/sys/class/net`` inside it."""
        res = self.run(ns, ["ls", "/sys/class/net"], capture_output=True, text=True, timeout=10)
        if res.returncode != 0:
            raise RuntimeError(f"ls /sys/class/net in {ns}: {res.stderr.strip()}")
        return sorted(res.stdout.split())

    def _stat(self, ns: str, ifname: str, what: str) -> int:
        return int(self._read(ns, f"/sys/class/net/{ifname}/statistics/{what}"))

    def tx_packets(self, ns: str, ifname: str | None = None) -> int:
        return self._stat(ns, ifname or self._veth(ns), "tx_packets")

    def rx_packets(self, ns: str, ifname: str | None = None) -> int:
        return self._stat(ns, ifname or self._veth(ns), "rx_packets")

    def counters(self, ns: str) -> dict:
        """``{ifname: (tx_packets, rx_packets)}`` of every interface of ``ns``."""
        return {i: (self.tx_packets(ns, i), self.rx_packets(ns, i)) for i in self.interfaces(ns)}

    def capture(
        self, ns: str, ifname: str | None = None, out: str | Path | None = None, timeout: float = 10
    ) -> Capture:
        """Start counting the packets on ``ifname`` (default: the veth end) of ``ns``; returns when it counts."""
        ifname = ifname or self._veth(ns)
        if self.workdir is None and self._tmp is None:
            self._tmp = Path(tempfile.mkdtemp(prefix="lsst-capture-"))  # removed by close()
        base = self.workdir or self._tmp
        out = Path(out) if out else base / f"capture-{ns}-{ifname}-{len(self.procs)}.json"
        ready = out.with_suffix(".ready")
        for f in (out, ready):
            f.unlink(missing_ok=True)
        log = out.with_suffix(".log")
        proc = self.popen(ns, [sys.executable, str(Path(__file__).resolve()), "sniff", ifname, str(out)], log=log)
        deadline = time.monotonic() + timeout
        while not ready.exists():
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"the packet counter on {ns}/{ifname} did not start: {log.read_text()}")
            time.sleep(0.02)
        return Capture(proc, out, log)


@atexit.register
def _close_all() -> None:
    for pair in list(_open):
        with contextlib.suppress(Exception):
            pair.close()


# -- the packet counter (python netns_link.py sniff IFNAME OUT.json) ---------------------------------

ETH_P_ALL = 0x0003
PACKET_OUTGOING = 4


def classify(frame: bytes) -> str:
    """``rtps`` for a UDP datagram carrying RTPS (DDS), else ``udp``, ``ip-fragment``, ``igmp``, ``arp``..."""
    if len(frame) < 14:
        return "short"
    ethertype = struct.unpack("!H", frame[12:14])[0]
    if ethertype == 0x0806:
        return "arp"
    if ethertype == 0x86DD:
        return "ipv6"
    if ethertype != 0x0800:
        return f"ethertype-{ethertype:04x}"
    ihl = (frame[14] & 0x0F) * 4
    proto = frame[14 + 9]
    if struct.unpack("!H", frame[20:22])[0] & 0x1FFF:  # a fragment offset: the rest of a datagram
        return "ip-fragment"
    if proto == 2:
        return "igmp"
    if proto == 1:
        return "icmp"
    if proto != 17:
        return f"ip-proto-{proto}"
    payload = frame[14 + ihl + 8 :]
    return "rtps" if payload[:4] == b"RTPS" else "udp"


def sniff(ifname: str, out: str) -> int:
    """Count the frames on ``ifname`` by direction and kind until SIGINT/SIGTERM; write them to ``out``."""
    sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL))
    sock.bind((ifname, 0))
    sock.settimeout(0.2)
    counts: dict = {"out": {}, "in": {}, "udp_ports": {}}
    stop = threading.Event()
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda *_: stop.set())
    Path(out).with_suffix(".ready").write_text("")
    while not stop.is_set():
        try:
            frame, addr = sock.recvfrom(65535)
        except (TimeoutError, InterruptedError):
            continue
        except OSError as e:
            if e.errno != errno.ENETDOWN:  # the link was taken down (link_down): count on when it is up
                raise
            stop.wait(0.05)
            continue
        direction = "out" if addr[2] == PACKET_OUTGOING else "in"
        kind = classify(frame)
        counts[direction][kind] = counts[direction].get(kind, 0) + 1
        if kind in ("rtps", "udp"):
            ihl = (frame[14] & 0x0F) * 4
            dport = struct.unpack("!H", frame[14 + ihl + 2 : 14 + ihl + 4])[0]
            dst = socket.inet_ntoa(frame[30:34])
            key = f"{direction} {kind} {dst}:{dport}"
            counts["udp_ports"][key] = counts["udp_ports"].get(key, 0) + 1
    Path(out).write_text(json.dumps(counts))
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "sniff":
        sys.exit(sniff(sys.argv[2], sys.argv[3]))
    sys.exit(f"usage: {sys.argv[0]} sniff IFNAME OUT.json")
