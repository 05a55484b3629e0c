"""The end of ``lss run``: the summary (the manager's, completed with what lss run saw), its lines on the
terminal, every degradation named, the bag's state and the exit status."""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import signal
import sys
from pathlib import Path

from lss_cli.run_monitor import counters_of
from lss_cli.run_options import deploy_text
from lss_cli.summary_lists import lost_events_text, numbers_text, settling_times_text, start_times_text


def bag_state(bag: Path) -> str | None:
    """None if the bag is complete, else what is wrong with it."""
    try:
        return _bag_problem(bag)
    except Exception as exc:  # the summary must come whatever the bag holds
        return f"could not be checked ({type(exc).__name__}: {exc})"


def bag_missing(bag: Path) -> list:
    """The messages the run's recorder knows it missed (metadata.yaml's custom_data, :mod:`lss_bag.gaps`)."""
    import yaml

    from lss_bag.gaps import MISSING_KEY, parse_report

    try:
        info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        return parse_report((info.get("custom_data") or {}).get(MISSING_KEY))
    except Exception:  # no bag, or one without the report: nothing known to be missing
        return []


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


def attack_of(
    counters: dict, plant_values: dict, foreign_writers, forged_diagnostics: int = 0, manager_refused=None
) -> dict | None:
    """What a peer without the run's key did (None: nothing seen): the forged messages the plant refused,
    per channel (``rejected_unauthenticated_<i>``: control topic i, 0 the hosts' batches), those the
    manager refused (``manager_refused``: its summary's ``refused_by_manager``, channel in words -> count,
    e.g. forged controller-host announcements), the run channels the plant saw a foreign writer on, and
    the statuses on /diagnostics that claimed to be the plant's and did not verify
    (``forged_diagnostics``, counted by lss run's monitor, which dropped them)."""
    total = counters.get("rejected_unauthenticated", 0) or 0
    per = {}
    for key, value in sorted(plant_values.items(), key=lambda kv: kv[0]):
        index = key.removeprefix("rejected_unauthenticated_")
        if key != index and index.isdigit() and str(value).isdigit() and int(value):
            per["host batches" if index == "0" else f"control topic {index}"] = int(value)
    for channel, value in sorted((manager_refused or {}).items()):
        if isinstance(value, int) and not isinstance(value, bool) and value > 0:
            per[f"{channel} (manager)"] = value
            total += value
    foreign = sorted(foreign_writers or ())
    forged = int(forged_diagnostics or 0)
    if not total and not foreign and not forged:
        return None
    return {
        "rejected_unauthenticated": total,
        "rejected_per_channel": per,
        "foreign_writers": foreign,
        "forged_diagnostics": forged,
    }


def attack_line(attack: dict) -> str:
    parts = []
    if attack["rejected_unauthenticated"]:
        per = ", ".join(f"{k}: {v}" for k, v in attack["rejected_per_channel"].items())
        parts.append(f"{attack['rejected_unauthenticated']} forged messages refused" + (f" ({per})" if per else ""))
    if attack["foreign_writers"]:
        parts.append(f"foreign writers on {', '.join(attack['foreign_writers'])}")
    forged = attack.get("forged_diagnostics") or 0
    if forged:
        parts.append(f"{forged} forged /diagnostics status{'es' if forged != 1 else ''} of the plant dropped")
    return "under attack by a peer without the run's key: " + "; ".join(parts)


def degradations(
    summary: dict,
    monitor_counters: dict,
    lost_events: dict,
    ever_lost,
    bag_problem,
    bag,
    free_running: bool = False,
    attack: dict | None = None,
) -> list:
    """Every way the run was not clean, one line each (also stored in the summary).

    A free-running plant does not wait for its controllers, so commands that
    arrive after their step (``rejected_stale``) are its normal course there.
    During an attack (``attack``: :func:`attack_of`) the forged messages are its own line, and the
    timeouts and lost controllers are said to have come during it.
    """
    out = []
    during = " during an attack" if attack else ""
    if attack:
        out.append(attack_line(attack))
    timeouts = monitor_counters.get("timeouts", 0)
    if timeouts:
        per = lost_events_text(lost_events)
        out.append(
            f"{timeouts} command timeouts{during} replaced by the timeout policy"
            + (f" (controllers {per})" if per else "")
        )
    if ever_lost:
        out.append(f"lost controllers{during} (substituted by the timeout policy): {numbers_text(ever_lost)}")
    rejected = {
        k: v
        for k, v in monitor_counters.items()
        if k.startswith("rejected_")
        and v
        and not (free_running and k == "rejected_stale")
        and not (attack and k == "rejected_unauthenticated")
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


#: The plant's end message of a stop requested from it (sim_node.plant_node: "stopped by request at step k").
_STOPPED = re.compile(r"^stopped by request at step (\d+)$")


def deploy_label(args, summary: dict) -> str:
    """The deployment that ran (the manager's ``deploy``: ``hosts:5`` when ``hosts:9`` had 5 substructures to
    place), with what was asked when that differs."""
    asked = deploy_text(args)
    ran = summary.get("deploy") or asked
    return ran if ran == asked else f"{ran}, asked for {asked}"


def live_switches(switches, swaps) -> list:
    """The laws installed during the run that the plan's swaps (the manager's ``swaps``) did not ask for."""
    scripted = {(s.get("substructure"), s.get("law"), s.get("step")) for s in swaps or [] if s.get("ok")}
    return [s for s in switches if (s["substructure"], s["law"], s["step"]) not in scripted]


def stopped_step(summary: dict, plant_end: str | None) -> int | None:
    """The step a requested stop ended the run at (the plant's or the manager's stop), None if none did."""
    m = _STOPPED.match(plant_end or "")
    if m:
        return int(m.group(1))
    if summary.get("end_reason") == "stopped by request":
        return summary.get("steps")
    return None


def _int_or_none(value):
    try:
        return int(value)
    except (TypeError, ValueError):
        return None


def _float_or_none(value):
    """``value`` as a finite float (a status value such as "1798076884.011582"), None for "-", "" or junk."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def say(text: str, stream=None) -> None:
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


def _speed(factor: float) -> str:
    """A real-time factor: one decimal from 1 on (3.9), two significant digits below it (0.048, not 0.0)."""
    return f"{factor:.1f}" if factor >= 1.0 or factor == 0.0 else f"{factor:.2g}"


def _planned_steps(plan) -> int:
    return round(plan.t_end / plan.h)


def _changes(summary: dict, plan, free_running: bool) -> list:
    """One line per thing that changed the run while it went: the mode, live switches, pauses, a stop."""
    out = []
    if free_running:
        stale, steps = summary.get("stale_command_steps"), summary.get("steps")
        out.append(
            "free-running (not lockstep, not deterministic): "
            + (
                f"{stale} of {_fmt(steps, 'd')} steps used a command older than the step"
                if stale is not None
                else "how many steps used a command older than the step is unknown (the plant does not count it)"
            )
        )
    for s in summary.get("live_switches") or []:
        out.append(f"live switch (not in the plan): controller {s['substructure']} to {s['law']} from step {s['step']}")
    for p in summary.get("pauses") or []:
        resumed = p.get("resumed_at_step")
        out.append(
            f"paused at step {_fmt(p.get('step'), 'd')}"
            + (
                f", resumed at step {resumed}"
                + (f" after about {p['wall_s']:.0f} s" if p.get("wall_s") is not None else "")
                if resumed is not None
                else ", not resumed"
            )
        )
    if summary.get("stopped_at_step") is not None:
        out.append(f"stopped at step {summary['stopped_at_step']} of {_planned_steps(plan)} by request")
    return out


def _verdict(summary: dict, plan, exit_code: int, free_running: bool) -> str:
    """The summary's last line."""
    if exit_code != 0:
        return f"not a clean run: exit code {exit_code}"
    if summary["clean"]:
        return "clean run" + (f" (paused {len(summary['pauses'])}x, lockstep kept)" if summary["pauses"] else "")
    if summary.get("stopped_at_step") is not None:
        return f"stopped at step {summary['stopped_at_step']} of {_planned_steps(plan)}: no failure, not a whole run"
    if free_running:
        return "free-running run without failures (not a clean lockstep run: not equal to the offline loop)"
    n = len(summary.get("live_switches") or [])
    return f"run without failures, changed live ({n} law switch{'es' if n != 1 else ''}): not the plan's offline loop"


def _free_bytes(path: Path) -> int | None:
    try:
        st = os.statvfs(path)
    except OSError:
        return None
    return st.f_bavail * st.f_frsize


def report(args, plan, out, bag, summary_path, code, received, monitor, wall, db_path) -> int:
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
    # Start-up ends when the lockstep's step 0 is complete (the plant's step 1: every controller answered);
    # a manager that does not say when falls back to the plant's first publication of step 0.
    step0 = summary.get("lockstep_wall_time") or summary.get("step0_wall_time")
    if not step0:
        # No manager's summary (the run was interrupted): the plant's status says when its step 1 went out.
        step0 = _float_or_none(((monitor.plant if monitor is not None else None) or {}).get("lockstep_wall_time"))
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
    missing = [] if args.no_record else bag_missing(bag)
    summary["bag_missing_messages"] = None if args.no_record else sum(int(r.get("missing", 0) or 0) for r in missing)
    summary["timeouts"] = counters.get("timeouts")
    summary["rejected"] = {k: v for k, v in counters.items() if k.startswith("rejected_")}
    summary["lost_controllers"] = sorted(ever_lost)
    summary["lost_per_substructure"] = {str(k): v for k, v in sorted(lost_events.items())}
    per = monitor.per_substructure() if monitor is not None else {}
    summary["counters_per_substructure"] = {str(k): v for k, v in per.items()}
    summary["deploy_asked"] = deploy_text(args)
    summary["deploy"] = summary.get("deploy") or deploy_text(args)
    free_running = args.free_running is not None
    summary["mode"] = "free_running" if free_running else "lockstep"
    plant_values = (monitor.plant if monitor is not None else None) or summary.get("plant_status") or {}
    # Free-running: the steps that applied a command older than the step (the plant's count), None unknown.
    summary["stale_command_steps"] = _int_or_none(plant_values.get("stale_command_steps")) if free_running else 0
    switches = list(getattr(monitor, "switches", []) or [])
    summary["live_switches"] = live_switches(switches, summary.get("swaps"))
    summary["pauses"] = list(getattr(monitor, "pauses", []) or [])
    plant_end = getattr(monitor, "plant_end", None)
    stopped = stopped_step(summary, plant_end) if finished else None
    summary["stopped_at_step"] = stopped
    summary["forged_diagnostics"] = int(getattr(monitor, "forged_diagnostics", 0) or 0)
    summary["attack"] = attack_of(
        counters,
        plant_values,
        getattr(monitor, "foreign_writers", None),
        summary["forged_diagnostics"],
        summary.get("refused_by_manager") if isinstance(summary.get("refused_by_manager"), dict) else None,
    )
    degraded = degradations(
        summary,
        counters,
        lost_events,
        ever_lost,
        bag_problem,
        bag,
        free_running=free_running,
        attack=summary["attack"],
    )
    if missing:
        n = summary["bag_missing_messages"]
        degraded.append(
            f"the bag misses {n} message{'s' if n != 1 else ''} the recorder knows of, on "
            f"{', '.join(r.get('topic', '?') for r in missing)} (`lss bag info {bag}`)"
        )
    if monitor is not None and not counters:
        degraded.append("no diagnostics from the plant were received: timeouts and rejections unknown")
    failures = list(problems)
    if interrupted:
        failures.append(f"interrupted by {interrupted}: the run was stopped at t = {t_end or 0:g} s")
    elif not finished:
        failures.append(f"the run did not finish (the launcher exited with {code})")
    elif code != 0 and not (stopped is not None and summary.get("end_reason") in ("the plant is gone", None)):
        # (A plant stopped by request falls silent: the manager takes it for gone, which it is not.)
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
    # Clean: the plan's lockstep run, whole and unchanged (equal to the offline loop). A free-running
    # run, a live law switch or a stop can exit 0 (nothing failed) but is not that.
    as_planned = not free_running and not summary["live_switches"] and stopped is None
    summary["clean"] = exit_code == 0 and as_planned
    summary["exit_code"] = exit_code
    summary["interrupted"] = interrupted
    summary["failures"] = failures
    summary["degradations"] = degraded
    progress = getattr(monitor, "startup_progress", None)
    if summary["startup_s"] is None and not (t_end or 0.0) > 0.0 and progress:  # never stepped: how far it got
        summary["startup_progress"] = progress
    try:
        summary_path.write_text(json.dumps(summary, indent=2) + "\n")
    except OSError as exc:
        failures.append(f"could not write {summary_path}: {exc.strerror or exc}")
    if summary.get("partial"):
        say(
            f"{plan.name} ({deploy_label(args, summary)}), partial: {summary['stages'] or 0}/{len(plan.stages)} substructures, "
            f"t = 0 .. {t_end or 0:g} s, {summary['steps'] or 0} steps"
        )
    else:
        settle = settling_times_text(summary.get("settling_times_s") or [], rule=plan.stage_end is not None)
        say(
            f"{summary.get('plan')} ({deploy_label(args, summary)}): {summary.get('stages')} substructures, "
            f"t = 0 .. {_fmt(t_end, 'g')} s, {_fmt(summary['steps'], 'd')} steps"
        )
        say(f"  stage start times (s): {start_times_text(summary.get('stage_start_times_s') or [])}")
        say(f"  settling times (s):    {settle}")
        say(
            f"  peak control force {_fmt(summary.get('peak_control_force_n'), '.6g')} N, "
            f"peak |y| {_fmt(summary.get('peak_y_m'), '.6g')} m"
        )
    say(
        f"  wall {wall:.2f} s, real-time factor {_speed(summary['real_time_factor'] or 0.0)}, start-up to step 0 "
        f"{_fmt(summary['startup_s'], '.2f')} s, {_fmt(summary['steps_per_s'], '.0f')} steps/s after start-up "
        f"-> {out}"
    )
    if summary.get("startup_progress"):
        say(f"  start-up did not reach step 0: {summary['startup_progress']}")
    for line in _changes(summary, plan, free_running):
        say(f"  {line}")
    for line in failures:
        say(f"  FAILED: {line}")
    if failures and not interrupted:
        for line in _tail(out / "launch.log"):
            say(f"    | {line}")
    for line in degraded:
        say(f"  DEGRADED: {line}")
    say("  " + _verdict(summary, plan, exit_code, free_running))
    if exit_code == 0 and not args.no_record and not args.no_plots:
        from lss_cli import main as lss_main

        plotted = lss_main.main(["plot", str(out), "--out", str(out / "plots"), "--database", str(db_path)])
        if plotted == 128 + signal.SIGINT:  # Ctrl-C while plotting: the user ended lss run
            say(f"  interrupted while plotting: {out / 'plots'} is incomplete (`lss plot {out}` draws them again)")
            return plotted
        if plotted:
            say(f"  the figures failed (lss plot exited with {plotted}): the run itself is as said above")
    return exit_code
