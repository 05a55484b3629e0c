#!/usr/bin/env python3
"""What creating k ROS 2 nodes in one process costs, and how many endpoints each has (issue 23 item 2).

Usage::

    .venv/bin/python tools/measure_node_creation.py [--k 100 300] [--modes bare,noparam,controller]
        [--plan-n N] [--domain 156] [--json FILE]
    .venv/bin/python tools/measure_node_creation.py --states [--n 100 300 1000]
    .venv/bin/python tools/measure_node_creation.py --run-dir DIR [DIR ...]

For each k and mode, in a fresh process (so one mode's nodes do not slow the next), it creates
k nodes one after the other in one rclpy context, as a controller host does, and reports:

- the wall time to create all k, per node on average, and per node over the first and the last
  tenth (a per-node cost that grows with the nodes already there shows there);
- the endpoints of one node as the graph lists them (publishers, subscriptions, service servers
  and clients, by the node's name) and the DDS endpoints they make (a service is a request
  reader and a reply writer, a client the reverse), and the ones of all k together;
- the time of the graph queries the assembly manager makes per controller and per tick
  (``count_publishers``, ``get_subscriptions_info_by_topic``,
  ``get_subscriber_names_and_types_by_node``) with the k nodes on the graph;
- the time to destroy the k nodes.

Modes: ``bare`` (``rclpy.node.Node``, the default parameter services), ``noparam``
(``Node(..., start_parameter_services=False)``), ``controller`` (the real
``controller_nodes.controller_node.ControllerNode``, created as ``controller_nodes.host``
creates it: a resolved plan of ``--plan-n`` truss_bay13 all attached at t = 0, controllers on,
pd_consensus; parameters substructure, plan_file, plan_hash; a run key); ``controller+cache``:
the same with the plan read once per process (what a host that parses it once for all its
controllers would pay), ``controller+noparam`` without parameter services, and
``controller+cache+noparam`` both, ``controller+hosted`` (or ``controller+cache+hosted``) created
with ``host=`` a :class:`controller_nodes.host.ControllerHost`, as the host creates them now (the host's
``/parameter_events`` and ``/rosout`` writers, no type-description service, no state reader of its
own). In the controller modes
the time inside the node's constructor is split, by wrapping the functions it calls from the
outside (no node file is changed), into: rclpy's Node.__init__, declare_parameters, reading the
plan (node_plan), create_law, services, publishers, subscriptions, timers and the rest.

It also times ``read_resolved_plan`` of plans of 50, 100, 300 and 1000 substructures (what
every controller node does once). DDS stays on loopback (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST)
in domain ``--domain``.

``--states`` (no DDS): what the assembly states cost at N substructures: the manager's start-up
publishes one per initial append (N states of 1..N substructures, each built and signed), and
every controller node verifies the MAC of each state it gets (the work per host: N/2 controllers
times one verification and neighbour table).

``--run-dir DIR``: the start-up of an ``lss run`` from DIR/launch.log, DIR/controllers/*.log and
DIR/summary.json, in seconds from lss run's own start (``summary.json``: step0_wall_time -
startup_s): the first node's log line, the plant ready, the plant's step 0 (what the summary calls
start-up), each host serving, its first and last controller node created (and ms per node over the
first and the last tenth), the load requests sent again, and the step-0 acknowledgement (the
manager's "the run's readers read ..." line: the loop runs from there).
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _plan(n: int):
    """A resolved plan of n truss_bay13 at t = 0, closed loop (pd_consensus), W = 2 N on the newest tip, 1 s."""
    from lss_core.plan import parse_plan

    body = {
        "plan": {
            "name": f"km{n}",
            "t_end": 1.0,
            "stages": [{"type": "truss_bay13", "start": 0.0}] * n,
            "loads": [{"target": "newest", "frame": "tip", "force": 2.0, "start": 0.0}],
            "controller": {"enabled": True, "law": "pd_consensus"},
        }
    }
    return parse_plan(body, f"km{n}")


def plan_read_times(ns=(50, 100, 300, 1000), repeat: int = 3) -> list[dict]:
    """Seconds of one read_resolved_plan (read, sha256, YAML, validation) of an n-substructure plan, best of repeat."""
    from lss_core.resolved_plan import read_resolved_plan, write_resolved_plan

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in ns:
            resolved = write_resolved_plan(_plan(n), Path(tmp) / str(n))
            best = float("inf")
            for _ in range(repeat):
                t0 = time.perf_counter()
                read_resolved_plan(resolved.path, resolved.sha256)
                best = min(best, time.perf_counter() - t0)
            rows.append({"n": n, "bytes": len(resolved.data), "read_s": best})
    return rows


class _Phases:
    """Wall time spent inside wrapped callables, by phase name (nested calls count in the outer one only)."""

    def __init__(self) -> None:
        self.t: dict[str, float] = {}
        self.depth = 0

    def wrap(self, owner, attr: str, phase: str) -> None:
        fn = getattr(owner, attr)

        def wrapped(*a, **kw):
            if self.depth:
                return fn(*a, **kw)
            self.depth += 1
            t0 = time.perf_counter()
            try:
                return fn(*a, **kw)
            finally:
                self.t[phase] = self.t.get(phase, 0.0) + time.perf_counter() - t0
                self.depth -= 1

        setattr(owner, attr, wrapped)


def _endpoints(node, name: str, ns: str) -> dict:
    pubs = node.get_publisher_names_and_types_by_node(name, ns)
    subs = node.get_subscriber_names_and_types_by_node(name, ns)
    srvs = node.get_service_names_and_types_by_node(name, ns)
    clis = node.get_client_names_and_types_by_node(name, ns)
    return {
        "publishers": len(pubs),
        "subscriptions": len(subs),
        "services": len(srvs),
        "clients": len(clis),
        "dds_endpoints": len(pubs) + len(subs) + 2 * (len(srvs) + len(clis)),
        "service_names": sorted(s for s, _ in srvs),
        "topic_names": sorted({t for t, _ in pubs} | {t for t, _ in subs}),
    }


def _time_call(fn, number: int = 20) -> float:
    t0 = time.perf_counter()
    for _ in range(number):
        fn()
    return (time.perf_counter() - t0) / number


def measure(k: int, mode: str, plan_n: int) -> dict:
    """Create k nodes of ``mode`` in this process; see the module docstring for what is returned."""
    import rclpy
    from rclpy.node import Node

    rclpy.init()
    ns = "/lss"
    phases = _Phases()
    make = None
    tmp = tempfile.TemporaryDirectory()
    if mode == "bare":

        def make(i):
            return Node(f"probe_{i}", namespace=ns)

    elif mode == "noparam":

        def make(i):
            return Node(f"probe_{i}", namespace=ns, start_parameter_services=False)

    elif mode.startswith("controller"):
        import rclpy.node as rn
        from rclpy.parameter import Parameter

        import controller_nodes.controller_node as cn
        from lss_core.auth import KEY_FILE_ENV, RunKey
        from lss_core.resolved_plan import write_resolved_plan

        os.environ[KEY_FILE_ENV] = str(RunKey.generate().write(Path(tmp.name) / "run.key"))
        resolved = write_resolved_plan(_plan(plan_n), tmp.name)
        phases.wrap(rn.Node, "__init__", "rclpy Node.__init__")
        for attr, phase in (
            ("create_service", "services"),
            ("create_publisher", "publishers"),
            ("create_subscription", "subscriptions"),
            ("create_timer", "timers"),
        ):
            phases.wrap(rn.Node, attr, phase)
        variants = set(mode.split("+")[1:])
        if variants - {"cache", "noparam", "hosted"}:
            raise SystemExit(
                f"--modes: unknown variant in {mode!r} (controller+cache, controller+noparam, controller+hosted)"
            )
        if "cache" in variants:  # what a host that reads the plan once would pay: node_plan memoized
            memo: dict = {}
            plain = cn.node_plan

            def cached(node, values):
                key = (values["plan_file"], values["plan_hash"], values.get("plan_text"))
                if key not in memo:
                    memo[key] = plain(node, values)
                return memo[key]

            cn.node_plan = cached
        extra = {"start_parameter_services": False} if "noparam" in variants else {}
        if "hosted" in variants:  # as a controller host creates them: host= shares its writers (issue 23 item 2)
            from controller_nodes.host import ControllerHost

            extra["host"] = ControllerHost(node_name="controller_host_probe", namespace=ns)
        phases.wrap(cn, "declare_parameters", "declare_parameters")
        phases.wrap(cn, "node_plan", "read the plan (node_plan)")
        phases.wrap(cn, "create_law", "create_law")

        def make(i):
            params = [
                Parameter("substructure", value=i),
                Parameter("plan_file", value=str(resolved.path)),
                Parameter("plan_hash", value=resolved.sha256),
            ]
            return cn.ControllerNode(
                f"controller_{i}",
                subscribe_measurements=False,
                namespace=ns,
                parameter_overrides=params,
                use_global_arguments=False,
                **extra,
            )

    else:
        raise SystemExit(f"--modes: unknown mode {mode!r} (bare, noparam, controller[+cache][+noparam])")
    per = []
    nodes = []
    t_all = time.perf_counter()
    for i in range(1, k + 1):
        t0 = time.perf_counter()
        nodes.append(make(i))
        per.append(time.perf_counter() - t0)
    total = time.perf_counter() - t_all
    tenth = max(1, k // 10)
    inside = sum(per)
    out = {
        "k": k,
        "mode": mode,
        "plan_n": plan_n if mode.startswith("controller") else None,
        "create_s": total,
        "per_node_ms": 1e3 * total / k,
        "first_tenth_ms": 1e3 * sum(per[:tenth]) / tenth,
        "last_tenth_ms": 1e3 * sum(per[-tenth:]) / tenth,
    }
    if mode.startswith("controller"):
        out["phases_ms_per_node"] = {p: 1e3 * t / k for p, t in sorted(phases.t.items(), key=lambda x: -x[1])}
        out["phases_ms_per_node"]["rest of the constructor"] = 1e3 * (inside - sum(phases.t.values())) / k
    # Let the graph cache settle (own entities arrive through the participant's discovery info).
    probe = nodes[0]
    deadline = time.monotonic() + 10.0
    name0 = probe.get_name()
    ep = {}
    while time.monotonic() < deadline:
        try:
            ep = _endpoints(probe, name0, ns)
        except Exception:
            ep = {}
        names = probe.get_node_names_and_namespaces()
        if ep and len([n for n, s in names if s == ns]) >= k:
            break
        time.sleep(0.2)
    out["endpoints_per_node"] = ep
    last = nodes[-1]
    ep_last = _endpoints(probe, last.get_name(), ns)
    out["endpoints_last_node"] = {key: v for key, v in ep_last.items() if not key.endswith("_names")}
    topic = "/lss/substructure_1/control" if mode.startswith("controller") else "/rosout"
    out["graph_query_us"] = {
        "count_publishers": 1e6 * _time_call(lambda: probe.count_publishers(topic)),
        "get_subscriptions_info_by_topic": 1e6 * _time_call(lambda: probe.get_subscriptions_info_by_topic(topic)),
        "get_subscriber_names_and_types_by_node": 1e6
        * _time_call(lambda: probe.get_subscriber_names_and_types_by_node(last.get_name(), ns)),
        "get_node_names_and_namespaces": 1e6 * _time_call(probe.get_node_names_and_namespaces),
    }
    t0 = time.perf_counter()
    for node in nodes:
        node.destroy_node()
    out["destroy_s"] = time.perf_counter() - t0
    rclpy.shutdown()
    tmp.cleanup()
    return out


def state_costs(ns=(100, 300, 1000)) -> list[dict]:
    """Seconds of the assembly states at each n: the manager's n states of 1..n (built, signed) and one
    controller's verification + neighbour table + StepSynchroniser.on_state of the state of n."""
    from lss_msgs.msg import AssemblyState, SubstructureInfo

    from lss_core.auth import KEY_FILE_ENV, RunKey
    from lss_core.lockstep.controller_sync import StepSynchroniser

    tmp = tempfile.TemporaryDirectory()
    os.environ[KEY_FILE_ENV] = str(RunKey.generate().write(Path(tmp.name) / "run.key"))
    from lss_ros import message_auth

    signer = message_auth.node_signer()

    def state(n):  # as AssemblyManagerNode._state_msg builds it
        msg = AssemblyState(stage=n, plan=f"km{n}", plan_hash="0" * 64)
        for i in range(1, n + 1):
            info = SubstructureInfo(index=i, type_name="truss_bay13", x_offset=19.5 * (i - 1), attached_at=0.0)
            info.neighbours = [j for j in (i - 1, i + 1) if 1 <= j <= n]
            msg.substructures.append(info)
        return msg

    rows = []
    for n in ns:
        t0 = time.perf_counter()
        for i in range(1, n + 1):
            message_auth.sign(signer, state(i))
        manager = time.perf_counter() - t0
        msg = message_auth.sign(signer, state(n))
        t0 = time.perf_counter()
        assert message_auth.authentic(signer, msg)
        subs = {int(x.index): [int(j) for j in x.neighbours] for x in msg.substructures}
        StepSynchroniser(max(1, n // 2), n).on_state(n, subs)
        one = time.perf_counter() - t0
        rows.append({"n": n, "manager_states_s": manager, "controller_state_s": one, "host_state_s": one * (n // 2)})
    tmp.cleanup()
    return rows


def run_dir_phases(d: Path) -> dict:
    """The start-up phases of the lss run in ``d`` (see the module docstring), s from lss run's start."""
    import re

    ts = re.compile(r"\[(\d{10}\.\d+)\]")

    def stamps(lines, pattern):
        rx = re.compile(pattern)
        out = []
        for ln in lines:
            m, t = rx.search(ln), ts.search(ln)
            if m and t:
                out.append((float(t.group(1)), m))
        return out

    log = (d / "launch.log").read_text(errors="replace").splitlines()
    s = json.loads((d / "summary.json").read_text())
    t0 = s["step0_wall_time"] - s["startup_s"]
    r: dict = {"dir": str(d), "N": None}
    plan = stamps(log, r"plan \S+ \(sha256 .*\): (\d+) substructures")
    if plan:
        r["N"] = int(plan[0][1].group(1))
    r["first_node_log_s"] = min(float(ts.search(ln).group(1)) for ln in log if ts.search(ln)) - t0
    ready = stamps(log, r"plant ready")
    r["plant_ready_s"] = ready[0][0] - t0 if ready else None
    r["plant_step0_s"] = s["startup_s"]
    retries = stamps(log, r"no answer to the load of controller (\d+)")  # one line per resend (older runs)
    totals = stamps(log, r"(\d+) loads sent again in all")  # one line per 5 s with the running total
    r["loads_sent_again"] = len(retries) + (int(totals[-1][1].group(1)) if totals else 0)
    ack = stamps(log, r"step 0: the run's readers read .*\(acknowledged after ([0-9.]+) s\)")
    r["step0_acknowledged_s"] = ack[0][0] - t0 if ack else None
    r["step0_ack_held_s"] = float(ack[0][1].group(1)) if ack else None
    end = stamps(log, r"end of run at step \d+.*; ([0-9.]+) steps/s after start-up")
    r["steps_per_s"] = float(end[0][1].group(1)) if end else None
    r["hosts"] = {}
    for f in sorted((d / "controllers").glob("controller_host_*.log")):
        hl = f.read_text(errors="replace").splitlines()
        serves = stamps(hl, r"\]: controller host \S+ serves")
        made = [t for t, _ in stamps(hl, r"\]: loaded /\S+ \(id \d+\)")]  # a line per node (older runs)
        for t, m in stamps(hl, r"\]: loaded (\d+) controller node\(s\) in "):  # a line per creation slice
            made += [t] * int(m.group(1))
        made.sort()
        gaps = [b - a for a, b in itertools.pairwise(made)]
        tenth = max(1, len(gaps) // 10)
        r["hosts"][f.stem] = {
            "serves_s": serves[0][0] - t0 if serves else None,
            "nodes": len(made),
            "first_node_s": made[0] - t0 if made else None,
            "last_node_s": made[-1] - t0 if made else None,
            "ms_per_node": 1e3 * (made[-1] - made[0]) / (len(made) - 1) if len(made) > 1 else None,
            "first_tenth_ms": 1e3 * sum(gaps[:tenth]) / tenth if gaps else None,
            "last_tenth_ms": 1e3 * sum(gaps[-tenth:]) / tenth if gaps else None,
        }
    return r


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--k", type=int, nargs="+", default=[100, 300], help="nodes per process")
    parser.add_argument("--modes", default="bare,noparam,controller", help="comma-separated: bare, noparam, controller")
    parser.add_argument("--plan-n", type=int, default=0, help="controller mode: substructures of the plan (0 = k)")
    parser.add_argument("--domain", type=int, default=156, help="ROS_DOMAIN_ID of the measurement")
    parser.add_argument("--json", help="also write the results to this file")
    parser.add_argument("--states", action="store_true", help="time the assembly states instead (no DDS)")
    parser.add_argument("--n", type=int, nargs="+", default=[100, 300, 1000], help="--states: substructures")
    parser.add_argument("--run-dir", nargs="+", type=Path, help="print the start-up phases of these lss run dirs")
    parser.add_argument("--one", nargs=3, metavar=("K", "MODE", "PLAN_N"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ["ROS_DOMAIN_ID"] = str(args.domain)
    if args.run_dir:
        for d in args.run_dir:
            print(json.dumps(run_dir_phases(d), indent=1))
        return 0
    if args.states:
        for r in state_costs(tuple(args.n)):
            print(
                f"N = {r['n']:>5}: manager's {r['n']} states of 1..N built and signed {r['manager_states_s']:6.2f} s; "
                f"one controller's state of N (MAC, neighbours, on_state) {1e3 * r['controller_state_s']:6.2f} ms, "
                f"x N/2 controllers of a host {r['host_state_s']:6.2f} s"
            )
        return 0
    if args.one:
        k, mode, plan_n = int(args.one[0]), args.one[1], int(args.one[2])
        print(json.dumps(measure(k, mode, plan_n)))
        return 0
    results = {"plan_read": plan_read_times(), "nodes": []}
    print("read_resolved_plan (every controller node reads the plan once):")
    for r in results["plan_read"]:
        print(f"  n = {r['n']:>5}: {r['bytes']:>7} bytes, {1e3 * r['read_s']:8.1f} ms")
    for k in args.k:
        for mode in args.modes.split(","):
            cmd = [sys.executable, __file__, "--domain", str(args.domain), "--one", str(k), mode, str(args.plan_n or k)]
            proc = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO)
            lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
            if proc.returncode or not lines:
                print(f"k = {k} {mode}: failed (exit {proc.returncode}): {proc.stderr.strip()[-500:]}", file=sys.stderr)
                continue
            r = json.loads(lines[-1])
            results["nodes"].append(r)
            ep = r["endpoints_per_node"]
            print(
                f"k = {k:>4} {mode:<10} create {r['create_s']:7.2f} s = {r['per_node_ms']:6.1f} ms/node "
                f"(first tenth {r['first_tenth_ms']:6.1f}, last tenth {r['last_tenth_ms']:6.1f}); destroy "
                f"{r['destroy_s']:5.2f} s; per node: {ep.get('publishers')} pub, {ep.get('subscriptions')} sub, "
                f"{ep.get('services')} srv, {ep.get('clients')} cli = {ep.get('dds_endpoints')} DDS endpoints"
            )
            for p, ms in r.get("phases_ms_per_node", {}).items():
                print(f"      {p:<28} {ms:7.2f} ms/node")
            print(
                "      graph queries with these nodes up: "
                + ", ".join(f"{q} {us:.0f} us" for q, us in r["graph_query_us"].items())
            )
            if ep.get("service_names"):
                print(f"      services of one node: {', '.join(ep['service_names'])}")
                print(f"      topics of one node: {', '.join(ep['topic_names'])}")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
