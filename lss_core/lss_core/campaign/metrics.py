"""Per-case metrics of a finished run: one row of the campaign's results table.

All from the sampled outputs of :class:`~lss_core.dynamics.simulation.SimulationResult`
(NaN columns, substructures not yet attached, left out):

- ``peak_tip_m``: max |tip_z| over steps and substructures, m;
- ``peak_u_N``, ``rms_u_N``: max |U| and the RMS of U over every present (step, substructure), N;
- ``settling_s``: per stage (list, one per substructure), the time from the stage's start to the
  moment from which every present |y_i| stays below the threshold to the stage's end, s; NaN when it
  never does. With a ``settled`` stage-end rule these are the rule's own settling times (its threshold);
  otherwise the campaign's ``metrics.settle_threshold`` on the stage's window (from its start step to
  the next distinct start step, or to the end of the run);
- ``settling_worst_s``: the largest of them (NaN if any stage did not settle), ``unsettled_stages``;
- ``saturated_commands``, ``substituted_commands``: clipped to u_max / replaced by the timeout policy;
- ``max_constraint_residual_m``: max |Φ q|, m; ``stages_assembled``, ``t_end_s`` (simulated end, s);
- ``final_kinetic_J``, ``final_strain_J``, ``final_energy_J``: the structure's mechanical energy
  in its state at the end of the run (:func:`mechanical_energy`), J.
"""

from __future__ import annotations

import math

import numpy as np

#: The metric columns, in table order, and their units.
METRICS = {
    "peak_tip_m": "m",
    "peak_u_N": "N",
    "rms_u_N": "N",
    "settling_worst_s": "s",
    "unsettled_stages": "-",
    "saturated_commands": "-",
    "substituted_commands": "-",
    "max_constraint_residual_m": "m",
    "stages_assembled": "-",
    "t_end_s": "s",
    "final_kinetic_J": "J",
    "final_strain_J": "J",
    "final_energy_J": "J",
}
#: What each metric column holds (the unit is :data:`METRICS`').
DESCRIPTIONS = {
    "peak_tip_m": "max \\|tip z\\| over the steps and the present substructures",
    "peak_u_N": "max \\|U\\| over every present step and substructure",
    "rms_u_N": "RMS of U over every present step and substructure",
    "settling_worst_s": "the largest of settling_s (NaN if a stage never settled)",
    "unsettled_stages": "stages that never settled",
    "saturated_commands": "U clipped to the plan's u_max",
    "substituted_commands": "non-finite U replaced by the timeout policy",
    "max_constraint_residual_m": "max ‖Φq‖ over the steps",
    "stages_assembled": "substructures assembled by the end",
    "t_end_s": "simulated end",
    "final_kinetic_J": "½ q̇ᵀMq̇ of the structure at the end",
    "final_strain_J": "½ qᵀKq of the structure at the end",
    "final_energy_J": "their sum: the mechanical energy at the end",
}

#: Every column of ``DIR/results.parquet`` in order: (name, unit, what). ``<path>``: one column per
#: varied path (``stages[*]`` expanded per instance).
RESULT_COLUMNS = (
    ("id", "-", "the case: the first 16 hex digits of the SHA-256 of its resolved plan (with its run options)"),
    ("index", "-", "position in the campaign's order (the base plan's case is 0)"),
    ("base", "-", "the base plan's case (bool)"),
    ("sample", "-", "the draw, 0 .. samples - 1, with distributions (else null)"),
    ("seed", "-", "the seed of the case's draws"),
    ("status", "-", "ok or failed"),
    ("error", "-", "why the case failed (empty when ok)"),
    ("wall_s", "s", "wall time of the case on its worker"),
    ("cpu_s", "s", "CPU time of the thread that ran it (wall_s - cpu_s: time it waited for a core)"),
    ("worker", "-", "host:pid of the worker that ran it"),
    ("param:<path>", "the field's", "the value read back from the case's plan and models"),
    ("requested:<path>", "the field's", "the value set (null for the base plan's case)"),
    *((name, unit, DESCRIPTIONS[name]) for name, unit in METRICS.items()),
    (
        "settling_s",
        "s",
        "per stage (a list): from its start until every \\|y_i\\| stays below the threshold "
        "to the stage's end (NaN: never)",
    ),
)


def results_table_markdown() -> str:
    """The columns of ``results.parquet`` as a Markdown table (column, unit, what)."""
    rows = [f"| `{name}` | {unit} | {what} |" for name, unit, what in RESULT_COLUMNS]
    return "\n".join(["| column | unit | what |", "|---|---|---|", *rows]) + "\n"


#: Metrics where smaller is better (the report ranks by one of them).
SMALLER_IS_BETTER = ("peak_tip_m", "peak_u_N", "rms_u_N", "settling_worst_s", "saturated_commands")


def mechanical_energy(sim) -> tuple[float, float]:
    """(kinetic, strain) energy of a :class:`~lss_core.dynamics.simulation.StructureSimulator` now, J.

    ``½ q̇ᵀ M q̇`` and ``½ qᵀ K q`` of the present structure: with MDMA the sum over the
    substructure blocks (each block's own M of the run's mass kind and K̄, on its slice of q
    and q̇; the joints' Lagrange multipliers do no work once Φ q = 0), with TDMA the merged
    model's M and K on its reduced q and q̇.
    """
    integ = sim.integrator
    q, v = integ.q, integ.v
    if sim.method == "mdma":
        kind = integ.structure.mass_kind
        kinetic = strain = 0.0
        for block in integ.structure.blocks:
            s = block.dofs
            kinetic += 0.5 * float(v[s] @ (block.model.mass_matrix(kind) @ v[s]))
            strain += 0.5 * float(q[s] @ (block.model.stiffness @ q[s]))
        return kinetic, strain
    return 0.5 * float(v @ (integ.mass @ v)), 0.5 * float(q @ (integ.stiffness @ q))


def _nanmax_abs(a: np.ndarray) -> float:
    finite = a[~np.isnan(a)]
    return float(np.max(np.abs(finite))) if finite.size else 0.0


def stage_settling_times(result, threshold: float) -> list[float]:
    """Settling time (s) of each stage from the outputs (see the module docstring), NaN if unsettled."""
    t, y = result.t, result.y
    starts = np.asarray(result.stage_start_step, dtype=np.int64)
    n_rows = t.size
    assembled = int(result.meta.get("stages_assembled", starts.size))
    distinct = sorted({int(s) for s in starts[:assembled] if s < n_rows})
    window_value = {}
    for k, s in enumerate(distinct):
        end = distinct[k + 1] if k + 1 < len(distinct) else n_rows
        block = np.abs(y[s:end])
        with np.errstate(invalid="ignore"):
            loud = np.any(np.nan_to_num(block, nan=0.0) >= threshold, axis=1)
        if not loud.any():
            window_value[s] = 0.0
            continue
        last = int(np.flatnonzero(loud)[-1])
        window_value[s] = math.nan if s + last >= end - 1 else float(t[s + last + 1] - t[s])
    return [window_value.get(int(s), math.nan) if i < assembled else math.nan for i, s in enumerate(starts)]


def case_metrics(plan, result, settle_threshold: float, energy: tuple[float, float] | None = None) -> dict:
    """The metric columns of one run (:data:`METRICS`) and ``settling_s`` (list, per stage).

    ``energy``: (kinetic, strain) J at the end (:func:`mechanical_energy`); None gives NaN columns.
    """
    rule = plan.stage_end
    if rule is not None and rule.rule == "settled" and result.settling_time.size:
        settling = [float(x) for x in result.settling_time]
    else:
        settling = stage_settling_times(result, settle_threshold)
    present = result.u[~np.isnan(result.u)]
    unsettled = sum(1 for s in settling if math.isnan(s))
    return {
        "peak_tip_m": _nanmax_abs(result.tip_z),
        "peak_u_N": _nanmax_abs(result.u),
        "rms_u_N": float(np.sqrt(np.mean(present**2))) if present.size else 0.0,
        "settling_s": settling,
        "settling_worst_s": math.nan if unsettled or not settling else float(max(settling)),
        "unsettled_stages": unsettled,
        "saturated_commands": int(result.meta.get("saturated_commands", 0)),
        "substituted_commands": int(result.meta.get("substituted_commands", 0)),
        "max_constraint_residual_m": float(np.max(result.constraint_residual)) if result.t.size else 0.0,
        "stages_assembled": int(result.meta.get("stages_assembled", 0)),
        "t_end_s": float(result.t[-1]) if result.t.size else 0.0,
        "final_kinetic_J": math.nan if energy is None else float(energy[0]),
        "final_strain_J": math.nan if energy is None else float(energy[1]),
        "final_energy_J": math.nan if energy is None else float(energy[0] + energy[1]),
    }
