"""Mode shapes drawn deformed over undeformed: a side view (x-z) above a top view (x-y).

A long truss is 13 times longer per substructure than it is wide, so a
3-D view at equal scale shows a line; the two projections keep the
structure's length and exaggerate the displacement to a tenth of it.
Pure functions as in :mod:`lss_plots.figures`.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib as mpl
import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from lss_plots.figures import PAPER_STYLE, save_figure

#: Largest drawn displacement, as a fraction of the structure's length.
EXAGGERATION = 0.1


def _segments(view, positions: np.ndarray, axes: tuple[int, int]) -> np.ndarray:
    """Line segments (n_lines, 2, 2) of every substructure's drawn lines, projected on ``axes``."""
    idx = np.concatenate(view.segments).reshape(-1, 2)
    return positions[idx][:, :, list(axes)]


def mode_shape_figure(shapes, mode: int, title: str) -> Figure:
    """Mode ``mode`` (0-based) of a :class:`lss_core.linear.mode_shapes.StageModeShapes`."""
    view = shapes.view
    amplitude = EXAGGERATION * max(shapes.length, 1e-9)
    deformed = shapes.deformed(mode, amplitude)
    with mpl.rc_context(PAPER_STYLE):
        fig = Figure(figsize=(6.4, 4.2), layout="constrained")
        axes = fig.subplots(2, 1, sharex=True)
        for ax, proj, label in ((axes[0], (0, 2), "z (m)"), (axes[1], (0, 1), "y (m)")):
            ax.add_collection(LineCollection(_segments(view, view.node_xyz, proj), colors="0.75", linewidths=0.5))
            ax.add_collection(LineCollection(_segments(view, deformed, proj), colors="#1f4e79", linewidths=0.7))
            ax.autoscale()
            ax.set_ylabel(label)
        axes[0].set_title(f"{title}: mode {mode + 1}, {shapes.frequencies_hz[mode]:.6g} Hz")
        axes[0].annotate("side view", (0.01, 0.9), xycoords="axes fraction", fontsize=7, color="0.3")
        axes[1].annotate("top view", (0.01, 0.9), xycoords="axes fraction", fontsize=7, color="0.3")
        axes[1].set_xlabel("x (m)")
        fig.text(
            0.99,
            0.005,
            f"displacement drawn at {EXAGGERATION:g} of the length; grey: undeformed",
            ha="right",
            fontsize=6.5,
            color="0.4",
        )
    return fig


def draw_mode_shapes(shapes, out, title: str, dpi: float = 150) -> list:
    """Write ``mode_K_stageS.png`` for every mode into ``out`` (created); returns the paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for m in range(shapes.frequencies_hz.size):
        path = out / f"mode{m + 1:02d}_stage{shapes.stage:04d}.png"
        save_figure(mode_shape_figure(shapes, m, title), path, dpi)
        written.append(path)
    return written
