"""What a run needs (disk, memory, DDS participants) and whether this machine has it: checked before the start.

Also the output directory (made writable, without an earlier bag) and the run's key file.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import re
import time
from pathlib import Path

from lss_cli.run_options import deploy_text, records_streams
from lss_core.auth import RunKey
from lss_core.errors import InputError
from lss_core.resources import available_memory
from sim_node.view_stride import view_stride

#: Bytes the recorder writes per message (MCAP record, index and chunk overhead of the small lss messages).
BYTES_PER_MESSAGE = 100
#: Bytes of /lss/plant/step per substructure beyond that: y, ydot, tip_z and u_applied (8 B each) and the
#: law index (2 B), uncompressed.
PLANT_STEP_BYTES_PER_SUBSTRUCTURE = 34
#: Bytes on disk of the live 3-D view (/lss/visualization, one MarkerArray) per substructure and view, zstd
#: chunks: 1,528 B measured in a c5 run (160,458 B for 21 views of 5 substructures); rounded up.
VISUALIZATION_BYTES_PER_SUBSTRUCTURE = 1600
#: Bytes of one view per substructure as the plant publishes it (uncompressed CDR), which sets how many views
#: it publishes (sim_node.view_stride, visualization_bytes_per_s): truss_bay13 8,637 B, panel_2x1 8,773 B
#: (truss_marker_array_cdr of 50 at rest; plate_leissa_1x1 98,437 B, for which the views are overcounted).
VISUALIZATION_RAW_BYTES_PER_SUBSTRUCTURE = 8_700
#: Memory per step that grows over a run: the plant's step wall times (one Python float in a list).
PLANT_BYTES_PER_STEP = 32
#: Memory of one controller process (Python + rclpy + one node): PSS 46 MiB (RSS 89 MiB) measured per process
#: in a 30-controller process run (/tmp/H1/measure.py, docs/faults.md); RSS 60-71 MB in a c5 run before.
CONTROLLER_PROCESS_BYTES = 70 * 2**20
#: Controller processes (``--deploy process``) per core that start and step in lockstep here: N = 30 worked on
#: 2 cores (start-up 28.7 s, 81 steps/s, no timeout), N = 60 did not (MEASURED_PROCESS_FAILURE). Each starts an
#: interpreter, rclpy and a DDS participant that discovers every other one, so the start-up CPU grows as N^2.
PROCESS_CONTROLLERS_PER_CORE = 15
#: DDS participants (processes) on one host that Fast DDS discovery serves reliably (eProsima/Fast-DDS#6359).
MAX_HOST_PARTICIPANTS = 100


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


def estimate(plan, record: bool, plots: bool, streams: bool = False) -> dict:
    """What a run of ``plan`` needs: steps, recorded messages, bag bytes, memory growing with the run.

    Messages per step: /clock and /lss/plant/step and, with ``streams``, the
    manager's ack, one measurement per substructure and (controllers on) one
    command per substructure, counted at the largest assembly (every stage
    attached). (With streams a hosts deployment adds one command batch per
    host and step.) Bag bytes: :data:`BYTES_PER_MESSAGE` each, and the plant
    step's four values and law index per substructure, and the live 3-D view: one view every
    ``1 / (visualization_rate h)`` steps (the plant's default rate), thinned as the plant thins it so that
    views of :data:`VISUALIZATION_RAW_BYTES_PER_SUBSTRUCTURE` per substructure stay within its
    ``visualization_bytes_per_s`` (:func:`sim_node.view_stride.view_stride`), each
    :data:`VISUALIZATION_BYTES_PER_SUBSTRUCTURE` per substructure on disk. Memory: the plant keeps one wall time
    per step (32 B); ``lss plot`` loads t and 6 values per substructure per step (8 B each).
    """
    n = max(1, len(plan.stages))
    steps = round(plan.t_end / plan.h)
    per_step = 2 + (1 + n * (2 if plan.controller.enabled else 1) if streams else 0)
    messages = steps * per_step if record else 0
    memory = steps * (PLANT_BYTES_PER_STEP + (8 * (1 + 6 * n) if record and plots else 0))
    rate, bytes_per_s = visualization_rate(), visualization_bytes_per_s()
    views = 0
    if record and rate > 0:
        # The plant's own rule: a view of n substructures goes out every `stride` steps (at N = 1000, 1 in 22 of
        # the 10 Hz grid), not on every step of the grid (that counted 17.6 MB of views for km1000's 1 s, where
        # its bag held one view of 0.49 MB).
        every = max(1, round(1.0 / (rate * plan.h)))
        stride = view_stride(n * VISUALIZATION_RAW_BYTES_PER_SUBSTRUCTURE, every, plan.h, bytes_per_s)
        views = steps // stride + 1
    view_bytes = views * n * VISUALIZATION_BYTES_PER_SUBSTRUCTURE
    step_bytes = messages * BYTES_PER_MESSAGE + (steps * n * PLANT_STEP_BYTES_PER_SUBSTRUCTURE if record else 0)
    return {
        "steps": steps,
        "substructures": n,
        "messages": messages,
        "view_bytes": view_bytes,
        "bag_bytes": step_bytes + view_bytes,
        "memory_bytes": memory,
    }


def _plant_default(name: str) -> float:
    from sim_node.plant_parameters import PARAMETERS

    return float(next(spec.default for spec in PARAMETERS if spec.name == name))


def visualization_rate() -> float:
    """The plant's default rate of the live 3-D view, Hz of simulation time (sim_node.plant_parameters)."""
    return _plant_default("visualization_rate")


def visualization_bytes_per_s() -> float:
    """The plant's default limit of live-view bytes per simulated second (0: none)."""
    return _plant_default("visualization_bytes_per_s")


def participant_limit(domain: int) -> int:
    """DDS participants one domain on this host serves: port room (7400 + 250 d + 11 + 2 p <= 65535), at most 100."""
    return max(0, min(MAX_HOST_PARTICIPANTS, (65535 - 7411 - 250 * domain) // 2 + 1))


def check_resources(plan, args, out: Path, domain: int) -> dict:
    """Refuse (InputError) a run that would not fit on the disk, in memory, or in the deployment."""
    need = estimate(plan, not args.no_record, not args.no_plots, records_streams(args))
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
                f"more per substructure in each plant step, {_gb(need['view_bytes'])} of them the 3-D view) "
                f"but {out} has {_gb(free)} free: "
                "shorten the run (--t-end), use --no-record or another --out",
            )
    available = available_memory()
    n = need["substructures"]
    processes = args.deploy.controller_processes(n) if plan.controller.enabled else 0
    if processes and args.deploy.name == "process":
        _check_process_deployment(plan, args, n, available)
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


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


#: Environment variable that sets the process deployment's limit (controllers) instead of the measured one:
#: for measuring it on another machine.
PROCESS_LIMIT_ENV = "LSS_PROCESS_DEPLOYMENT_LIMIT"


def process_deployment_limit(cores: int | None = None, environ=None) -> int:
    """The most controllers ``--deploy process`` accepts on ``cores`` cores (:data:`PROCESS_CONTROLLERS_PER_CORE`),
    or ``$LSS_PROCESS_DEPLOYMENT_LIMIT`` (InputError if it is not a whole number >= 1)."""
    text = (os.environ if environ is None else environ).get(PROCESS_LIMIT_ENV, "").strip()
    if text:
        if not text.isdigit() or int(text) < 1:
            raise InputError("environment", PROCESS_LIMIT_ENV, text, "must be a whole number >= 1")
        return int(text)
    return PROCESS_CONTROLLERS_PER_CORE * (usable_cores() if cores is None else cores)


def _check_process_deployment(plan, args, n: int, available: int | None) -> None:
    """Refuse (InputError) more controller processes than this machine runs, with the estimate and what fits."""
    cores = usable_cores()
    limit = process_deployment_limit(cores)
    if n <= limit:
        return
    memory = n * CONTROLLER_PROCESS_BYTES
    hosts = max(2, min(8, cores))
    raise InputError(
        plan.source or plan.name,
        "plan.stages",
        n,
        f"--deploy process starts one Python process (interpreter, rclpy, a DDS participant) per controller: "
        f"{n} processes x ~{CONTROLLER_PROCESS_BYTES >> 20} MB = {_gb(memory)} of memory"
        + (f" of the {_gb(available)} available" if available is not None else "")
        + f", and their start-up on {cores} core{'s' if cores != 1 else ''} (every participant discovers every "
        f"other one): measured to work up to {PROCESS_CONTROLLERS_PER_CORE} per core, {limit} here"
        + (f" (${PROCESS_LIMIT_ENV})" if os.environ.get(PROCESS_LIMIT_ENV, "").strip() else "")
        + "; "
        f"use --deploy hosts:K or composed (e.g. --deploy hosts:{hosts}: {hosts} processes for {n} controllers)",
    )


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


#: Where Fast DDS keeps its shared-memory segments, port segments and their lock files (Linux).
SHM_DIR = Path("/dev/shm")
#: A participant's segment's lock file (``fastrtps_<16 hex>_el``) and a port's (``fastrtps_port<N>_el``, ``_sl``).
_SEGMENT_LOCK = re.compile(r"^(fastrtps_[0-9a-f]{16})_el$")
_PORT_LOCK = re.compile(r"^(fastrtps_port\d+)_(?:el|sl)$")
#: Lock files younger than this (wall s, by mtime) are left alone: a process that is starting creates
#: the file and then locks it, and must not find it gone in between.
STALE_MIN_AGE = 5.0


def clean_stale_shared_memory(shm_dir: Path = SHM_DIR, min_age: float = STALE_MIN_AGE) -> list[str]:
    """Remove the Fast DDS shared-memory files of processes that are gone; the names removed.

    Fast DDS's own convention (what ``fastdds shm clean`` does): while a process has a segment or a
    port open, it holds a ``flock`` on the segment's ``_el`` lock file (a port's ``_el`` or ``_sl``);
    the kernel drops the lock when the process ends, even by SIGKILL. A lock file that this process
    can lock exclusively therefore belongs to nobody alive, and its segment (with a port's
    ``sem.<port>_mutex``, which a SIGKILLed process may have left locked, wedging every later opener)
    is removed while this process holds the lock. A port is removed only if none of its lock files is
    held; files younger than ``min_age`` s are left (a process creates the lock file, then locks it).
    """
    try:
        names = set(os.listdir(shm_dir))
    except OSError:
        return []
    groups: dict[str, tuple[list[str], list[str]]] = {}  # base -> (lock files, files to remove)
    for name in sorted(names):
        seg, port = _SEGMENT_LOCK.match(name), _PORT_LOCK.match(name)
        if seg is None and port is None:
            continue
        base = (seg or port).group(1)
        extra = [f"sem.{base}_mutex"] if port else []
        locks, files = groups.setdefault(base, ([], [base, *extra]))
        locks.append(name)
        files.append(name)
    removed: list[str] = []
    now = time.time()
    for _base, (locks, files) in groups.items():
        held = []
        try:
            for lock in locks:
                path = shm_dir / lock
                if now - path.stat().st_mtime < min_age:
                    raise BlockingIOError
                fd = os.open(path, os.O_RDWR)
                held.append(fd)
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # BlockingIOError: a live process holds it
        except OSError:  # held by a live process, too young, or gone meanwhile: leave it
            pass
        else:
            for name in files:
                if name in names:
                    with contextlib.suppress(FileNotFoundError):
                        (shm_dir / name).unlink()
                        removed.append(name)
        finally:
            for fd in held:
                os.close(fd)
    return removed
