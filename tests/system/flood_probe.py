"""Where a flood of forged assembly states slows a run (issue 21 item 2): a measurement, not a test.

    python tests/system/flood_probe.py [--deploy process|hosts:2|composed] [--pace 6000] [--workers 2]
        [--from-step 100] [--seconds 6] [--out /tmp/flood_probe] [--twin] [--domain 19] [--bag] [--kind state|step]

It runs ``lss run`` of the GROW5 plan of ``test_forged_channels`` (a new stage every 0.5 s) on ``--domain``
(discovery on localhost only), starts ``--workers`` forgers (``forger.py --kind``: forged assembly states, or
plant steps with ``--kind step``; each paced at ``--pace``
msg/s) that flood from step ``--from-step`` for ``--seconds``, and prints

- the plant's steps per second before, during and after the flood, and the steps that took over 20 ms
  (step number, wall ms), as a reader of ``/lss/plant/step`` in this process saw them;
- per step, when the last controller's command came after the step (the controllers' share) and when the
  next step came after that command (the plant's and the manager's share), before and during the flood;
- each process's and thread's CPU (cores, from /proc/PID/task/*/stat) over 2.5 s of the flood;
- with ``--bag``: the run records its bag with the controllers' streams (``tools/bag_vs_simulate.py
  OUT/run`` then compares it with ``lss simulate``);
- with ``--twin``: a reader process that reads the assembly state in the participant it reads the plant
  steps with (as a controller does), the delay of each step against this process's unflooded reader, and
  when the manager's real states reached it.

Run it alone (under ``flock /tmp/lss-heavy.lock`` where several share the machine): its numbers are CPU-bound.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

from forged_plans import GROW5  # the plan of test_forged_channels' state cases

FORGER = Path(__file__).with_name("forger.py")
#: Process names by what their command line holds (for the CPU table).
NAMES = (
    *(f"controller_{i}" for i in range(1, 6)),
    "controller_host_1",
    "controller_host_2",
    "plant",
    "assembly_manager",
    "run_monitor",
    "forger",
    "flood_probe.py twin",
    "container",
    "launch",
)


def _spin_in_thread(ctx, executor) -> None:
    """Spin ``executor`` in a daemon thread (EventsExecutor.spin() in a thread held the GIL: bounded spins)."""
    from rclpy.task import Future

    never = Future()

    def spin():
        while ctx.ok():
            try:
                executor.spin_until_future_complete(never, timeout_sec=0.05)
            except Exception:
                break

    threading.Thread(target=spin, daemon=True).start()


def _node(name: str, domain: int):
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    return ctx, rclpy.create_node(name, context=ctx)


def twin(domain: int, out: str, seconds: float) -> int:
    """A controller-like reader: plant steps and assembly states in one participant; writes when each
    step and each of the run's real states (by its plan name) came."""
    from lss_msgs.msg import AssemblyState, PlantStep
    from rclpy.experimental import EventsExecutor
    from rclpy.task import Future

    from lss_ros import ros_graph, wire

    qos = ros_graph.qos_profiles()
    ctx, node = _node("flood_probe_twin", domain)
    steps, real, taken = {}, [], [0]

    def on_step(data: bytes) -> None:
        steps.setdefault(wire.decode_plant_step(data).step, time.monotonic())

    subscription = []

    def on_state(data: bytes) -> None:  # as AuthenticReader: take every waiting sample
        batch = [data]
        with subscription[0].handle:
            while len(batch) < 1000:
                got = subscription[0].handle.take_message(AssemblyState, True)
                if got is None:
                    break
                batch.append(got[0])
        taken[0] += len(batch)
        real.extend(time.monotonic() for d in batch if b"grow5forged" in d)

    node.create_subscription(PlantStep, ros_graph.PLANT_STEP_TOPIC, on_step, qos["plant_step_reader"], raw=True)
    subscription.append(
        node.create_subscription(
            AssemblyState, ros_graph.ASSEMBLY_STATE_TOPIC, on_state, qos["assembly_state_reader"], raw=True
        )
    )
    executor = EventsExecutor(context=ctx)
    executor.add_node(node)
    never, end = Future(), time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_until_future_complete(never, timeout_sec=0.05)
    Path(out).write_text(json.dumps({"steps": steps, "real": real, "taken": taken[0]}))
    os._exit(0)


def _tree(root: int) -> list[int]:
    children: dict[int, list[int]] = {}
    for name in os.listdir("/proc"):
        if name.isdigit():
            try:
                ppid = int(Path(f"/proc/{name}/stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(name))
    found, todo = [], [root]
    while todo:
        pid = todo.pop()
        found.append(pid)
        todo += children.get(pid, [])
    return found


def _name(pid: int) -> str:
    try:
        line = Path(f"/proc/{pid}/cmdline").read_text().replace("\0", " ")
    except OSError:
        return "?"
    return next((n for n in NAMES if n in line), line[:40])


def _cpu(pids) -> dict:
    """(pid, tid) -> (thread name, utime + stime in clock ticks)."""
    got = {}
    for pid in pids:
        try:
            tids = os.listdir(f"/proc/{pid}/task")
        except OSError:
            continue
        for tid in tids:
            try:
                stat = Path(f"/proc/{pid}/task/{tid}/stat").read_text()
            except OSError:
                continue
            fields = stat.rsplit(")", 1)[1].split()
            got[(pid, int(tid))] = (stat[stat.index("(") + 1 : stat.rindex(")")], int(fields[11]) + int(fields[12]))
    return got


def _quantile(values, q: float):
    values = sorted(values)
    return round(values[int(q * (len(values) - 1))], 1) if values else None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--deploy", default="process")
    ap.add_argument("--pace", type=int, default=6000, help="each forger's msg/s")
    ap.add_argument("--workers", type=int, default=2, help="forger processes")
    ap.add_argument("--from-step", type=int, default=100, help="the flood starts at this step (< 0: before the run)")
    ap.add_argument("--seconds", type=float, default=6.0, help="wall s of flood")
    ap.add_argument("--out", default="/tmp/flood_probe")
    ap.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "19")))
    ap.add_argument("--twin", action="store_true", help="also a flooded controller-like reader (see above)")
    ap.add_argument("--kind", choices=("state", "step"), default="state", help="what the forgers forge")
    ap.add_argument("--bag", action="store_true", help="record the run's bag (with the controllers' streams)")
    if len(sys.argv) > 1 and sys.argv[1] == "twin":
        return twin(int(sys.argv[2]), sys.argv[3], float(sys.argv[4]))
    a = ap.parse_args()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ["ROS_DOMAIN_ID"] = str(a.domain)
    os.environ.pop("LSS_RUN_KEY_FILE", None)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "plan.yaml").write_text(GROW5)

    from lss_msgs.msg import ControlCommand, PlantStep
    from rclpy.experimental import EventsExecutor

    from lss_ros import ros_graph, wire

    qos = ros_graph.qos_profiles()
    ctx, node = _node("flood_probe", a.domain)
    steps: dict[int, float] = {}
    commands: dict[tuple[int, int], float] = {}

    def on_step(data: bytes) -> None:
        steps.setdefault(wire.decode_plant_step(data).step, time.monotonic())

    def on_command(data: bytes) -> None:
        c = wire.decode_command(data)
        commands.setdefault((c.step, c.substructure), time.monotonic())

    node.create_subscription(PlantStep, ros_graph.PLANT_STEP_TOPIC, on_step, qos["plant_step_reader"], raw=True)
    for i in range(1, 6):
        node.create_subscription(
            ControlCommand, ros_graph.control_topic(i), on_command, qos["control_reader"], raw=True
        )
    executor = EventsExecutor(context=ctx)
    executor.add_node(node)
    _spin_in_thread(ctx, executor)
    here = [sys.executable, str(Path(__file__).resolve())]
    twins = [subprocess.Popen([*here, "twin", str(a.domain), str(out / "twin.json"), "45"])] if a.twin else []
    run_dir = out / "run"
    lss = [sys.executable, "-m", "lss_cli.main", "run", "--plan", str(out / "plan.yaml"), "--deploy", a.deploy]
    run = subprocess.Popen(
        [
            *lss,
            *(["--record-streams"] if a.bag else ["--no-record"]),
            "--no-plots",
            "--out",
            str(run_dir),
            "--domain",
            str(a.domain),
        ],
        stdout=open(out / "lss.out", "w"),
        stderr=subprocess.STDOUT,
    )
    forger = [sys.executable, str(FORGER), a.kind, str(a.domain), str(a.pace), str(a.seconds), str(a.from_step)]
    forgers = [
        subprocess.Popen(forger, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(a.workers)
    ]
    for f in forgers:
        f.stdout.readline()  # "started"
    flood_start = time.monotonic()
    time.sleep(1.0)
    pids = _tree(run.pid) + [f.pid for f in forgers] + [t.pid for t in twins]
    names = {p: _name(p) for p in pids}
    before, t1 = _cpu(pids), time.monotonic()
    time.sleep(2.5)
    after, t2 = _cpu(pids), time.monotonic()
    reports = [json.loads(f.communicate(timeout=120)[0].strip().splitlines()[-1]) for f in forgers]
    code = run.wait(timeout=300)
    flood_end = flood_start + max(r["sent"] / r["rate"] for r in reports)
    seen = sorted(steps.items())

    def rate(lo, hi):
        n = sum(1 for _, t in seen if lo <= t < hi)
        return f"{n} steps, {n / max(hi - lo, 1e-9):.1f} steps/s"

    def chain(lo, hi):
        answer, plant = [], []
        for s, t in seen:
            got = [commands[(s, i)] for i in range(1, 6) if (s, i) in commands]
            if lo <= t < hi and got and s + 1 in steps:
                answer.append(1000 * (max(got) - t))
                plant.append(1000 * (steps[s + 1] - max(got)))
        return (
            f"step -> last command median {_quantile(answer, 0.5)} p90 {_quantile(answer, 0.9)} max "
            f"{_quantile(answer, 1)} ms; last command -> next step median {_quantile(plant, 0.5)} "
            f"p90 {_quantile(plant, 0.9)} max {_quantile(plant, 1)} ms"
        )

    print(f"lss run exit {code}; forgers: {sum(r['rate'] for r in reports):.0f} msg/s in all, {reports}")
    first = seen[0][1] if seen else flood_start
    print(
        f"before the flood {rate(first, flood_start)}; during {rate(flood_start, flood_end)}; after {rate(flood_end, seen[-1][1] + 1e-3 if seen else flood_end)}"
    )
    slow = [(s, round(1000 * (t - prev), 1)) for (_, prev), (s, t) in itertools.pairwise(seen) if t - prev > 0.02]
    print(f"steps over 20 ms (step, ms): {slow}")
    print(f"before: {chain(0, flood_start)}\nduring: {chain(flood_start, flood_end)}")
    hz = os.sysconf("SC_CLK_TCK")
    rows = sorted(
        ((ticks - before[k][1]) / hz / (t2 - t1), names.get(k[0]), k[0], k[1], comm)
        for k, (comm, ticks) in after.items()
        if k in before
    )[::-1]
    per: dict[str, float] = {}
    for cores, name, *_ in rows:
        per[name] = per.get(name, 0.0) + cores
    print(f"CPU over {t2 - t1:.2f} s of the flood: {sum(r[0] for r in rows):.2f} cores in all")
    print("  per process: " + ", ".join(f"{n} {c:.3f}" for n, c in sorted(per.items(), key=lambda x: -x[1])))
    for cores, name, pid, tid, comm in rows[:25]:
        if cores >= 0.01:
            print(f"  {cores:.3f} {name} pid {pid} thread {tid} ({comm})")
    for t in twins:
        t.wait(timeout=90)
        got = json.loads((out / "twin.json").read_text())
        at = {int(k): v for k, v in got["steps"].items()}
        lag = [1000 * (at[s] - t) for s, t in seen if s in at and flood_start <= t <= flood_end]
        print(
            f"flooded reader: {got['taken']} states taken; each step's delay against this process's reader during "
            f"the flood median {_quantile(lag, 0.5)} p90 {_quantile(lag, 0.9)} max {_quantile(lag, 1)} ms; the "
            f"run's states came at {[round(x - flood_start, 3) for x in got['real']]} s after the flood began"
        )
    print((out / "lss.out").read_text()[-1200:], flush=True)
    os._exit(0)


if __name__ == "__main__":
    raise SystemExit(main())
