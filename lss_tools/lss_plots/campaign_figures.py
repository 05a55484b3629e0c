"""Figures of ``lss campaign report``: a metric against one parameter, a heat map over two, and the
histogram and CDF of a metric under dispersions; the base plan is marked on each.

Pure functions as in :mod:`lss_plots.figures` (a Figure out, no pyplot state). Rows are the
results table's (:mod:`lss_cli.campaign_table`): ``param:<path>`` columns hold the values read back,
metric columns the case's metrics; failed cases and NaN metrics (a stage that never settled) are
left out of lines and histograms and drawn grey in heat maps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import matplotlib as mpl
import numpy as np
from matplotlib.figure import Figure

from lss_plots.figures import PAPER_STYLE

BASE_COLOR = "#d95f02"
#: Readable names of the metric columns (axis labels).
METRIC_LABELS = {
    "peak_tip_m": "peak |tip z| (m)",
    "peak_u_N": "peak |U| (N)",
    "rms_u_N": "RMS U (N)",
    "settling_worst_s": "worst settling time (s)",
    "saturated_commands": "saturated commands",
    "max_constraint_residual_m": "max |Φq| (m)",
}


def metric_label(name: str) -> str:
    return METRIC_LABELS.get(name, name)


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _ok(rows: Sequence[dict]) -> list[dict]:
    return [r for r in rows if r.get("status") == "ok"]


def metric_vs_parameter_figure(
    rows: Sequence[dict], param: str, metric: str, base: dict | None, group: str | None = None, title: str = ""
) -> Figure:
    """``metric`` against the values of ``param`` (one line per value of ``group``, if given); the base plan a star."""
    with mpl.rc_context(PAPER_STYLE):
        fig = Figure(figsize=(5.6, 3.7), layout="constrained")
        ax = fig.add_subplot()
        ok = [r for r in _ok(rows) if not r.get("base")]
        groups = sorted({r.get(f"param:{group}") for r in ok}, key=_order) if group else [None]
        cmap = mpl.colormaps["viridis"]
        for k, g in enumerate(groups):
            pts = sorted(
                (r[f"param:{param}"], r[metric])
                for r in ok
                if (group is None or r.get(f"param:{group}") == g) and _finite(r.get(f"param:{param}"))
            )
            if not pts:
                continue
            x = np.array([p[0] for p in pts], float)
            y = np.array([p[1] if _finite(p[1]) else np.nan for p in pts], float)
            label = None if group is None else f"{_short(group)} = {g:g}" if _finite(g) else f"{_short(group)} = {g}"
            color = cmap(k / max(len(groups) - 1, 1)) if group else "#1b9e77"
            ax.plot(x, y, "o-", color=color, markersize=3.5, label=label)
        if base is not None and _finite(base.get(f"param:{param}")) and _finite(base.get(metric)):
            ax.plot(base[f"param:{param}"], base[metric], "*", color=BASE_COLOR, markersize=11, label="base plan")
        values = [r[f"param:{param}"] for r in ok if _finite(r.get(f"param:{param}")) and r[f"param:{param}"] > 0]
        if values and max(values) / min(values) >= 10:
            ax.set_xscale("log")
            ticks = sorted(set(values))
            if len(ticks) <= 12:  # the grid's own values as ticks, not 10^k in mathtext
                ax.set_xticks(ticks, [_tick(v) for v in ticks])
                ax.xaxis.set_minor_formatter(mpl.ticker.NullFormatter())
        ax.set_xlabel(param)
        ax.set_ylabel(metric_label(metric))
        ax.set_title(title or f"{metric_label(metric)} against {param}")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best")
        return fig


def _short(path: str) -> str:
    return path.rsplit(".", 1)[-1]


def heat_map_figure(rows: Sequence[dict], px: str, py: str, metric: str, base: dict | None, title: str = "") -> Figure:
    """``metric`` over the grid of ``px`` (columns) and ``py`` (rows), each cell annotated; the base plan circled.

    With more grid parameters, a cell shows the smallest value over the others.
    """
    with mpl.rc_context(PAPER_STYLE):
        ok = [r for r in _ok(rows) if not r.get("base")]
        xs = sorted({r[f"param:{px}"] for r in ok}, key=_order)
        ys = sorted({r[f"param:{py}"] for r in ok}, key=_order)
        z = np.full((len(ys), len(xs)), np.nan)
        for r in ok:
            v = r.get(metric)
            if not _finite(v):
                continue
            i, j = ys.index(r[f"param:{py}"]), xs.index(r[f"param:{px}"])
            z[i, j] = v if np.isnan(z[i, j]) else min(z[i, j], v)
        fig = Figure(figsize=(5.4, 4.2), layout="constrained")
        ax = fig.add_subplot()
        ax.grid(False)
        cmap = mpl.colormaps["viridis_r"].copy()
        cmap.set_bad("#cccccc")
        im = ax.imshow(np.ma.masked_invalid(z), origin="lower", cmap=cmap, aspect="auto")
        fig.colorbar(im, ax=ax, label=metric_label(metric))
        finite = z[np.isfinite(z)]
        mid = float(np.median(finite)) if finite.size else 0.0
        for i in range(len(ys)):
            for j in range(len(xs)):
                text = "n/a" if np.isnan(z[i, j]) else f"{z[i, j]:.3g}"
                dark = not np.isnan(z[i, j]) and z[i, j] > mid
                ax.text(j, i, text, ha="center", va="center", fontsize=6.5, color="white" if dark else "black")
        ax.set_xticks(range(len(xs)), [_tick(v) for v in xs])
        ax.set_yticks(range(len(ys)), [_tick(v) for v in ys])
        ax.set_xlabel(px)
        ax.set_ylabel(py)
        j, i = (
            (None, None) if base is None else (_near(xs, base.get(f"param:{px}")), _near(ys, base.get(f"param:{py}")))
        )
        if i is not None and j is not None:
            ax.plot(j, i, "o", markersize=22, markerfacecolor="none", markeredgecolor=BASE_COLOR, markeredgewidth=1.6)
            ax.plot([], [], "o", markerfacecolor="none", markeredgecolor=BASE_COLOR, label="base plan")
            ax.legend(loc="upper left", bbox_to_anchor=(0, 1.12), ncol=1)
        elif base is not None and _finite(base.get(metric)):
            ax.set_xlabel(f"{px}    (base plan: {metric_label(metric)} = {base[metric]:.3g})")
        title = title or f"{metric_label(metric)} over {_short(px)} and {_short(py)}"
        ax.set_title(title + (" (n/a: no value, e.g. a stage never settled)" if np.isnan(z).any() else ""))
        return fig


def _order(v):
    """Sort key of parameter values: numbers by value, then anything else by its text."""
    return (0, float(v), "") if _finite(v) else (1, 0.0, str(v))


def _near(values: list, v):
    """The index of ``v`` among ``values`` (numbers within 1e-9 relative), or None."""
    for k, w in enumerate(values):
        if w == v or (_finite(w) and _finite(v) and math.isclose(w, v, rel_tol=1e-9, abs_tol=0.0)):
            return k
    return None


def _tick(v) -> str:
    return f"{v:.3g}" if _finite(v) else str(v)


def dispersion_figure(rows: Sequence[dict], metric: str, base: dict | None, title: str = "") -> Figure:
    """Histogram (left) and empirical CDF (right) of ``metric`` over the dispersed cases; the base plan a line."""
    with mpl.rc_context(PAPER_STYLE):
        values = np.array([r[metric] for r in _ok(rows) if not r.get("base") and _finite(r.get(metric))], float)
        fig = Figure(figsize=(6.6, 3.2), layout="constrained")
        ax_h, ax_c = fig.subplots(1, 2)
        if values.size:
            bins = max(5, min(30, int(np.sqrt(values.size)) + 1))
            ax_h.hist(values, bins=bins, color="#1b9e77", alpha=0.85, edgecolor="white", linewidth=0.4)
            x = np.sort(values)
            ax_c.step(x, np.arange(1, x.size + 1) / x.size, where="post", color="#1b9e77")
        if base is not None and _finite(base.get(metric)):
            for ax in (ax_h, ax_c):
                ax.axvline(base[metric], color=BASE_COLOR, linestyle="--", linewidth=1.2, label="base plan")
            ax_h.legend(loc="best")
        unsettled = sum(1 for r in _ok(rows) if not r.get("base") and not _finite(r.get(metric)))
        ax_h.set_xlabel(metric_label(metric))
        ax_h.set_ylabel("cases")
        ax_h.yaxis.set_major_locator(mpl.ticker.MaxNLocator(integer=True))
        ax_c.set_xlabel(metric_label(metric))
        ax_c.set_ylabel("fraction of cases ≤ x")
        ax_c.set_ylim(0, 1.02)
        note = f", {unsettled} without a value" if unsettled else ""
        fig.suptitle(title or f"{metric_label(metric)}: {values.size} cases{note}")
        return fig
