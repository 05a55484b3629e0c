"""Figures of 1000 substructures are readable (issue 23 item 6): a legend of at most about 20 entries,
a colour bar of the position along the structure, stage starts as one rug and thinned tick labels.

Before, every substructure was a line and a legend entry (1000 of them running off the figure), every
stage start a vertical line and every substructure a tick label of the timeline. The time they take is
a benchmark (docs/benchmarks.md), not a test.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection

from lss_plots import figures as F
from lss_plots.sources import RunData

N = 1000
STEPS = 200
H = 0.01


def _data(n=N, grows=True, settled=True) -> RunData:
    """n substructures, one attached every 0.1 s of 2 s (grows) or all at t = 0, a decaying wave each."""
    t = np.arange(STEPS + 1) * H
    starts = np.linspace(0.0, 1.5, n) if grows else np.zeros(n)
    y = np.full((STEPS + 1, n), np.nan)
    for i, s in enumerate(starts):
        on = t >= s
        y[on, i] = 1e-3 * (1 + i / n) * np.exp(-(t[on] - s)) * np.sin(7 * (t[on] - s) + i)
    settling = np.where(np.arange(n) % 3 == 0, np.nan, 0.2 + 0.3 * np.arange(n) / n) if settled else np.full(n, np.nan)
    settling[n // 2] = 0.9  # the slowest
    return RunData(
        source=Path("km.npz"),
        kind="npz",
        name="km",
        h=H,
        t=t,
        tip_z=2 * y,
        y=y,
        ydot=y,
        u=50 * y,
        stage_start_times=starts,
        settling_times=settling,
        method="mdma",
    )


def _drawn(fig):
    FigureCanvasAgg(fig)
    fig.canvas.draw()
    return fig


def _legend_entries(ax) -> list[str]:
    legend = ax.get_legend()
    return [t.get_text() for t in legend.get_texts()] if legend is not None else []


def _colorbar_axes(fig):
    return [ax for ax in fig.axes if "substructure" in (ax.get_xlabel() + ax.get_ylabel()) and ax is not fig.axes[0]]


LINE_FIGURES = [
    F.tip_response_figure,
    F.control_response_figure,
    F.control_force_figure,
    lambda d: F.method_error_figures(d, _data(d.n_substructures))[0],
]


@pytest.mark.parametrize("make", LINE_FIGURES)
def test_a_figure_of_1000_substructures_has_a_short_legend_and_a_colour_bar(make):
    fig = _drawn(make(_data()))
    ax = fig.axes[0]
    entries = _legend_entries(ax)
    assert 3 <= len(entries) <= F.LEGEND_MAX, entries
    assert "all 1000: min .. max" in entries  # the envelope of every substructure
    assert "S1" in entries and "S1000" in entries  # the subset spans the structure
    assert len(ax.get_lines()) <= F.LEGEND_MAX + 5
    bars = _colorbar_axes(fig)
    assert len(bars) == 1, [a.get_xlabel() for a in fig.axes]
    ticks = [float(x) for x in bars[0].get_xticks()]
    assert ticks[0] == 1.0 and ticks[-1] <= N and len(ticks) <= 10, ticks


@pytest.mark.parametrize("make", LINE_FIGURES)
def test_20_substructures_are_still_drawn_one_line_each(make):
    fig = _drawn(make(_data(n=20)))
    entries = _legend_entries(fig.axes[0])
    assert [f"S{i}" for i in range(1, 21)] == [e for e in entries if e.startswith("S")]
    assert not _colorbar_axes(fig)


def test_the_subset_holds_the_substructure_of_the_largest_peak():
    data = _data()
    data.y[:, 437] *= 50.0
    entries = _legend_entries(_drawn(F.control_response_figure(data)).axes[0])
    assert "S438" in entries


def test_1000_stage_starts_are_one_rug_not_1000_lines():
    fig = F.control_force_figure(_data())
    ax = fig.axes[0]
    xs = [np.asarray(ln.get_xdata(), dtype=float) for ln in ax.get_lines()]
    vertical = [x for x in xs if x.size == 2 and x[0] == x[1]]
    assert vertical == []
    rugs = [c for c in ax.collections if isinstance(c, LineCollection)]
    assert len(rugs) == 1 and len(rugs[0].get_segments()) == N - 1  # every start after t = 0
    assert "stage starts (999, ticks at the top)" in _legend_entries(ax)


def test_the_timeline_of_1000_stages_has_thinned_ticks_and_names_the_slowest_stage():
    fig = _drawn(F.stage_timeline_figure(_data()))
    top = fig.axes[0]
    labels = [t.get_text() for t in top.get_yticklabels() if t.get_text()]
    assert 3 <= len(labels) <= 12, labels
    assert len(top.get_lines()) <= 5
    assert len(_legend_entries(top)) <= 5
    notes = [t.get_text() for t in top.texts]
    assert any(n.startswith(f"slowest to settle: S{N // 2 + 1}, 0.90 s") for n in notes), notes


def test_the_frequency_figure_of_1000_stages_has_few_tick_labels():
    stages = list(range(1, N + 1))
    f = [2.73 / n**2 for n in stages]
    fig = _drawn(F.first_frequency_figure(stages, f, "km", ["truss_bay13"] * N, highlight=N))
    ax = fig.axes[0]
    assert ax.get_xscale() == "log"
    xmin, xmax = ax.get_xlim()
    labels = [t.get_text() for t, x in zip(ax.get_xticklabels(), ax.get_xticks()) if t.get_text() and xmin <= x <= xmax]
    assert 3 <= len(labels) <= 12, labels


def test_the_default_frequency_stages_above_20_are_the_1_2_5_series():
    from lss_cli.plot import frequency_stages

    assert frequency_stages(18) == list(range(1, 19))
    assert frequency_stages(20) == list(range(1, 21))
    assert frequency_stages(1000) == [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000]
    assert frequency_stages(300) == [1, 2, 5, 10, 20, 50, 100, 200, 300]


def test_long_eigen_work_says_how_far_it_is(truss_bay13):
    from lss_cli.plot import first_frequencies

    lines = []
    freqs = first_frequencies([truss_bay13] * 3, [1, 2, 3], say=lines.append, interval=0.0)
    assert len(freqs) == 3 and freqs[0] > freqs[1] > freqs[2] > 0
    assert [line.rsplit(",", 1)[0] for line in lines] == [
        "  first natural frequencies: 1 of 3 stages (stage 1)",
        "  first natural frequencies: 2 of 3 stages (stage 2)",
    ]


def test_lss_plot_of_a_1000_substructure_npz(tmp_path, capsys):
    """The CLI end to end on 1000 substructures (the frequency figure of stages 1-3 only, to stay quick)."""
    from lss_cli.main import main
    from lss_core.database import create_database

    data = _data()
    path = tmp_path / "km.npz"
    np.savez(
        path,
        t=data.t,
        tip_z=data.tip_z,
        y=data.y,
        ydot=data.ydot,
        u=data.u,
        stage_start_step=np.round(data.stage_start_times / H),
        settling_time=data.settling_times,
        meta=json.dumps({"plan": "km", "h": H, "method": "mdma", "types": ["truss_bay13"] * N}),
    )
    db = create_database(tmp_path / "s.sqlite")
    out = tmp_path / "fig"
    code = main(["plot", str(path), "--out", str(out), "--database", str(db), "--stages", "1-3", "--dpi", "60"])
    text = capsys.readouterr().out
    assert code == 0, text
    assert {p.name for p in out.iterdir()} == {
        "first_frequency_per_stage.png",
        "tip_responses.png",
        "control_response.png",
        "control_force.png",
        "sparsity.png",
        "stage_timeline.png",
    }
