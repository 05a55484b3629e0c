#!/usr/bin/env python3
"""Steps/s and CPU of ``lss run`` at several git revisions, alternated, on this machine.

Usage::

    .venv/bin/python tools/measure_throughput.py REV [REV ...] [--rounds 2] [--plan assembly10]
        [--domain 15] [--work /tmp/H5/throughput] [--lock /tmp/lss-heavy.lock] [-- LSS_RUN_ARGS...]

Everything after ``--`` is passed to ``lss run`` (e.g. ``-- --t-end 30``).

Each revision is checked out once as a git worktree (``WORK/wt-<sha>``); a round runs
``lss run --plan PLAN --no-plots`` once per revision, in the order given, so a drift of the
machine's load reaches every revision alike. A revision's code really runs: PYTHONPATH
names the worktree's package folders (lss_core, lss_ros, controller_nodes, sim_node,
lss_tools) before the venv's editable installs, and every node process inherits it (the
venv's node executables only import their module); the run is started in the worktree, so
its launch files and plans are the revision's too. The venv's lss_msgs stays: a revision
whose messages differ from the venv's may not run.

Each run holds ``--lock`` (flock) while it runs. Per run it prints the plant's steps/s after
start-up and the start-up (from the run's summary.json), the wall s, the CPU s (user + sys)
of lss run and every process under it (getrusage of the reaped children), and the CPU s the
rest of the machine used meanwhile (/proc/stat busy time minus the run's): a run that shared
the 2 cores with other work says so. At the end: per revision the median steps/s and CPU ms
per step (the whole run's CPU, start-up and shutdown included, over its steps: a short run's is mostly
start-up). Numbers are measured, never estimated; an lss run that fails is reported with its
exit status and its log path.

ROS_DOMAIN_ID is ``--domain`` and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST for every run.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VENV_LSS = ROOT / ".venv" / "bin" / "lss"
PACKAGE_DIRS = ("lss_core", "lss_ros", "controller_nodes", "sim_node", "lss_tools")


def busy_cpu_s() -> float:
    """The machine's busy CPU s so far (user, nice, system, irq, softirq of /proc/stat's cpu line)."""
    fields = Path("/proc/stat").read_text().splitlines()[0].split()[1:]
    user, nice, system, _idle, _iowait, irq, softirq = (int(x) for x in fields[:7])
    return (user + nice + system + irq + softirq) / os.sysconf("SC_CLK_TCK")


def worktree(rev: str, work: Path) -> tuple[str, Path]:
    """(short sha, path) of a detached worktree of ``rev`` under ``work``, made if missing."""
    sha = subprocess.check_output(["git", "-C", str(ROOT), "rev-parse", "--short", rev], text=True).strip()
    path = work / f"wt-{sha}"
    if not path.exists():
        subprocess.check_call(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(path), sha])
    return sha, path


def run_once(sha: str, tree: Path, out: Path, args) -> dict:
    """One locked ``lss run`` of ``tree``'s code; its summary numbers and CPU."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(str(tree / d) for d in PACKAGE_DIRS)
    env["ROS_DOMAIN_ID"] = str(args.domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    log = out.with_suffix(".log")
    cmd = [str(VENV_LSS), "run", "--plan", args.plan, "--out", str(out), "--no-plots", *args.lss_args]
    with open(args.lock, "a") as lock, open(log, "w") as log_file:
        import fcntl

        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            busy0, t0 = busy_cpu_s(), time.monotonic()
            code = subprocess.call(cmd, cwd=tree, env=env, stdout=log_file, stderr=subprocess.STDOUT)
            wall, busy = time.monotonic() - t0, busy_cpu_s() - busy0
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    row = {
        "rev": sha,
        "exit": code,
        "wall_s": wall,
        "cpu_s": cpu,
        "others_cpu_s": max(0.0, busy - cpu),
        "log": str(log),
    }
    summary = out / "summary.json"
    if summary.exists():
        s = json.loads(summary.read_text())
        row.update(steps_per_s=s.get("steps_per_s"), startup_s=s.get("startup_s"), steps=s.get("steps"))
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("revs", nargs="+", help="git revisions (sha, tag, HEAD~3, ...)")
    parser.add_argument("--rounds", type=int, default=2, help="runs of each revision, alternated (default 2)")
    parser.add_argument("--plan", default="assembly10", help="the plan lss run runs (default assembly10)")
    parser.add_argument("--domain", type=int, default=15, help="ROS_DOMAIN_ID of the runs (default 15)")
    parser.add_argument("--work", type=Path, default=Path("/tmp/H5/throughput"), help="worktrees and run folders")
    parser.add_argument("--lock", default="/tmp/lss-heavy.lock", help="the shared lock each run holds")
    argv = list(sys.argv[1:] if argv is None else argv)
    cut = argv.index("--") if "--" in argv else len(argv)
    args = parser.parse_args(argv[:cut])
    args.lss_args = argv[cut + 1 :]  # after --: more lss run arguments
    if args.rounds < 1:
        parser.error(f"--rounds {args.rounds}: must be at least 1")
    args.work.mkdir(parents=True, exist_ok=True)
    trees = [worktree(rev, args.work) for rev in args.revs]
    rows = []
    for rnd in range(args.rounds):
        for sha, tree in trees:
            out = args.work / f"run-{sha}-{rnd + 1}"
            row = run_once(sha, tree, out, args)
            rows.append(row)
            rate = row.get("steps_per_s")
            print(
                f"round {rnd + 1} {sha}: exit {row['exit']}, {rate if rate is not None else '?'} steps/s after a "
                f"start-up of {row.get('startup_s') or float('nan'):.2f} s, wall {row['wall_s']:.1f} s, "
                f"CPU {row['cpu_s']:.1f} s (the rest of the machine {row['others_cpu_s']:.1f} s) -> {out}",
                flush=True,
            )
    print("revision  median steps/s  median CPU ms/step  runs")
    for sha, _ in trees:
        mine = [r for r in rows if r["rev"] == sha and r["exit"] == 0 and r.get("steps_per_s")]
        if not mine:
            print(f"{sha}  no run ended with exit 0 (logs: {', '.join(r['log'] for r in rows if r['rev'] == sha)})")
            continue
        per_step = [1000 * r["cpu_s"] / r["steps"] for r in mine if r.get("steps")]
        cpu = f"{statistics.median(per_step):.2f}" if per_step else "?"
        print(f"{sha}  {statistics.median(r['steps_per_s'] for r in mine):14.0f}  {cpu:>18}  {len(mine)}")
    return 0 if all(r["exit"] == 0 for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
