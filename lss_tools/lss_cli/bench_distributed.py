"""``lss bench``'s distributed rows: ``lss run`` of an N-substructure closed loop in each deployment.

N = 6, 18, 100 in every deployment of :data:`DISTRIBUTED_DEPLOYS` (process at
N = 100 would be 100 processes: lss run refuses it), without and with a bag:
the plant's steps/s after start-up, the start-up time to step 0, the messages
the bag lacks and the CPU each kind of process spends per step
(:mod:`lss_cli.process_cpu`). At N = :data:`PAIRED_SIZE` every run is made
:data:`DISTRIBUTED_ROUNDS` times in interleaved rounds, and the targets take
the median over them.

The kilometre rows (:func:`km_rows`, ``lss bench --km``): the built-in plans
km300 and km1000 (N truss_bay13 at t = 0, W on the newest tip, the consensus
PD on, 1 s) in hosts:2 and composed, without and with the default bag. A run
that does not end within its time limit is stopped as a user would stop it
(SIGINT to lss run, which ends its graph; its process group killed after
:data:`KM_END_GRACE_S` more), and its row says so: how far it got (step 0 or
not, the last line lss run printed) and how it ended.
"""

from __future__ import annotations

import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from lss_cli.process_cpu import TreeSampler, stepping_cpu_per_step

#: The distributed rows: sizes, deployments (process at N = 100 is 100 processes: refused by lss run).
DISTRIBUTED_SIZES = (6, 18, 100)
DISTRIBUTED_DEPLOYS = ("process", "hosts:2", "composed")
#: Sizes also run with a bag of the per-substructure streams (--record-streams).
DISTRIBUTED_STREAM_SIZES = (18,)
#: Rounds of the N = 18 rows (no bag, default bag, each deployment), interleaved so that each pair sees
#: the same load of the machine; the targets take medians over them (the rate moves from one run to the
#: next). In each round the run without a bag is made before and again after the runs with one, and each
#: bag is compared with the mean of the two, so that a drift of the machine's speed over the round cancels.
DISTRIBUTED_ROUNDS = 3
PAIRED_SIZE = 18
#: Simulated s of each deployment's runs: several wall seconds of stepping after start-up in each, so that
#: the recorder's start-up is a small part of the span measured (the faster deployments simulate longer).
DISTRIBUTED_T_END = {"process": 10.0, "hosts:2": 20.0, "composed": 40.0}


def _bench_plan(path: Path, n: int, t_end: float) -> None:
    path.write_text(
        "plan:\n"
        f"  name: bench{n}\n"
        f"  stages: [{', '.join('{type: truss_bay13, start: 0.0}' for _ in range(n))}]\n"
        f"  t_end: {t_end}\n"
        "  loads:\n    - {target: every, frame: tip, force: 0.05, start: 0.0, end: 1.0}\n"
        "  controller: {enabled: true}\n"
    )


def _bag_losses(bag: Path, n: int, steps: int, streams: bool = False) -> int | None:
    """Messages missing from the bag: /clock, /lss/plant/step (and, with ``streams``, every
    measurement topic) hold steps + 1."""
    import yaml

    try:
        meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    except (OSError, KeyError, TypeError, ValueError):
        return None
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    wanted = ["/clock", "/lss/plant/step"]
    wanted += [f"/lss/substructure_{i}/measurement" for i in range(1, n + 1)] if streams else []
    return sum(max(0, steps + 1 - counts.get(topic, 0)) for topic in wanted)


def _steady_state(out: Path) -> tuple[float, float, int] | None:
    """(start, end, steps) of the run after its first 10 % of steps: wall times (epoch s) and the steps
    between, from the plant's "end of run" line in the run's launch.log ("... (mean R: S steps in T s)")."""
    import re

    try:
        text = (out / "launch.log").read_text(errors="replace")
    except OSError:
        return None
    found = re.findall(
        r"\[(\d+\.\d+)\] \[lss\.plant\]: end of run at step .*\(mean \d+: (\d+) steps in ([\d.]+) s\)", text
    )
    if not found:
        return None
    end, steps, span = found[-1]
    return float(end) - float(span), float(end), int(steps)


def _run_sampled(cmd: list[str], log: Path, row: dict, timeout: float = 600.0) -> tuple[int | None, str]:
    """Run ``cmd`` (output to ``log``), sampling its process tree's CPU every 0.05 s into ``row["_sampler"]``.

    Returns (exit code or None on timeout, the last line of its output).
    """
    with open(log, "w") as handle:
        proc = subprocess.Popen(cmd, stdout=handle, stderr=subprocess.STDOUT, text=True)
        sampler = row["_sampler"] = TreeSampler(proc.pid)
        end = time.monotonic() + timeout
        code = None
        while time.monotonic() < end:
            sampler.sample()
            try:
                code = proc.wait(0.05)
                break
            except subprocess.TimeoutExpired:
                continue
        if code is None:
            proc.kill()
            proc.wait()
    lines = log.read_text(errors="replace").strip().splitlines()
    return code, lines[-1] if lines else "no output"


def distributed_rows(
    sizes=DISTRIBUTED_SIZES,
    deploys=DISTRIBUTED_DEPLOYS,
    database: str | None = None,
    t_end: dict | None = None,
    stream_sizes=DISTRIBUTED_STREAM_SIZES,
    rounds: int = DISTRIBUTED_ROUNDS,
) -> list[dict]:
    """``lss run`` of an N-substructure closed loop from t = 0, without and with a bag, per deployment.

    At the sizes of ``stream_sizes`` also with a bag that holds the loop's streams
    (``--record-streams``). At N = :data:`PAIRED_SIZE` the whole set of runs is made ``rounds``
    times, one round after the other (row ``round``: 0, 1, ...), and in each round the run without a bag
    once before and once after the runs with one. Each row: the plant's steps/s after
    start-up, the start-up time from ``lss run`` to step 0 and the wall time (all from the run's
    summary.json); with a bag, the messages it lacks; ``cpu``: the CPU each kind of process spent per
    step from step 0 to the last (:mod:`lss_cli.process_cpu`). ``t_end``: simulated s per deployment
    (default :data:`DISTRIBUTED_T_END`).
    """
    rows = []
    lss = [str(Path(sys.executable).with_name("lss"))]
    runs = []
    for n in sizes:
        for r in range(rounds if n == PAIRED_SIZE else 1):
            for deploy in deploys:
                bags = ((False, False), (True, False)) + (((True, True),) if n in stream_sizes else ())
                bags += ((False, False),) if n == PAIRED_SIZE else ()  # no bag again, after the bags
                runs += [(n, r, deploy, record, streams) for record, streams in bags]
    for n, round_, deploy, record, streams in runs:
        with tempfile.TemporaryDirectory(prefix="lss_bench_") as tmp:
            plan = Path(tmp) / f"bench{n}.yaml"
            simulated = (t_end or DISTRIBUTED_T_END).get(deploy, 10.0)
            _bench_plan(plan, n, simulated)
            out = Path(tmp) / "run"
            cmd = [*lss, "run", "--plan", str(plan), "--out", str(out), "--no-plots", "--deploy", deploy]
            cmd += [] if record else ["--no-record"]
            cmd += ["--record-streams"] if streams else []
            if database:
                cmd += ["--database", database]
            row = {"n": n, "deploy": deploy, "record": record, "streams": streams, "round": round_, "t_end": simulated}
            row.update(steps_per_s=None, startup_s=None)
            t0 = time.perf_counter()
            code, tail = _run_sampled(cmd, Path(tmp) / "lss_run.log", row)
            summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else {}
            row["steps_per_s"] = summary.get("steps_per_s")
            row["startup_s"] = summary.get("startup_s")
            if record and summary.get("steps") is not None:
                row["bag_lost_messages"] = _bag_losses(out / "bag", n, summary["steps"], streams)
            steady = _steady_state(out)
            row["cpu"] = stepping_cpu_per_step(row.pop("_sampler"), *(steady or (None, None, None)))
            row["mean_steps_per_s"] = steady[2] / (steady[1] - steady[0]) if steady else None
            if code is None:
                row["error"] = "lss run timed out after 600 s"
            elif code != 0 or row["steps_per_s"] is None:
                row["error"] = f"lss run exit {code}: {tail}"
            row["wall_s"] = time.perf_counter() - t0
            rows.append(row)
    return rows


def distributed_groups(rows) -> dict[tuple, list[dict]]:
    """The distributed rows by (n, deploy, record, streams), each group in the order of its rounds."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        key = (r["n"], r["deploy"], r.get("record", False), r.get("streams", False))
        groups.setdefault(key, []).append(r)
    return groups


def recording_slowdowns(plain, recorded) -> list[float]:
    """Per round with both kinds of run measured: 1 - steps/s with the bag / the mean steps/s of the
    round's runs without it (made before and after the bag, so that a drift over the round cancels)."""
    without: dict[int, list[float]] = {}
    for r in plain:
        if r.get("steps_per_s"):
            without.setdefault(r.get("round", 0), []).append(r["steps_per_s"])
    out = []
    for r in recorded:
        base, rate = without.get(r.get("round", 0)), r.get("steps_per_s")
        if base and rate:
            out.append(1.0 - rate / statistics.fmean(base))
    return out


def median_of(values):
    """The median of the values that are not None; None if there are none."""
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


#: The kilometre rows: built-in plan per N, the deployments, and the wall-time limit of each run (s).
KM_PLANS = {300: "km300", 1000: "km1000"}
KM_DEPLOYS = ("hosts:2", "composed")
KM_TIMEOUT_S = {300: 240.0, 1000: 420.0}
#: s given to lss run to end its graph after the SIGINT of a run over its limit, before its group is killed.
KM_END_GRACE_S = 30.0


def _run_until(cmd: list[str], log: Path, row: dict, timeout: float) -> tuple[int | None, str]:
    """Run ``cmd`` in a session of its own (output to ``log``) sampling its CPU, as :func:`_run_sampled`;
    past ``timeout`` s stop it with SIGINT as a user would (lss run ends its graph) and kill its
    process group if it has not ended :data:`KM_END_GRACE_S` later. Sets ``row["ending"]`` to how it
    ended. Returns (exit code or None when it was stopped, the last line of its output)."""
    with open(log, "w") as handle:
        proc = subprocess.Popen(cmd, stdout=handle, stderr=subprocess.STDOUT, text=True, start_new_session=True)
        sampler = row["_sampler"] = TreeSampler(proc.pid)

        def wait(seconds: float):
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                sampler.sample()
                try:
                    return proc.wait(0.05)
                except subprocess.TimeoutExpired:
                    continue
            return None

        code = wait(timeout)
        if code is None:
            t_stop = time.monotonic()
            with _suppress_gone():
                os.killpg(proc.pid, signal.SIGINT)
            ended = wait(KM_END_GRACE_S)
            if ended is None:
                with _suppress_gone():
                    os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
                row["ending"] = (
                    f"over {timeout:.0f} s: SIGINT, then SIGKILL of its process group {KM_END_GRACE_S:.0f} s later"
                )
            else:
                row["ending"] = (
                    f"over {timeout:.0f} s: SIGINT, lss run ended its graph in {time.monotonic() - t_stop:.1f} s "
                    f"(exit {ended})"
                )
        else:
            row["ending"] = f"exit {code}"
    lines = log.read_text(errors="replace").strip().splitlines()
    return code, lines[-1] if lines else "no output"


def _last_startup_line(log: Path) -> str | None:
    """The last start-up progress line lss run printed (``start-up: 412 of 1000 controllers up, 8.2 s``)."""
    try:
        lines = log.read_text(errors="replace").splitlines()
    except OSError:
        return None
    found = [line.strip() for line in lines if line.strip().startswith("start-up")]
    return found[-1] if found else None


def _suppress_gone():
    import contextlib

    return contextlib.suppress(ProcessLookupError, PermissionError)


def km_rows(
    sizes=tuple(KM_PLANS),
    deploys=KM_DEPLOYS,
    database: str | None = None,
    timeouts: dict | None = None,
    records=(False, True),
) -> list[dict]:
    """``lss run --plan km<N>`` in each deployment, without and with the default bag (``records``).

    Each row as :func:`distributed_rows`' (n, deploy, record, steps_per_s, mean_steps_per_s, startup_s,
    wall_s, bag_lost_messages, cpu) and ``plan``, ``timeout_s``, ``ending`` (how the run ended),
    ``step0`` (whether the lockstep got past step 0) and, for a run that did not end cleanly, ``error``:
    what happened, never a crash of the bench. ``timeouts``: wall-time limit per N (default
    :data:`KM_TIMEOUT_S`).
    """
    lss = [str(Path(sys.executable).with_name("lss"))]
    rows = []
    for n in sizes:
        for deploy in deploys:
            for record in records:
                limit = (timeouts or KM_TIMEOUT_S).get(n, max(KM_TIMEOUT_S.values()))
                with tempfile.TemporaryDirectory(prefix="lss_bench_km_") as tmp:
                    out = Path(tmp) / "run"
                    cmd = [*lss, "run", "--plan", KM_PLANS[n], "--out", str(out), "--no-plots", "--deploy", deploy]
                    cmd += [] if record else ["--no-record"]
                    if database:
                        cmd += ["--database", database]
                    row = {"n": n, "plan": KM_PLANS[n], "deploy": deploy, "record": record, "streams": False}
                    row.update(round=0, t_end=1.0, timeout_s=limit, steps_per_s=None, startup_s=None)
                    t0 = time.perf_counter()
                    code, tail = _run_until(cmd, Path(tmp) / "lss_run.log", row, limit)
                    row["wall_s"] = time.perf_counter() - t0
                    try:
                        summary = json.loads((out / "summary.json").read_text())
                    except (OSError, ValueError):
                        summary = {}
                    row["steps_per_s"] = summary.get("steps_per_s")
                    row["startup_s"] = summary.get("startup_s")
                    row["steps"] = summary.get("steps")
                    # Past step 0: the manager's start-up figure, or simulated time lss run's monitor saw go by.
                    row["step0"] = bool(summary.get("startup_s")) or (summary.get("t_end_s") or 0.0) > 0.0
                    if record and summary.get("steps") is not None:
                        row["bag_lost_messages"] = _bag_losses(out / "bag", n, summary["steps"])
                    steady = _steady_state(out)
                    row["cpu"] = stepping_cpu_per_step(row.pop("_sampler"), *(steady or (None, None, None)))
                    row["mean_steps_per_s"] = steady[2] / (steady[1] - steady[0]) if steady else None
                    row["startup_progress"] = summary.get("startup_progress") or _last_startup_line(
                        Path(tmp) / "lss_run.log"
                    )
                    if code is None:
                        reached = "after step 0" if row["step0"] else "before step 0"
                        seen = f"; {row['startup_progress']}" if row["startup_progress"] and not row["step0"] else ""
                        row["error"] = f"did not end within {limit:.0f} s ({reached}{seen}; last output: {tail})"
                    elif code != 0 or row["steps_per_s"] is None:
                        said = list(summary.get("failures") or []) + list(summary.get("degradations") or [])
                        row["error"] = f"lss run exit {code}: " + ("; ".join(said) if said else tail)
                    row["degradations"] = summary.get("degradations")
                    rows.append(row)
    return rows
