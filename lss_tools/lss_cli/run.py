"""``lss run``: the main job, a distributed run recorded to a bag.

Checks every option, the plan, the output directory and what the run needs
(disk, memory, DDS participants) before anything starts; writes the nodes'
parameters from the plan, runs the run's launch file
(``msgs_config/launch/lss_run*.launch.yaml``) with ``lss launch``, shows a
one-line live progress display on a terminal and prints a summary at the end
that names every degradation (timeouts, lost controllers, rejected commands,
an incomplete bag). Exit status: 0 for a clean run, 1 for a run that failed
or was degraded, 2 for bad input, 128 + N when signal N ended it.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from lss_cli.common import add_database_option, check_plan_types, safe_name, with_cli_swaps, write_plan_with_swaps
from lss_cli.discovery import add_discovery_options, discovery_environment
from lss_core import defaults
from lss_core.auth import KEY_FILE_ENV, RunKey
from lss_core.deployments.base import Deployment
from lss_core.deployments.registry import offered_deployments, parse_deployment
from lss_core.errors import InputError
from lss_core.processes.parent import die_with_parent
from lss_core.resources import available_memory
from lss_ros import ros_graph

#: The node lss run watches the run with (its live line and the summary's counters).
MONITOR_NODE = "lss_run_monitor"

#: Valid ROS domain ids with Fast DDS on Linux: the ports 7400 + 250 d + ... must fit in 16 bits.
MAX_DOMAIN_ID = 232
#: Bytes the recorder writes per message (MCAP record, index and chunk overhead of the small lss messages).
BYTES_PER_MESSAGE = 100
#: Bytes of /lss/plant/step per substructure beyond that: y, ydot, tip_z and u_applied (8 B each) and the
#: law index (2 B), uncompressed.
PLANT_STEP_BYTES_PER_SUBSTRUCTURE = 34
#: Memory per step that grows over a run: the plant's step wall times (one Python float in a list).
PLANT_BYTES_PER_STEP = 32
#: Resident memory of one controller process (Python + rclpy + one node): RSS 60-71 MB measured in a c5 run.
CONTROLLER_PROCESS_BYTES = 70 * 2**20
#: DDS participants (processes) on one host that Fast DDS discovery serves reliably (eProsima/Fast-DDS#6359).
MAX_HOST_PARTICIPANTS = 100
#: Signals that end ``lss run``; each ends the graph in order, as Ctrl-C does.
ENDING_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "run",
        help="distributed run: plant, assembly manager, one controller per substructure, recorder",
        description="Run an assembly plan as a ROS 2 graph (lockstep, deterministic: equal to `lss simulate`) and "
        "record it to DIR/bag (rosbag2 layout, MCAP). DDS stays on loopback. Exit status: 0 clean run, "
        "1 a failed or degraded run (timeouts, lost controllers, rejected commands, incomplete bag), "
        "2 bad input, 128+N ended by signal N (130 Ctrl-C, 143 SIGTERM, 129 SIGHUP).",
    )
    p.add_argument("--plan", default="assembly10", help="c5, c10, assembly10 (default) or a plan YAML file")
    p.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="output directory (default runs/PLAN-YYYYmmdd-HHMMSS): bag/, summary.json, params.yaml, launch.log",
    )
    offered = offered_deployments()
    p.add_argument(
        "--deploy",
        type=parse_deploy,
        default=parse_deploy(defaults.DEPLOYMENT),
        metavar="{" + ",".join(cls.syntax for cls in offered) + "}",
        help="; ".join(f"{cls.syntax}: {cls.description}" for cls in offered),
    )
    p.add_argument(
        "--host-wait",
        type=float,
        default=defaults.HOST_WAIT,
        metavar="S",
        help="--deploy external: wall s to wait for hosts that serve every substructure before the run fails "
        "(default %(default)s)",
    )
    p.add_argument(
        "--key",
        metavar="FILE",
        default=None,
        help="the run's key file: used if it exists, else created there (default: a new key in DIR/run.key); "
        "give the same file to `lss host --key` on the other machines",
    )
    p.add_argument(
        "--method", choices=defaults.METHODS, default=defaults.METHOD, help="plant model (default %(default)s)"
    )
    p.add_argument(
        "--t-end",
        type=float,
        default=None,
        metavar="S",
        help="simulated time, s (overrides the plan's t_end; finite, > 0, >= h)",
    )
    p.add_argument(
        "--timeout-policy",
        choices=defaults.TIMEOUT_POLICIES,
        default=defaults.TIMEOUT_POLICY,
        help="a controller command missing after --command-timeout becomes: the last one, zero, or aborts the run",
    )
    p.add_argument(
        "--command-timeout",
        type=float,
        default=defaults.COMMAND_TIMEOUT,
        metavar="S",
        help="wall s to wait for a command (finite, > 0; default %(default)s)",
    )
    p.add_argument(
        "--free-running",
        type=float,
        default=None,
        metavar="RTF",
        help="free-running plant paced at this real-time factor (simulated s per wall s, finite, > 0) instead of "
        "lockstep: it steps with the latest commands and does not wait (hardware-in-the-loop style; not "
        "deterministic)",
    )
    p.add_argument(
        "--swap",
        action="append",
        default=[],
        metavar="T:SUB:LAW[:k=v,...]",
        help="switch substructure SUB's control law to LAW (with parameters k=v) at the first step with t >= T s; "
        "repeatable; added to the plan's swaps",
    )
    p.add_argument("--respawn", action="store_true", help="restart a controller process that dies")
    p.add_argument("--no-record", action="store_true", help="do not record a bag")
    p.add_argument(
        "--record-streams",
        action="store_true",
        help="also record the loop's streams: /lss/substructure_<i>/measurement and /control, the hosts' "
        "command batches and the manager's step acks (the bag always has /lss/plant/step: every measurement, "
        "applied U and the law that computed it, each step; the streams add two messages per substructure "
        "and step, and cost most of the recording)",
    )
    p.add_argument("--no-plots", action="store_true", help="do not write the figures into DIR/plots")
    p.add_argument(
        "--domain",
        type=int,
        default=None,
        help=f"ROS_DOMAIN_ID, 0-{MAX_DOMAIN_ID} (default: $ROS_DOMAIN_ID, else 0)",
    )
    add_discovery_options(p)
    add_database_option(p)
    p.set_defaults(func=run)


def parse_deploy(text: str) -> Deployment:
    """``process``, ``composed``, ``hosts``, ``hosts:K``, ``external`` -> the Deployment; argparse's type."""
    import argparse

    offered = [cls.syntax for cls in offered_deployments()]
    if str(text).partition(":")[0] not in {s.partition(":")[0] for s in offered}:
        raise argparse.ArgumentTypeError(f"{text!r}: choose {', '.join(offered[:-1])} or {offered[-1]}")
    try:
        return parse_deployment(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{text!r}: {exc}") from None


def deploy_text(args) -> str:
    """The deployment as the user writes it: process, composed, hosts:K or external."""
    return args.deploy.text()


def _launch_file(deploy: Deployment) -> Path:
    from lss_core.config_paths import config_dir

    return config_dir().parent / "launch" / deploy.launch_file


# ----------------------------------------------------------------------------- checks before the start


def _positive_finite(option: str, value, why_zero: str = "") -> None:
    if value is None:
        return
    if not math.isfinite(value) or value <= 0:
        raise InputError(option, option.lstrip("-").replace("-", "_"), value, "must be a finite number > 0" + why_zero)


def domain_id(args) -> int:
    """The run's ROS domain: ``--domain``, else ``$ROS_DOMAIN_ID``, else 0; InputError outside 0-232."""
    if args.domain is not None:
        source, value = "--domain", args.domain
    else:
        text = os.environ.get("ROS_DOMAIN_ID", "").strip()
        if not text:
            return 0
        source = "$ROS_DOMAIN_ID"
        try:
            value = int(text)
        except ValueError:
            raise InputError(source, "domain", text, f"must be an integer 0-{MAX_DOMAIN_ID}") from None
    if not 0 <= value <= MAX_DOMAIN_ID:
        raise InputError(
            source,
            "domain",
            value,
            f"must be 0-{MAX_DOMAIN_ID} (Fast DDS on Linux: the ports 7400 + 250 * domain + ... must fit in 65535)",
        )
    return value


def check_options(args) -> int:
    """The numeric options and the domain (InputError, before anything is read or started); returns the domain."""
    _positive_finite("--command-timeout", args.command_timeout)
    _positive_finite(
        "--free-running", args.free_running, " (0 would be lockstep: leave out --free-running for lockstep)"
    )
    _positive_finite("--t-end", args.t_end)
    if getattr(args, "host_wait", None) is not None and not (math.isfinite(args.host_wait) and args.host_wait >= 0):
        raise InputError("--host-wait", "host_wait", args.host_wait, "must be a finite number >= 0")
    if getattr(args, "record_streams", False) and args.no_record:
        raise InputError("--record-streams", "record_streams", True, "records into the bag: not with --no-record")
    return domain_id(args)


def check_out_directory(out: Path) -> list:
    """Make ``out`` a writable directory without a bag in it (InputError if it cannot be).

    Returns the directories it made (the caller removes them if the run is refused later).
    """
    if out.exists() and not out.is_dir():
        raise InputError("--out", "out", str(out), "exists and is not a directory")
    bag = out / "bag"
    if bag.exists() and (not bag.is_dir() or any(bag.iterdir())):
        raise InputError("--out", "out", str(out), "holds a bag already: choose another directory")
    base = _existing_ancestor(out)
    if not base.is_dir():
        raise InputError("--out", "out", str(out), f"cannot be made: {base} is not a directory")
    made = [p for p in (out, *out.parents) if not p.exists()]
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".lss-run-write-test-{os.getpid()}"
        probe.write_bytes(b"x")
        probe.unlink()
    except OSError as exc:
        remove_made(made)
        raise InputError("--out", "out", str(out), f"cannot be written: {exc.strerror or exc}") from None
    return made


def remove_made(made) -> None:
    """Remove the (empty) directories :func:`check_out_directory` made, innermost first."""
    for p in made:
        with contextlib.suppress(OSError):
            p.rmdir()


def _existing_ancestor(path: Path) -> Path:
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _gb(n: float) -> str:
    for unit, size in (("PB", 1e15), ("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n / 1e3:.3g} kB"


def _records_streams(args) -> bool:
    """Whether the run's recorder records the per-substructure streams (``--record-streams``)."""
    return bool(getattr(args, "record_streams", False) and not args.no_record)


def estimate(plan, record: bool, plots: bool, streams: bool = False) -> dict:
    """What a run of ``plan`` needs: steps, recorded messages, bag bytes, memory growing with the run.

    Messages per step: /clock and /lss/plant/step and, with ``streams``, the
    manager's ack, one measurement per substructure and (controllers on) one
    command per substructure, counted at the largest assembly (every stage
    attached). (With streams a hosts deployment adds one command batch per
    host and step.) Bag bytes: :data:`BYTES_PER_MESSAGE` each, and the plant
    step's four values and law index per substructure. Memory: the plant keeps one wall time per step
    (32 B); ``lss plot`` loads t and 6 values per substructure per step (8 B each).
    """
    n = max(1, len(plan.stages))
    steps = round(plan.t_end / plan.h)
    per_step = 2 + (1 + n * (2 if plan.controller.enabled else 1) if streams else 0)
    messages = steps * per_step if record else 0
    memory = steps * (PLANT_BYTES_PER_STEP + (8 * (1 + 6 * n) if record and plots else 0))
    return {
        "steps": steps,
        "substructures": n,
        "messages": messages,
        "bag_bytes": messages * BYTES_PER_MESSAGE + (steps * n * PLANT_STEP_BYTES_PER_SUBSTRUCTURE if record else 0),
        "memory_bytes": memory,
    }


def participant_limit(domain: int) -> int:
    """DDS participants one domain on this host serves: port room (7400 + 250 d + 11 + 2 p <= 65535), at most 100."""
    return max(0, min(MAX_HOST_PARTICIPANTS, (65535 - 7411 - 250 * domain) // 2 + 1))


def check_resources(plan, args, out: Path, domain: int) -> dict:
    """Refuse (InputError) a run that would not fit on the disk, in memory, or in the deployment."""
    need = estimate(plan, not args.no_record, not args.no_plots, _records_streams(args))
    where = plan.source or plan.name
    if need["bag_bytes"]:
        st = os.statvfs(_existing_ancestor(out))
        free = st.f_bavail * st.f_frsize
        if need["bag_bytes"] > free:
            raise InputError(
                where,
                "plan.t_end",
                plan.t_end,
                f"the bag would take about {_gb(need['bag_bytes'])} ({need['steps']:,} steps, "
                f"{need['messages']:,} messages of ~{BYTES_PER_MESSAGE} bytes, {PLANT_STEP_BYTES_PER_SUBSTRUCTURE} "
                f"more per substructure in each plant step) but {out} has {_gb(free)} free: "
                "shorten the run (--t-end), use --no-record or another --out",
            )
    available = available_memory()
    n = need["substructures"]
    processes = args.deploy.controller_processes(n) if plan.controller.enabled else 0
    memory = need["memory_bytes"] + processes * CONTROLLER_PROCESS_BYTES
    if available is not None and memory > available:
        raise InputError(
            where,
            "plan.t_end" if need["memory_bytes"] > processes * CONTROLLER_PROCESS_BYTES else "plan.stages",
            plan.t_end if need["memory_bytes"] > processes * CONTROLLER_PROCESS_BYTES else n,
            f"the run would need about {_gb(memory)} of memory ({need['steps']:,} steps x "
            f"{memory / max(need['steps'], 1):.0f} B"
            + (f", {processes} controller processes x ~{CONTROLLER_PROCESS_BYTES >> 20} MB" if processes else "")
            + f") but {_gb(available)} is available"
            + (": use --deploy hosts:K or composed" if processes else ": shorten the run (--t-end) or use --no-plots"),
        )
    if processes:
        participants = processes + 3 + (0 if args.no_record else 1)  # controllers, plant, manager, lss run (+ recorder)
        limit = participant_limit(domain)
        if participants > limit:
            raise InputError(
                where,
                "plan.stages",
                n,
                f"--deploy {deploy_text(args)} runs one DDS participant per controller process: {participants} "
                "participants, but "
                f"domain {domain} on one host serves at most {limit} (Fast DDS: ports, and discovery beyond "
                f"{MAX_HOST_PARTICIPANTS} processes): use --deploy hosts:K or composed",
            )
    return need


# ----------------------------------------------------------------------------- the live graph


class GraphMonitor:
    """Follows the run from /lss/assembly_state and /diagnostics (its own rclpy context).

    Keeps the plant's last diagnostics (its counters and lost controllers),
    every controller that was ever lost and how often each was lost. Shows a
    live line on a terminal. The simulated time comes from the plant's status
    (every ``status_period``, 1 s of wall time), not from /clock: a reader of
    /clock gets every step, and in this Python process that cost 0.4 ms of CPU
    per step on a 2-core machine where the graph itself is CPU-bound (measured
    with N = 18 on hosts:2: about a tenth of the graph's CPU).
    """

    _LOST = re.compile(r"no command from controller (\d+) for step (\d+)")

    def __init__(self, domain: int, n_total: int, stream=sys.stderr, start: bool = True):
        self.stream = stream
        try:
            self.show = stream.isatty()
        except (AttributeError, ValueError):
            self.show = False
        self.n_total = n_total
        self.t = None
        self.stage = 0
        self.plant = {}  # the plant's last diagnostics values (str -> str)
        self.plant_message = ""
        self.lost_events = {}  # substructure -> times it was lost (timeouts that started a loss)
        self.ever_lost = set()
        self.lock = threading.Lock()
        self.t0 = time.monotonic()
        self.stop = threading.Event()
        self.thread = None
        if start:
            self.thread = threading.Thread(target=self._run, args=(domain,), daemon=True)
            self.thread.start()

    def on_diagnostics(self, msg) -> None:
        for st in msg.status:
            if st.hardware_id != "lss_plant":
                continue
            with self.lock:
                self.plant = {kv.key: kv.value for kv in st.values}
                self.plant_message = st.message
                with contextlib.suppress(KeyError, ValueError):
                    self.t = float(self.plant["t"])
                lost = self.plant.get("lost_controllers", "-")
                if lost and lost != "-":
                    self.ever_lost.update(int(x) for x in lost.split(",") if x.strip().isdigit())
                m = self._LOST.search(st.message)
                if m:
                    i = int(m.group(1))
                    self.lost_events[i] = self.lost_events.get(i, 0) + 1
                    self.ever_lost.add(i)

    def _run(self, domain: int) -> None:
        try:
            import rclpy
            from diagnostic_msgs.msg import DiagnosticArray
            from lss_msgs.msg import AssemblyState
            from rclpy.context import Context
            from rclpy.executors import SingleThreadedExecutor
            from rclpy.signals import SignalHandlerOptions

            ctx = Context()
            rclpy.init(context=ctx, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
        except Exception:  # no ROS here: no live line, no diagnostics (the summary says so)
            return
        node = rclpy.create_node(MONITOR_NODE, namespace=ros_graph.NAMESPACE, context=ctx)
        node.create_subscription(
            AssemblyState,
            ros_graph.ASSEMBLY_STATE_TOPIC,
            lambda m: setattr(self, "stage", m.stage),
            ros_graph.qos_profiles()["assembly_state"],
        )
        node.create_subscription(DiagnosticArray, "/diagnostics", self.on_diagnostics, 50)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        last = 0.0
        try:
            while not self.stop.is_set():
                ex.spin_once(timeout_sec=0.05)
                now = time.monotonic()
                if self.show and now - last > 0.2:
                    last = now
                    t = self.t or 0.0
                    rtf = t / max(now - self.t0, 1e-9)
                    with contextlib.suppress(OSError, ValueError):
                        self.stream.write(
                            f"\rstage {self.stage}/{self.n_total}  t = {t:8.2f} s  real-time factor {rtf:6.1f}  "
                        )
                        self.stream.flush()
        finally:
            node.destroy_node()
            ctx.try_shutdown()

    def close(self, linger: float = 0.0) -> None:
        """Stop following (after ``linger`` s for the last diagnostics)."""
        if self.thread is not None:
            if linger > 0:
                time.sleep(linger)
            self.stop.set()
            self.thread.join(2)
            if self.show:
                with contextlib.suppress(OSError, ValueError):
                    self.stream.write("\n")

    def counters(self) -> dict:
        """The plant's counters (ints) from its last diagnostics; {} if none came."""
        from lss_core.lockstep.plant_gate import COUNTERS

        with self.lock:
            out = {}
            for key in COUNTERS:
                with contextlib.suppress(KeyError, ValueError):
                    out[key] = int(self.plant[key])
            for key in ("step", "substructures"):
                with contextlib.suppress(KeyError, ValueError):
                    out[key] = int(self.plant[key])
            return out

    def per_substructure(self) -> dict:
        """{substructure: {counter: count}} from the plant's ``<counter>_<i>`` diagnostics values."""
        from lss_core.lockstep.plant_gate import COUNTERS

        out: dict[int, dict[str, int]] = {}
        with self.lock:
            for key, value in self.plant.items():
                name, _, index = key.rpartition("_")
                if name in COUNTERS and index.isdigit() and value.isdigit():
                    out.setdefault(int(index), {})[name] = int(value)
        return dict(sorted(out.items()))


# ----------------------------------------------------------------------------- the summary


def bag_state(bag: Path) -> str | None:
    """None if the bag is complete, else what is wrong with it."""
    try:
        return _bag_problem(bag)
    except Exception as exc:  # the summary must come whatever the bag holds
        return f"could not be checked ({type(exc).__name__}: {exc})"


def _finalized(path: Path) -> bool:
    """Whether an .mcap file has its summary and footer (a recorder that closed it)."""
    from mcap.reader import SeekingReader

    try:
        with open(path, "rb") as handle:
            summary = SeekingReader(handle).get_summary()
            return summary is not None and summary.statistics is not None
    except Exception:
        return False


def _bag_problem(bag: Path) -> str | None:
    if not bag.is_dir():
        return "no bag was written"
    mcaps = sorted(bag.glob("*.mcap"))
    if not mcaps:
        return "the bag has no .mcap file"
    broken = [p.name for p in mcaps if not _finalized(p)]
    if broken:
        return f"{', '.join(broken)} not finalized (the recorder did not close the bag)"
    if not (bag / "metadata.yaml").is_file():
        return "no metadata.yaml (the recorder did not close the bag)"
    return None


def degradations(
    summary: dict, monitor_counters: dict, lost_events: dict, ever_lost, bag_problem, bag, free_running: bool = False
) -> list:
    """Every way the run was not clean, one line each (also stored in the summary).

    A free-running plant does not wait for its controllers, so commands that
    arrive after their step (``rejected_stale``) are its normal course there.
    """
    out = []
    timeouts = monitor_counters.get("timeouts", 0)
    if timeouts:
        per = ", ".join(f"{i}: lost {n}x" for i, n in sorted(lost_events.items()))
        out.append(
            f"{timeouts} command timeouts replaced by the timeout policy" + (f" (controllers {per})" if per else "")
        )
    if ever_lost:
        out.append(f"lost controllers (substituted by the timeout policy): {', '.join(map(str, sorted(ever_lost)))}")
    rejected = {
        k: v
        for k, v in monitor_counters.items()
        if k.startswith("rejected_") and v and not (free_running and k == "rejected_stale")
    }
    if rejected:
        out.append(
            f"{sum(rejected.values())} commands rejected ("
            + ", ".join(f"{k.removeprefix('rejected_')} {v}" for k, v in rejected.items())
            + ")"
        )
    saturated = monitor_counters.get("saturated", 0)
    if saturated:
        out.append(f"{saturated} commands clipped to the plan's u_max")
    if bag_problem:
        out.append(f"the bag is incomplete: {bag_problem}; run `lss bag reindex {bag}`")
    return out


def _say(text: str, stream=None) -> None:
    """Print, whatever became of the terminal (SIGHUP: it may be gone)."""
    with contextlib.suppress(OSError, ValueError):
        print(text, file=stream or sys.stdout, flush=True)


def _tail(path: Path, lines: int = 5) -> list:
    try:
        return path.read_bytes()[-4000:].decode("utf-8", "replace").splitlines()[-lines:]
    except OSError:
        return []


def _fmt(value, spec: str) -> str:
    """``value`` formatted, or "-" when it is missing."""
    if value is None:
        return "-"
    try:
        return format(value, spec)
    except (TypeError, ValueError):
        return str(value)


def _free_bytes(path: Path) -> int | None:
    try:
        st = os.statvfs(path)
    except OSError:
        return None
    return st.f_bavail * st.f_frsize


# ----------------------------------------------------------------------------- the run


def _write_run_plan(plan, path: Path) -> Path:
    """The plan as the manager reads it (with --swap and --t-end applied), written to ``path``."""
    import yaml

    write_plan_with_swaps(plan, path)
    data = yaml.safe_load(path.read_text())
    data["plan"]["t_end"] = float(plan.t_end)
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def run_key_file(given: str | None, out: Path) -> Path:
    """The run's key file: ``given`` if it exists (checked), created there if not; else a new DIR/run.key."""
    if given is None:
        return RunKey.generate().write(out / "run.key")
    path = Path(given).resolve()
    if not path.exists():
        return RunKey.generate().write(path)
    try:
        RunKey.from_file(path)
    except ValueError as exc:
        raise InputError("--key", "key", str(path), f"is not a readable run key: {exc}") from None
    return path


def run(args) -> int:
    import yaml

    from lss_cli.run_config import manager_parameters, plant_parameters
    from lss_core.database import default_database_path, open_database
    from lss_core.plan import load_plan

    args.started_at = time.time()  # the start-up time reported is from here to the plant's step 0
    domain = check_options(args)
    discovery = discovery_environment(args)
    db_path = Path(args.database) if args.database else default_database_path()
    db = open_database(db_path, create=True, readonly=True)
    plan = load_plan(args.plan, sequences=db.sequence)
    if args.t_end is not None:
        plan = plan.with_overrides(t_end=args.t_end)
    plan = with_cli_swaps(plan, args.swap)
    check_plan_types(plan, db)
    out = Path(args.out or f"runs/{safe_name(plan.name)}-{time.strftime('%Y%m%d-%H%M%S')}").resolve()
    made = check_out_directory(out)
    try:
        check_resources(plan, args, out, domain)
    except InputError:
        remove_made(made)
        raise
    bag = out / "bag"
    summary_path = out / "summary.json"
    for stale in (summary_path, summary_path.with_name(summary_path.name + ".tmp")):
        stale.unlink(missing_ok=True)  # a summary of an earlier run in DIR must not pass for this one's
    plan_ref = str(Path(plan.source).resolve()) if plan.source else args.plan
    if args.swap or args.t_end is not None:
        # The manager reads the plan from a file: write the plan as run next to the run.
        plan_ref = str(_write_run_plan(plan, out / "plan.yaml"))
    params = {
        ros_graph.node_fqn(ros_graph.PLANT_NODE): plant_parameters(
            plan,
            str(db_path),
            args.method,
            "free_running" if args.free_running is not None else "lockstep",
            args.timeout_policy,
            args.command_timeout,
            args.free_running if args.free_running is not None else 1.0,
            # The measurement topics are volatile: a recorder of the streams reads each new one before its first message.
            wait_for_readers=ros_graph.node_fqn(ros_graph.RECORDER_NODE) if _records_streams(args) else "",
        ),
        ros_graph.node_fqn(ros_graph.MANAGER_NODE): manager_parameters(
            plan_ref,
            str(db_path),
            args.deploy.name,
            str(summary_path),
            args.respawn or plan.controller.respawn,
            str(out / "controllers"),
            wait_for_recorder=not args.no_record,
            record_streams=_records_streams(args),
            # lss run's own monitor reads /diagnostics (volatile) for the summary: from step 0 on.
            wait_for_readers=ros_graph.node_fqn(MONITOR_NODE),
        ),
    }
    if args.deploy.takes_hosts:
        params[ros_graph.node_fqn(ros_graph.MANAGER_NODE)]["hosts"] = args.deploy.hosts  # the K of hosts:K
    params[ros_graph.node_fqn(ros_graph.MANAGER_NODE)]["host_wait"] = float(args.host_wait)
    params_file = out / "params.yaml"
    params_file.write_text(
        yaml.safe_dump({node: {"ros__parameters": p} for node, p in params.items()}, sort_keys=False)
    )
    # The run's key authenticates every message that can change its physics (lss_core.auth); it goes
    # to the processes through the environment and a file only the user can read, never over DDS.
    key_file = run_key_file(args.key, out)
    from lss_core.config_paths import dds_profile_environment

    # Before this process's monitor calls rclpy.init: the profile, and how far discovery reaches.
    os.environ.update({**dds_profile_environment(), **discovery}, ROS_DOMAIN_ID=str(domain))
    notice = args.deploy.startup_notice(len(plan.stages), str(key_file), domain, args.discovery, args.host_wait)
    if notice:
        _say(notice)
    env = {
        **os.environ,
        "ROS_DOMAIN_ID": str(domain),
        "LSS_DATABASE": str(db_path),
        KEY_FILE_ENV: str(key_file.resolve()),
    }
    cmd = [
        sys.executable,
        "-m",
        "lss_cli.main",
        "launch",
        str(_launch_file(args.deploy)),
        f"params_file:={params_file}",
        f"bag:={bag}",
        f"record:={'false' if args.no_record else 'true'}",
        f"record_streams:={'true' if _records_streams(args) else 'false'}",
    ]
    received = []  # the signals that ended lss run

    def on_signal(signum, _frame) -> None:
        received.append(signum)
        if proc is not None and proc.poll() is None:
            # one SIGINT: the launcher shuts the graph down in order; a second signal makes it escalate
            with contextlib.suppress(ProcessLookupError):
                proc.send_signal(signal.SIGINT)

    proc = None
    previous = {s: signal.getsignal(s) for s in ENDING_SIGNALS}
    t0 = time.monotonic()
    monitor = None
    try:
        for s in ENDING_SIGNALS:
            signal.signal(s, on_signal)
        with open(out / "launch.log", "wb") as log:
            # Its own session: a Ctrl-C on the terminal reaches lss run only, which forwards one SIGINT
            # (a second one would make the launcher escalate at once). PR_SET_PDEATHSIG ties it to lss run.
            proc = subprocess.Popen(
                cmd,
                env=env,
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
                # SIGTERM when lss run dies (even by SIGKILL), so the graph still shuts down in order.
                preexec_fn=die_with_parent(signal.SIGTERM),
            )
            if received:  # a signal came before the launcher existed
                on_signal(received[-1], None)
            monitor = GraphMonitor(domain, len(plan.stages))
            while True:
                try:
                    proc.wait()
                    break
                except KeyboardInterrupt:  # pragma: no cover - the handler replaces it
                    on_signal(signal.SIGINT, None)
    finally:
        if proc is not None and proc.poll() is None:  # an error in lss run itself: still end the graph
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        if monitor is not None:
            monitor.close()
        for s, h in previous.items():
            signal.signal(s, h)
    wall = time.monotonic() - t0
    return _report(args, plan, out, bag, summary_path, proc.returncode, received, monitor, wall, db_path)


def counters_of(values: dict) -> dict:
    """The plant's counters (ints) from its /diagnostics values (str -> str)."""
    from lss_core.lockstep.plant_gate import COUNTERS

    out = {}
    for key in (*COUNTERS, "step", "substructures"):
        with contextlib.suppress(KeyError, ValueError):
            out[key] = int(values[key])
    return out


def _report(args, plan, out, bag, summary_path, code, received, monitor, wall, db_path) -> int:
    """Print and write the summary; the exit status (0 only for a clean run)."""
    interrupted = signal.Signals(received[0]).name if received else None
    counters = monitor.counters() if monitor is not None else {}
    lost_events = dict(monitor.lost_events) if monitor is not None else {}
    ever_lost = set(monitor.ever_lost) if monitor is not None else set()
    finished = summary_path.is_file()
    problems = []
    if finished:
        try:
            summary = json.loads(summary_path.read_text())
        except (OSError, ValueError) as exc:
            summary, finished = {}, False
            problems.append(f"summary.json unreadable: {exc}")
    else:
        summary = {}
    if not counters and finished:
        # lss run's monitor heard nothing (a short run that ended before it matched the plant's
        # volatile /diagnostics): the manager's last copy of the plant's status is in its summary.
        counters = counters_of(summary.get("plant_status") or {})
    if not finished:
        # A partial summary: what the monitor saw of the graph.
        t = monitor.t if monitor is not None else None
        summary = {
            "plan": plan.name,
            "stages": monitor.stage if monitor is not None else None,
            "t_end_s": t,
            "h_s": plan.h,
            "partial": True,
        }
    h = summary.get("h_s") or plan.h
    t_end = summary.get("t_end_s")
    # steps = integration steps taken = t_end / h (t = 0 .. t_end has steps + 1 samples), as `lss simulate`.
    summary["steps"] = None if t_end is None else round(t_end / h)
    step0 = summary.get("step0_wall_time")
    started = getattr(args, "started_at", None)
    summary["startup_s"] = step0 - started if step0 and started else None
    rate = monitor.plant.get("steps_per_s") if monitor is not None else None
    rate = rate or (summary.get("plant_status") or {}).get("steps_per_s")  # the plant's final status
    summary["steps_per_s"] = float(rate) if rate not in (None, "") and float(rate) > 0 else None
    summary["wall_time_s"] = wall
    summary["real_time_factor"] = (t_end or 0.0) / wall if wall > 0 else None
    bag_problem = None if args.no_record else bag_state(bag)
    summary["bag"] = None if args.no_record else str(bag)
    summary["bag_complete"] = None if args.no_record else bag_problem is None
    summary["timeouts"] = counters.get("timeouts")
    summary["rejected"] = {k: v for k, v in counters.items() if k.startswith("rejected_")}
    summary["lost_controllers"] = sorted(ever_lost)
    summary["lost_per_substructure"] = {str(k): v for k, v in sorted(lost_events.items())}
    per = monitor.per_substructure() if monitor is not None else {}
    summary["counters_per_substructure"] = {str(k): v for k, v in per.items()}
    degraded = degradations(
        summary,
        counters,
        lost_events,
        ever_lost,
        bag_problem,
        bag,
        free_running=args.free_running is not None,
    )
    if monitor is not None and not counters:
        degraded.append("no diagnostics from the plant were received: timeouts and rejections unknown")
    failures = list(problems)
    if interrupted:
        failures.append(f"interrupted by {interrupted}: the run was stopped at t = {t_end or 0:g} s")
    elif not finished:
        failures.append(f"the run did not finish (the launcher exited with {code})")
    elif code != 0:
        if summary.get("end_code") and summary.get("end_reason"):
            failures.append(f"the assembly manager ended the run: {summary['end_reason']}")
        failures.append(f"a process failed (the launcher exited with {code}; see {out / 'launch.log'})")
    if not finished and not interrupted:
        free = _free_bytes(out)
        if summary_path.with_name(summary_path.name + ".tmp").is_file() or (free is not None and free < 2**20):
            failures.append(
                f"the file system of {out} is full or failing ({free} bytes free): the summary was not written"
            )
    exit_code = 128 + received[0] if received else (0 if not failures and not degraded else 1)
    summary["clean"] = exit_code == 0
    summary["exit_code"] = exit_code
    summary["interrupted"] = interrupted
    summary["failures"] = failures
    summary["degradations"] = degraded
    try:
        summary_path.write_text(json.dumps(summary, indent=2) + "\n")
    except OSError as exc:
        failures.append(f"could not write {summary_path}: {exc.strerror or exc}")
    if summary.get("partial"):
        _say(
            f"{plan.name} ({deploy_text(args)}), partial: {summary['stages'] or 0}/{len(plan.stages)} substructures, "
            f"t = 0 .. {t_end or 0:g} s, {summary['steps'] or 0} steps"
        )
    else:
        settle = ", ".join(_fmt(s, ".2f") for s in summary.get("settling_times_s") or [])
        _say(
            f"{summary.get('plan')} ({deploy_text(args)}): {summary.get('stages')} substructures, "
            f"t = 0 .. {_fmt(t_end, 'g')} s, {_fmt(summary['steps'], 'd')} steps"
        )
        _say(f"  stage start times (s): {', '.join(_fmt(t, 'g') for t in summary.get('stage_start_times_s') or [])}")
        _say(f"  settling times (s):    {settle}")
        _say(
            f"  peak control force {_fmt(summary.get('peak_control_force_n'), '.6g')} N, "
            f"peak |y| {_fmt(summary.get('peak_y_m'), '.6g')} m"
        )
    _say(
        f"  wall {wall:.2f} s, real-time factor {summary['real_time_factor'] or 0:.1f}, start-up to step 0 "
        f"{_fmt(summary['startup_s'], '.2f')} s, {_fmt(summary['steps_per_s'], '.0f')} steps/s after start-up "
        f"-> {out}"
    )
    for line in failures:
        _say(f"  FAILED: {line}")
    if failures and not interrupted:
        for line in _tail(out / "launch.log"):
            _say(f"    | {line}")
    for line in degraded:
        _say(f"  DEGRADED: {line}")
    _say("  clean run" if exit_code == 0 else f"  not a clean run: exit code {exit_code}")
    if exit_code == 0 and not args.no_record and not args.no_plots:
        from lss_cli.main import main as lss_main

        lss_main(["plot", str(out), "--out", str(out / "plots"), "--database", str(db_path)])
    return exit_code
