"""``lss bench``'s targets, table and plot, made from the rows of :mod:`lss_cli.bench_core` and
:mod:`lss_cli.bench_distributed`."""

from __future__ import annotations

import os

from lss_cli.bench_core import RHO_INF, H
from lss_cli.bench_distributed import DISTRIBUTED_T_END, distributed_groups, median_of, recording_slowdowns

#: Targets of issue 9 (ms, x, GiB), checked at the end of a run.
TARGET_STEP_MS_N18 = 0.1
TARGET_SPEEDUP_VS_OPENSEES_N18 = 30.0
TARGET_STEP_MS_N1000 = 10.0
TARGET_RSS_GIB_N1000 = 2.0
TARGET_APPEND_MS_N1000 = 5.0
TARGET_APPEND_FLATNESS = 2.0
TARGET_APPEND_VS_TDMA_N1000 = 100.0

#: Targets of issue 10 at N = 18 (steps/s after start-up, start-up s), N = 100 hosts:2, recording overhead.
TARGET_STEPS_PER_S = {"composed": 1000.0, "hosts:2": 600.0, "process": 200.0}
TARGET_STARTUP_S = {"composed": 3.0, "hosts:2": 5.0, "process": 10.0}
TARGET_STEPS_PER_S_N100_HOSTS2 = 100.0
TARGET_RECORDING_SLOWDOWN = 0.15

#: Issue 23 items 2-3, the kilometre rows in hosts:2: start-up to step 0 (s) and steps/s after it, per N;
#: with the default bag within TARGET_RECORDING_SLOWDOWN of the rate without.
TARGET_KM_STARTUP_S = {300: 10.0, 1000: 30.0}
TARGET_KM_STEPS_PER_S = {300: 200.0, 1000: 100.0}

#: Issue 22 item 11: the loop around the integrator costs at most the physics (loop / physics).
TARGET_LOOP_OVER_PHYSICS = 1.0
#: Issue 24: 64 c10 cases on the local cluster of 2 cores, throughput against serial (x), overhead per case (ms).
TARGET_CAMPAIGN_RATIO = 1.8
TARGET_CAMPAIGN_OVERHEAD_MS = 50.0


def check_targets(res: dict) -> list[dict]:
    out = []

    def add(name, value, limit, ok):
        out.append({"target": name, "value": value, "limit": limit, "holds": None if value is None else bool(ok)})

    n18 = next((r for r in res["per_step"] if r["n"] == 18), None)
    if n18:
        add("MDMA step at N=18 (ms)", n18["mdma_ms"], TARGET_STEP_MS_N18, n18["mdma_ms"] <= TARGET_STEP_MS_N18)
        sp = n18.get("opensees_over_mdma")
        add("speed-up vs OpenSeesPy at N=18 (x)", sp, TARGET_SPEEDUP_VS_OPENSEES_N18, sp and sp >= 30.0)
    big = next((r for r in res["mdma_scaling"] if r["n"] == 1000 and "error" not in r), None)
    if big:
        add("MDMA step at N=1000 (ms)", big["step_ms"], TARGET_STEP_MS_N1000, big["step_ms"] <= TARGET_STEP_MS_N1000)
        gib = big["peak_rss_mib"] / 1024
        add("peak RSS at N=1000 (GiB)", gib, TARGET_RSS_GIB_N1000, gib < TARGET_RSS_GIB_N1000)
    ap = {r["n"]: r for r in res["append"]}
    if 1000 in ap:
        a = ap[1000]["mdma_total_ms"]
        add("append at N=1000 (ms)", a, TARGET_APPEND_MS_N1000, a <= TARGET_APPEND_MS_N1000)
        if 10 in ap:
            ratio = a / ap[10]["mdma_total_ms"]
            add("append N=1000 / append N=10", ratio, TARGET_APPEND_FLATNESS, ratio <= TARGET_APPEND_FLATNESS)
            # The consistent re-initialisation is one full solve (O(N), like a step); the rest is the append proper.
            proper = [ap[k]["mdma_total_ms"] - ap[k]["mdma_reinitialization_ms"] for k in (1000, 10)]
            ratio = proper[0] / proper[1]
            add("  same without re-init", ratio, TARGET_APPEND_FLATNESS, ratio <= TARGET_APPEND_FLATNESS)
        tr = ap[1000].get("tdma_over_mdma")
        add("TDMA rebuild / append at N=1000", tr, TARGET_APPEND_VS_TDMA_N1000, tr and tr >= 100.0)
    for r in res.get("simulate_loop", []):
        v = r["loop_over_physics"]
        add(f"{r['plan']} simulate loop / physics", v, TARGET_LOOP_OVER_PHYSICS, v <= TARGET_LOOP_OVER_PHYSICS)
    for r in res.get("campaign", []):
        if r["cases"] >= 64:  # the target's size; --quick runs 8 short cases, a smoke test
            add("campaign throughput ratio (x)", r["ratio"], TARGET_CAMPAIGN_RATIO, r["ratio"] >= TARGET_CAMPAIGN_RATIO)
        v = r["overhead_ms"]
        add("campaign overhead per case (ms)", v, TARGET_CAMPAIGN_OVERHEAD_MS, v < TARGET_CAMPAIGN_OVERHEAD_MS)
    groups = distributed_groups(res.get("distributed", []))
    for deploy, limit in TARGET_STEPS_PER_S.items():
        runs = groups.get((18, deploy, False, False))
        if runs:
            v = median_of([r.get("steps_per_s") for r in runs])
            add(f"N=18 {deploy} steps/s", v, limit, v is not None and v >= limit)
            v = median_of([r.get("startup_s") for r in runs])
            add(
                f"N=18 {deploy} start-up (s)",
                v,
                TARGET_STARTUP_S[deploy],
                v is not None and v <= TARGET_STARTUP_S[deploy],
            )
        recorded = groups.get((18, deploy, True, False))
        slow = recording_slowdowns(runs or [], recorded or [])
        if slow:
            v = median_of(slow)
            add(f"N=18 {deploy} slowdown with a bag", v, TARGET_RECORDING_SLOWDOWN, v <= TARGET_RECORDING_SLOWDOWN)
            lost = [r.get("bag_lost_messages") for r in recorded]
            lost = None if None in lost else sum(lost)
            add(f"N=18 {deploy} bag lost messages", lost, 0, lost == 0)
    km = distributed_groups(res.get("distributed_km", []))
    for n, limit in TARGET_KM_STARTUP_S.items():
        plain = km.get((n, "hosts:2", False, False))
        if not plain:
            continue
        # A run that never reached step 0 misses the start-up target: its value is its time limit.
        v = median_of([r.get("startup_s") or (None if r.get("step0") else r.get("timeout_s")) for r in plain])
        add(f"N={n} hosts:2 start-up (s)", v, limit, v is not None and v <= limit)
        v = median_of([r.get("steps_per_s") for r in plain])
        add(f"N={n} hosts:2 steps/s", v, TARGET_KM_STEPS_PER_S[n], v is not None and v >= TARGET_KM_STEPS_PER_S[n])
        bagged = km.get((n, "hosts:2", True, False)) or []
        rate, base = median_of([r.get("steps_per_s") for r in bagged]), v
        if rate and base:
            slow = 1.0 - rate / base
            add(
                f"N={n} hosts:2 slowdown with a bag", slow, TARGET_RECORDING_SLOWDOWN, slow <= TARGET_RECORDING_SLOWDOWN
            )
    runs = groups.get((100, "hosts:2", False, False))
    if runs:
        v = median_of([r.get("steps_per_s") for r in runs])
        add(
            "N=100 hosts:2 steps/s",
            v,
            TARGET_STEPS_PER_S_N100_HOSTS2,
            v is not None and v >= TARGET_STEPS_PER_S_N100_HOSTS2,
        )
    return out


def _bag_kind(row: dict) -> str:
    """no, yes (the default bag) or +streams (--record-streams) for a distributed row."""
    return "+streams" if row.get("streams") else ("yes" if row.get("record") else "no")


def _f(x, fmt="{:.3f}"):
    return "-" if x is None else fmt.format(x)


def table_text(res: dict) -> str:
    lines = [f"lss bench ({'quick' if res['quick'] else 'full'}), h = {H} s, rho_inf = {RHO_INF}, {res['machine']}"]
    lines.append("")
    if res["per_step"]:  # --distributed-only measures none of the core tables
        lines.append("per step (ms, best of repeats)")
        lines.append(f"{'N':>5} {'MDMA':>9} {'TDMA':>9} {'OpenSeesPy':>11} {'TDMA/MDMA':>10} {'OpenSees/MDMA':>14}")
        for r in res["per_step"]:
            ops = _f(r.get("opensees_ms"), "{:.3f}") if r.get("opensees_ms") is not None else "n/a"
            lines.append(
                f"{r['n']:>5} {r['mdma_ms']:>9.4f} {r['tdma_ms']:>9.4f} {ops:>11} {r['tdma_over_mdma']:>9.1f}x "
                f"{_f(r.get('opensees_over_mdma'), '{:.1f}x'):>14}"
            )
            if r.get("opensees_note"):
                lines.append(f"      OpenSeesPy: {r['opensees_note']}")
            elif r.get("opensees_vs_mdma_rel_diff") is not None:
                lines.append(
                    f"      OpenSeesPy vs MDMA tip z (both from a = 0): {r['opensees_vs_mdma_rel_diff']:.1e} of peak"
                )
        lines.append("")
    if res["mdma_scaling"]:  # --distributed-only measures none of the core tables
        lines.append("MDMA against N (fresh process each)")
        lines.append(
            f"{'N':>5} {'DOF':>8} {'mult.':>6} {'km':>6} {'ms/step':>9} {'build+factor s':>15} {'peak RSS MiB':>13}"
        )
        for r in res["mdma_scaling"]:
            if "error" in r:
                lines.append(f"{r['n']:>5} failed: {r['error']}")
                continue
            lines.append(
                f"{r['n']:>5} {r['dof']:>8} {r['multipliers']:>6} {r['length_m'] / 1e3:>6.2f} {r['step_ms']:>9.3f} "
                f"{r['build_and_factor_s']:>15.3f} {r['peak_rss_mib']:>13.0f}"
            )
        lines.append("")
    if res["append"]:  # --distributed-only measures none of the core tables
        fetch = res["append"][0]["fetch_ms"]
        lines.append(f"append stage N (ms; database fetch {_f(fetch)} ms, not included)")
        lines.append(
            f"{'N':>5} {'block':>7} {'rows':>7} {'state':>7} {'factor':>7} {'re-init':>8} {'total':>8} "
            f"{'TDMA rebuild':>13} {'TDMA/MDMA':>10}"
        )
        for r in res["append"]:
            lines.append(
                f"{r['n']:>5} {r['mdma_block_ms']:>7.3f} {r['mdma_constraint_rows_ms']:>7.3f} {r['mdma_state_ms']:>7.3f} "
                f"{r['mdma_factor_extension_ms']:>7.3f} {r['mdma_reinitialization_ms']:>8.3f} {r['mdma_total_ms']:>8.3f} "
                f"{_f(r.get('tdma_rebuild_ms'), '{:.1f}'):>13} {_f(r.get('tdma_over_mdma'), '{:.0f}x'):>10}"
            )
        lines.append("")
    lines += _workflow_lines(res)
    simulated = {r["deploy"]: r["t_end"] for r in res["distributed"] if "t_end" in r} or DISTRIBUTED_T_END
    t_ends = ", ".join(f"{d} {t:g} s" for d, t in simulated.items())
    lines.append(f"distributed lockstep (lss run, closed loop from t = 0, simulated: {t_ends})")
    if not res["distributed"]:
        lines.append(f"  skipped ({res.get('distributed_note', '--quick')})")
    else:
        lines.append(
            f"{'N':>5} {'deploy':<9} {'bag':<8} {'rd':>2} {'steps/s':>8} {'mean':>6} {'start-up s':>11} {'wall s':>7} "
            f"{'bag lost':>9} {'CPU ms/step':>12} {'cores busy':>11}  CPU ms/step by process"
        )
    groups = distributed_groups(res["distributed"])
    for r in (r for group in groups.values() for r in group):
        lost = r.get("bag_lost_messages")
        cpu = r.get("cpu") or {}
        roles = ", ".join(f"{role} {ms:.2f}" for role, ms in (cpu.get("by_role") or {}).items() if ms >= 0.005)
        lines.append(
            f"{r['n']:>5} {r['deploy']:<9} {_bag_kind(r):<8} {r.get('round', 0) + 1:>2} "
            f"{_f(r['steps_per_s'], '{:.0f}'):>8} {_f(r.get('mean_steps_per_s'), '{:.0f}'):>6} "
            f"{_f(r.get('startup_s'), '{:.2f}'):>11} {r['wall_s']:>7.1f} "
            f"{'-' if lost is None else lost:>9} {_f(cpu.get('total_ms_per_step'), '{:.2f}'):>12} "
            f"{_f(cpu.get('cores_busy'), '{:.2f}'):>11}  {roles}  {r.get('error', '')}".rstrip()
        )
    for (n, deploy, record, streams), runs in groups.items():
        if record or streams or len(runs) < 2:
            continue
        rates = [r.get("steps_per_s") for r in runs]
        text = ", ".join(_f(v, "{:.0f}") for v in rates)
        line = f"  N={n} {deploy}: steps/s no bag {text} (median {_f(median_of(rates), '{:.0f}')})"
        bagged = groups.get((n, deploy, True, False), [])
        if bagged:
            rates = [r.get("steps_per_s") for r in bagged]
            text = ", ".join(_f(v, "{:.0f}") for v in rates)
            line += f"; default bag {text} (median {_f(median_of(rates), '{:.0f}')})"
            slow = recording_slowdowns(runs, bagged)
            if slow:
                text = ", ".join(f"{100 * v:.0f} %" for v in slow)
                line += f"; slowdown per round {text} (median {100 * median_of(slow):.0f} %)"
        lines.append(line)
    if res["distributed"]:
        lines.append(
            f"  rd: the round (N = 18 runs three rounds, one after the other, each with its no-bag run before "
            f"and after the bags; a round's slowdown compares its bag with the mean of the two). "
            f"bag: yes is lss run's default bag (/lss/plant/step, /clock, state, diagnostics, the live view), "
            f"+streams adds the loop's streams (--record-streams). "
            f"steps/s: the plant's median after its first 10 % of steps (its log); mean: the same span's mean. "
            f"CPU: user + system time of every process of the run (threads included) over that span, per step "
            f"(sampled from /proc every 0.05 s); this machine has {os.cpu_count()} cores: a run whose cores busy "
            f"is near that is bound by CPU"
        )
    lines += _km_lines(res)
    lines.append("")
    lines.append("targets")
    for t in res["targets"]:
        state = "n/a" if t["holds"] is None else ("holds" if t["holds"] else "MISSED")
        lines.append(f"  {t['target']:<38} {_f(t['value'], '{:.3f}'):>10}  (limit {t['limit']:g})  {state}")
    return "\n".join(lines)


def _km_lines(res: dict) -> list[str]:
    """The kilometre rows' table (none when they were not run)."""
    rows = res.get("distributed_km") or []
    if not rows:
        return []
    lines = [
        "",
        "kilometre rows (lss run --plan km<N>: N truss_bay13 at t = 0, W on the newest tip, controllers on, 1 s)",
        f"{'N':>5} {'deploy':<9} {'bag':<4} {'step 0':<6} {'start-up s':>11} {'steps/s':>8} {'mean':>6} "
        f"{'wall s':>7} {'bag lost':>9} {'CPU ms/step':>12} {'cores busy':>11}  ending",
    ]
    for r in rows:
        cpu = r.get("cpu") or {}
        lost = r.get("bag_lost_messages")
        lines.append(
            f"{r['n']:>5} {r['deploy']:<9} {_bag_kind(r):<4} {'yes' if r.get('step0') else 'no':<6} "
            f"{_f(r.get('startup_s'), '{:.2f}'):>11} {_f(r.get('steps_per_s'), '{:.0f}'):>8} "
            f"{_f(r.get('mean_steps_per_s'), '{:.0f}'):>6} {r['wall_s']:>7.1f} {'-' if lost is None else lost:>9} "
            f"{_f(cpu.get('total_ms_per_step'), '{:.2f}'):>12} {_f(cpu.get('cores_busy'), '{:.2f}'):>11}  "
            f"{r.get('ending', '')}"
        )
        if r.get("error"):
            lines.append(f"      {r['error']}")
    lines.append(
        "  step 0: whether the lockstep got past it; start-up: lss run to the lockstep's step 0 (summary.json); "
        "a run over its limit (timeout_s) is stopped with SIGINT as a user would, and its row says how it ended"
    )
    return lines


def _workflow_lines(res: dict) -> list[str]:
    """The simulate-loop, campaign and control-design tables (none when they were not run)."""
    lines = []
    if res.get("law_batch"):
        lines.append("control laws of n controllers (µs per evaluation of all n; equal U bit for bit)")
        lines.append(f"{'law':>13} {'n':>5} {'per node':>9} {'batch':>8} {'batch+gather':>13} {'speed-up':>9}")
        for r in res["law_batch"]:
            lines.append(
                f"{r['law']:>13} {r['n']:>5} {r['per_node_us']:>9.1f} {r['batch_us']:>8.1f} "
                f"{r['batch_from_arrays_us']:>13.1f} {r['speedup']:>8.1f}x"
            )
        lines.append("")
    if res.get("simulate_loop"):
        lines.append("simulate loop (ms per step, best of repeats; physics: the integrator's steps alone)")
        lines.append(
            f"{'plan':>6} {'N':>4} {'loop':<7} {'simulate':>9} {'physics':>8} {'loop':>8} {'loop/physics':>13}"
        )
        for r in res["simulate_loop"]:
            kind = "closed" if r["closed_loop"] else "open"
            lines.append(
                f"{r['plan']:>6} {r['n']:>4} {kind:<7} {r['simulate_ms']:>9.4f} {r['physics_ms']:>8.4f} "
                f"{r['loop_ms']:>8.4f} {r['loop_over_physics']:>12.2f}x"
            )
        lines.append("")
    for r in res.get("campaign", []):
        lines.append(
            f"campaign ({r['command']}: {r['cases']} c10 cases, t_end {r['t_end']:g} s, {r['workers']} local workers)"
        )
        lines.append(
            f"  serial {r['serial_s']:.2f} s ({r['serial_case_ms']:.0f} ms per case) | local cluster "
            f"{r['cluster_s']:.2f} s ({r['cluster_case_ms']:.0f} ms per case on its worker) | throughput ratio "
            f"{r['ratio']:.2f}x | overhead {r['overhead_ms']:.1f} ms per case"
        )
        lines.append(
            f"  CPU per case: serial {r['serial_cpu_ms']:.0f} ms, workers {r['cluster_cpu_ms']:.0f} ms; this "
            f"process {r['main_cpu_s']:.2f} s during the cluster run; load average "
            + ", ".join(f"{x:.2f}" for x in r["load"])
        )
        lines.append("")
    for key, title in (("linear", "control design"), ("figures", "figures of 1000 substructures")):
        if res.get(key):
            lines.append(f"{title} (a fresh process each)")
            for r in res[key]:
                state = f"  failed: {r['error']}" if r.get("error") else ""
                lines.append(
                    f"  {r['command']:<60} {r['wall_s']:>7.2f} s {_f(r['peak_rss_mib'], '{:.0f}'):>8} MiB{state}"
                )
            lines.append("")
    return lines


def write_plot(res: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 5))
    scal = [r for r in res["mdma_scaling"] if "error" not in r]
    ps = res["per_step"]
    mdma_step: dict[int, float] = {}
    for n, ms in [(r["n"], r["mdma_ms"]) for r in ps] + [(r["n"], r["step_ms"]) for r in scal]:
        mdma_step[n] = min(ms, mdma_step.get(n, ms))  # N = 18 is measured in both groups
    series = [
        ("MDMA step", list(mdma_step.items()), "o-"),
        ("TDMA step", [(r["n"], r["tdma_ms"]) for r in ps], "s-"),
        ("OpenSeesPy step", [(r["n"], r["opensees_ms"]) for r in ps if r.get("opensees_ms") is not None], "^-"),
        ("MDMA append (incl. re-init)", [(r["n"], r["mdma_total_ms"]) for r in res["append"]], "o--"),
        (
            "MDMA append without re-init",
            [(r["n"], r["mdma_total_ms"] - r["mdma_reinitialization_ms"]) for r in res["append"]],
            "o:",
        ),
        (
            "TDMA rebuild",
            [(r["n"], r["tdma_rebuild_ms"]) for r in res["append"] if r.get("tdma_rebuild_ms") is not None],
            "s--",
        ),
    ]
    for label, pts, style in series:
        if pts:
            xs, ys = zip(*sorted(pts))
            ax.plot(xs, ys, style, label=label)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("substructures N")
    ax.set_ylabel("wall time (ms)")
    ax.set_title(f"cost against N (h = {H} s, one BLAS thread)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
