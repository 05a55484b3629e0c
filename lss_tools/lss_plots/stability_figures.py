"""Figures of ``lss stability``: damping ratio against stage, pole maps.

Pure functions as in :mod:`lss_plots.figures` (a Figure out, no pyplot state);
:func:`draw_stability` writes them. Readable at any number of stages: above
:data:`PER_STAGE_MAPS` stages the pole maps are one figure coloured by stage
with a colour bar instead of one figure per stage.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib as mpl
import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from lss_plots.figures import PAPER_STYLE, save_figure

#: Up to this many stages, one pole map per stage; above, one map coloured by stage.
PER_STAGE_MAPS = 20


def damping_figure(results: Sequence, count: int, title: str) -> Figure:
    """Damping ratio (log) of each stage's lowest ``count`` modes against stage (the Fig. 5 analogue)."""
    with mpl.rc_context(PAPER_STYLE):
        fig = Figure(figsize=(5.6, 3.7), layout="constrained")
        ax = fig.add_subplot()
        stages = np.array([r.stage for r in results])
        cmap = mpl.colormaps["viridis"]
        for m in range(count):
            zeta = np.array([r.damping_ratio[m] if m < r.damping_ratio.size else np.nan for r in results])
            ax.plot(stages, zeta, "o-", color=cmap(m / max(count - 1, 1)), markersize=3, label=f"mode {m + 1}")
        ax.set_yscale("log")
        ax.set_xlabel("stage (substructures assembled)")
        ax.set_ylabel("damping ratio ζ")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True, nbins=10))
        ax.set_title(title)
        ax.legend(ncol=min(count, 3), loc="best")
    return fig


def pole_map_figure(result, title: str, count: int) -> Figure:
    """The poles of one stage's lowest ``count`` modes in the complex plane (rad/s), lines of constant ζ."""
    with mpl.rc_context(PAPER_STYLE):
        fig = Figure(figsize=(4.6, 3.7), layout="constrained")
        ax = fig.add_subplot()
        p = result.poles[:count]
        ax.plot(p.real, p.imag, "x", color="#1f4e79", markersize=5)
        ax.plot(p.real, -p.imag, "x", color="#1f4e79", markersize=5, alpha=0.4)
        _zeta_lines(ax, p)
        ax.axvline(0.0, color="0.3", linewidth=0.6)
        ax.set_xlabel("Re λ (rad/s)")
        ax.set_ylabel("Im λ (rad/s)")
        ax.set_title(title)
    return fig


def pole_cloud_figure(results: Sequence, title: str, count: int) -> Figure:
    """The poles of every stage's lowest ``count`` modes in one map, coloured by stage (colour bar)."""
    with mpl.rc_context(PAPER_STYLE):
        fig = Figure(figsize=(5.6, 3.9), layout="constrained")
        ax = fig.add_subplot()
        poles = np.concatenate([r.poles[:count] for r in results])
        stage = np.concatenate([np.full(r.poles[:count].size, r.stage) for r in results])
        sc = ax.scatter(poles.real, poles.imag, c=stage, cmap="viridis", s=8, marker="x")
        _zeta_lines(ax, poles)
        ax.axvline(0.0, color="0.3", linewidth=0.6)
        fig.colorbar(sc, ax=ax, label="stage")
        ax.set_xlabel("Re λ (rad/s)")
        ax.set_ylabel("Im λ (rad/s)")
        ax.set_title(title)
    return fig


def _zeta_lines(ax, poles: np.ndarray) -> None:
    reach = max(np.abs(poles).max(), 1e-12)
    for zeta in (0.001, 0.01, 0.1):
        angle = np.arccos(zeta)
        ax.plot([0, -reach * zeta], [0, reach * np.sin(angle)], ":", color="0.6", linewidth=0.6)
        ax.annotate(f"ζ={zeta:g}", (-reach * zeta, reach * np.sin(angle)), fontsize=6, color="0.4")


def draw_stability(results: Sequence, out, plan_name: str, loop: str, count: int, dpi: float = 150) -> list:
    """Write damping.png and the pole maps into ``out`` (created); returns the paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    fig = damping_figure(results, count, f"{plan_name}: {loop}-loop damping of the lowest modes")
    written.append(out / "damping.png")
    save_figure(fig, written[-1], dpi)
    if len(results) <= PER_STAGE_MAPS:
        for r in results:
            path = out / f"poles_stage{r.stage:04d}.png"
            save_figure(pole_map_figure(r, f"{plan_name} stage {r.stage}: {loop}-loop poles", count), path, dpi)
            written.append(path)
    else:
        path = out / "poles.png"
        save_figure(pole_cloud_figure(results, f"{plan_name}: {loop}-loop poles of every stage", count), path, dpi)
        written.append(path)
    return written
