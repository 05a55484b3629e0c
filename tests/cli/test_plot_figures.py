"""Figures: stage starts marked on the control figures, titles inside the figure (issue 12 item 22)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from lss_plots import figures as F
from lss_plots.sources import RunData


def _grown(n=3, steps=300, h=0.01):
    t = np.arange(steps + 1) * h
    starts = np.array([0.0, 1.0, 2.0])[:n]
    y = np.full((steps + 1, n), np.nan)
    for i, s in enumerate(starts):
        on = t >= s
        y[on, i] = 1e-3 * np.sin(5 * (t[on] - s))
    return RunData(
        **{
            "source": Path("grown_with_a_rather_long_file_name_for_the_title_of_each_figure.npz"),
            "kind": "npz",
            "name": "grown",
            "h": h,
            "t": t,
            "tip_z": y,
            "y": y,
            "ydot": y,
            "u": 10 * y,
            "stage_start_times": starts,
            "settling_times": np.full(n, np.nan),
            "method": "mdma",
        }
    )


def _vlines_at(fig):
    ax = fig.axes[0]
    xs = []
    for line in ax.get_lines():
        x = np.asarray(line.get_xdata(), dtype=float)
        if x.size == 2 and x[0] == x[1] and tuple(line.get_ydata()) == (0, 1):
            xs.append(float(x[0]))
    return sorted(xs)


@pytest.mark.parametrize("make", [F.control_force_figure, F.control_response_figure])
def test_control_figures_mark_the_stage_starts(make):
    fig = make(_grown())
    assert _vlines_at(fig) == [1.0, 2.0]
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "stage start (attach)" in labels


def test_no_marks_without_growth():
    data = _grown()
    data.stage_start_times[:] = 0.0
    assert _vlines_at(F.control_force_figure(data)) == []


def _inside(fig):
    FigureCanvasAgg(fig)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes:
        for title in (ax.title, ax._left_title, ax._right_title):
            if title.get_text():
                box = title.get_window_extent(renderer)
                assert box.x0 >= fig.bbox.x0 - 0.5 and box.x1 <= fig.bbox.x1 + 0.5, title.get_text()


def test_the_frequency_subtitle_stays_inside_the_figure():
    label = "assembly10_with_a_longer_name (MDMA, run runs/assembly10-20261215-211500): the run's types"
    types = ["truss_bay13"] * 3 + ["plate_a", "truss_bay7"] * 4
    fig = F.first_frequency_figure(list(range(1, 12)), [2.7 / n**2 for n in range(1, 12)], label, types, highlight=11)
    _inside(fig)
    assert "(11\u00a0substructures)" in fig.axes[0].get_title(loc="left")
    short = F.first_frequency_figure([1, 2], [2.7, 0.7], "v6: sequence v18", ["truss_bay13"] * 2)
    assert short.axes[0].get_title(loc="left").count("\n") == 1  # short titles are not wrapped


@pytest.mark.parametrize("make", [F.control_force_figure, F.control_response_figure, F.tip_response_figure])
def test_time_figure_titles_stay_inside(make):
    _inside(make(_grown()))
