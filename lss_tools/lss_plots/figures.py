"""The paper's figures as pure functions: data in, a matplotlib Figure out.

Nothing here reads files or the database, and nothing touches pyplot's
global state: every function builds a :class:`matplotlib.figure.Figure`
(Agg canvas, no display) in :data:`PAPER_STYLE` and returns it;
:func:`save_figure` writes it. The callers (``lss plot``) decide which
figures the data supports.

Above :data:`LEGEND_MAX` substructures a figure of one line per substructure
would be a legend of N entries and N overlapping curves. There the figures
draw what a reader can read: the envelope of all N (min .. max over the
substructures at each t, shaded), :data:`SUBSET_SIZE` substructures spread
along the structure (and the one of the largest peak) coloured by position
with a colour bar, stage starts as a rug of ticks along the top instead of N
vertical lines, and thinned tick labels. Their cost grows with the number of
samples, not with N times it.

| function | paper | shows |
|---|---|---|
| :func:`first_frequency_figure` | Fig. 5 | first natural frequency per stage |
| :func:`tip_response_figure` | Fig. 6 | tip z of every substructure vs t |
| :func:`method_error_figures` | Fig. 7-8 | abs. and relative MDMA-TDMA difference of tip z |
| :func:`control_response_figure` | Fig. 10 | sensor y with control (and without, dashed) |
| :func:`control_force_figure` | Fig. 11 | control force U per substructure |
| :func:`stage_timeline_figure` | - | attach and settling times, substructure count vs t |

The sparsity figure (Fig. 1, 4) is in :mod:`lss_plots.sparsity_figures`.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import matplotlib as mpl
import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator

__all__ = [
    "LEGEND_MAX",
    "PAPER_STYLE",
    "SUBSET_SIZE",
    "control_force_figure",
    "control_response_figure",
    "first_frequency_figure",
    "method_error_figures",
    "method_errors",
    "representatives",
    "save_figure",
    "stage_timeline_figure",
    "substructure_colors",
    "tip_response_figure",
    "types_text",
]

#: rcParams of every figure: serif text, thin lines, light grid, no top/right spines.
PAPER_STYLE = {
    "font.family": "serif",
    "font.serif": ["DejaVu Serif"],
    "mathtext.fontset": "dejavuserif",
    "font.size": 9.0,
    "axes.titlesize": 9.5,
    "axes.labelsize": 9.0,
    "legend.fontsize": 7.5,
    "legend.title_fontsize": 8.0,
    "legend.frameon": False,
    "xtick.labelsize": 8.0,
    "ytick.labelsize": 8.0,
    "xtick.direction": "in",
    "ytick.direction": "in",
    "axes.grid": True,
    "grid.linewidth": 0.4,
    "grid.alpha": 0.35,
    "axes.linewidth": 0.7,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.formatter.use_mathtext": True,
    "axes.formatter.limits": (-3, 4),
    "lines.linewidth": 1.0,
    "figure.facecolor": "white",
    "savefig.facecolor": "white",
    "figure.dpi": 100,
}

_SINGLE = (6.6, 3.9)  # in, one panel plus a legend on the right

#: Most substructures drawn one line (and one legend entry) each; above it a figure draws at scale.
LEGEND_MAX = 20
#: Substructures drawn as lines at scale (spread along the structure), besides the one of the largest peak.
SUBSET_SIZE = 8
#: Most stage starts marked by a dotted vertical line each; above it they are a rug of ticks at the top.
STAGE_MARKS_MAX = 20
_ENVELOPE = "0.55"  # grey of the envelope band


def _styled(fn):
    """Build the figure under :data:`PAPER_STYLE` (fonts are fixed when artists are made)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with mpl.rc_context(PAPER_STYLE):
            return fn(*args, **kwargs)

    return wrapper


def save_figure(fig: Figure, path, dpi: float = 150) -> None:
    """Write ``fig`` as a PNG (Agg) at ``dpi``."""
    with mpl.rc_context(PAPER_STYLE):
        fig.savefig(path, dpi=dpi, format="png")


# -- helpers -------------------------------------------------------------------


#: The part of viridis the substructures' colours take (its brightest yellow is hard to see on white).
_VIRIDIS_TOP = 0.92


def substructure_colors(n: int) -> list:
    """One colour per substructure, the same in every figure: tab10 up to 10, then viridis by position."""
    if n <= 10:
        cmap = mpl.colormaps["tab10"]
        return [cmap(i) for i in range(n)]
    cmap = mpl.colormaps["viridis"]
    return [cmap(x) for x in np.linspace(0.0, _VIRIDIS_TOP, n)]


def _position_colormap():
    """viridis cut as :func:`substructure_colors` cuts it (substructure 1 .. N along it)."""
    from matplotlib.colors import ListedColormap

    return ListedColormap(mpl.colormaps["viridis"](np.linspace(0.0, _VIRIDIS_TOP, 256)), name="lss_position")


def representatives(n: int, count: int = SUBSET_SIZE, also: Sequence[int] = ()) -> list[int]:
    """0-based indices of ``count`` substructures spread evenly along 1..n (the first and the last
    among them), with ``also`` (e.g. the one of the largest peak) added; sorted, no repeats."""
    if n <= 0:
        return []
    picks = set(np.rint(np.linspace(0, n - 1, min(count, n))).astype(int).tolist())
    picks.update(int(i) for i in also if 0 <= int(i) < n)
    return sorted(picks)


def _column_peak(values: np.ndarray) -> int | None:
    """Index of the column with the largest finite |value|, None if there is none."""
    finite = np.isfinite(values)
    if not finite.any():
        return None
    return int(np.argmax(np.where(finite, np.abs(values), -1.0).max(axis=0)))


def _envelope(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) over the columns at each row, NaN where a row has no finite value."""
    finite = np.isfinite(values)
    lo = np.where(finite, values, np.inf).min(axis=1)
    hi = np.where(finite, values, -np.inf).max(axis=1)
    empty = ~finite.any(axis=1)
    lo[empty] = np.nan
    hi[empty] = np.nan
    return lo, hi


def _many_lines(ax, t, values, scale: float = 1.0, envelope: bool = True, **kw) -> list:
    """At scale: the envelope of every column shaded and :func:`representatives` drawn in their
    position colour, labelled S<i>; returns the legend's extra entries (the envelope's)."""
    n = values.shape[1]
    cmap = _position_colormap()
    peak = _column_peak(values)
    extra = []
    if envelope:
        lo, hi = _envelope(values)
        ax.fill_between(t, lo / scale, hi / scale, color=_ENVELOPE, alpha=0.35, linewidth=0, zorder=1)
        extra.append((Patch(color=_ENVELOPE, alpha=0.35, linewidth=0), f"all {n}: min .. max"))
    for i in representatives(n, also=() if peak is None else (peak,)):
        x = i / (n - 1) if n > 1 else 0.0
        ax.plot(t, values[:, i] / scale, color=cmap(x), label=f"S{i + 1}", zorder=2, **kw)
    return extra


def _position_colorbar(fig, ax, n: int) -> None:
    """A colour bar of the position along the structure, substructure 1 (root) .. n (tip)."""
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    mappable = ScalarMappable(norm=Normalize(1, n), cmap=_position_colormap())
    bar = fig.colorbar(mappable, ax=ax, location="bottom", pad=0.02, fraction=0.05, aspect=40)
    bar.set_label("substructure (1: root, to the tip)")
    ticks = [int(x) for x in MaxNLocator(integer=True, nbins=6).tick_values(1, n) if 1 < x <= n]
    if not ticks or ticks[0] - 1 > 0.08 * n:
        ticks = [1, *ticks]
    bar.set_ticks(ticks)


def at_scale(n: int) -> bool:
    """Whether a figure of n substructures draws at scale (envelope, subset, colour bar)."""
    return n > LEGEND_MAX


_LENGTH_UNITS = ((1.0, "m"), (1e-3, "mm"), (1e-6, "µm"), (1e-9, "nm"), (1e-12, "pm"), (1e-15, "fm"))


def _length_unit(peak: float) -> tuple[float, str]:
    """(scale, unit) so the peak reads between 0.1 and 100 units."""
    peak = float(peak) if np.isfinite(peak) else 0.0
    for scale, unit in _LENGTH_UNITS:
        if peak >= 0.1 * scale:
            return scale, unit
    return _LENGTH_UNITS[-1]


def _peak(a: np.ndarray) -> float:
    finite = np.abs(a[np.isfinite(a)])
    return float(finite.max()) if finite.size else 0.0


def _legend(ax, n: int, extra: Sequence = (), title: str = "substructure") -> None:
    """Per-substructure legend (when there are several) to the right of the axes.

    At scale (:func:`at_scale`) the legend holds the drawn subset and the extra entries, and a
    colour bar of the position along the structure goes below the axes.
    """
    handles, labels = ax.get_legend_handles_labels()
    if n <= 1 and not extra:
        return
    if n <= 1:
        handles, labels = [], []
    handles = list(handles) + [h for h, _ in extra]
    labels = list(labels) + [lab for _, lab in extra]
    ncol = 1 if len(handles) <= (16 if at_scale(n) else 12) else 2  # at scale: at most 14 entries, one column
    if at_scale(n):
        _position_colorbar(ax.get_figure(), ax, n)
        title = f"{title} (of {n})"
    ax.legend(
        handles,
        labels,
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        ncol=ncol,
        title=title if n > 1 else None,
        handlelength=1.6,
        columnspacing=0.8,
        borderaxespad=0.0,
    )


def _sci(x: float) -> str:
    """``1.42×10⁻¹¹`` (mathtext) for small or large numbers, else ``%.3g``."""
    if x == 0 or 1e-3 <= abs(x) < 1e4:
        return f"{x:.3g}"
    mant, exp = f"{x:.2e}".split("e")
    return f"${mant}\\times10^{{{int(exp)}}}$"


#: Room the title cannot use on the left of the figure (y tick labels and y label) and a safety margin, inches.
_TITLE_LEFT_MARGIN_IN = 1.0


def _text_width_pt(text: str, fontsize: float) -> float:
    from matplotlib.font_manager import FontProperties
    from matplotlib.textpath import text_to_path

    prop = FontProperties(family=mpl.rcParams["font.family"], size=fontsize)
    return text_to_path.get_text_width_height_descent(text, prop, ismath=False)[0]


def _wrap(text: str, fig, fontsize: float) -> str:
    """``text`` broken at spaces into lines that fit the figure from the axes' left edge (mathtext left whole)."""
    if "$" in text:
        return text
    room = (fig.get_figwidth() - _TITLE_LEFT_MARGIN_IN) * 72.0
    lines, line = [], ""
    for word in text.split(" "):
        candidate = f"{line} {word}" if line else word
        if line and _text_width_pt(candidate, fontsize) > room:
            lines.append(line)
            line = word
        else:
            line = candidate
    lines.append(line)
    return "\n".join(lines)


def _title(ax, what: str, run: str) -> None:
    """Two-part title at the left: what the figure shows and, below, the run; wrapped to the figure's width."""
    size = mpl.rcParams["axes.titlesize"]
    size = float(size) if not isinstance(size, str) else mpl.font_manager.FontProperties(size=size).get_size_in_points()
    fig = ax.get_figure()
    ax.set_title(f"{_wrap(what, fig, size)}\n{_wrap(run, fig, size)}", loc="left")


def _stage_marks(ax, data) -> list:
    """Dotted vertical lines at the stage starts of an assembly run (U jumps there: new gains, a new neighbour).

    Returns the legend entry (empty if nothing was attached after t = 0).
    """
    starts = np.asarray(data.stage_start_times, dtype=float)
    starts = np.unique(starts[np.isfinite(starts) & (starts > 0.0)])
    if starts.size > STAGE_MARKS_MAX:  # a rug of short ticks along the top, not N lines across the data
        ax.vlines(starts, 0.95, 1.0, transform=ax.get_xaxis_transform(), color="0.35", linewidth=0.5, zorder=3)
        return [(Line2D([], [], color="0.35", linewidth=0.8), f"stage starts ({starts.size}, ticks at the top)")]
    for t in starts:
        ax.axvline(t, color="0.35", linestyle=(0, (1.0, 2.0)), linewidth=0.8, zorder=0.5)
    if not starts.size:
        return []
    return [(Line2D([], [], color="0.35", linestyle=(0, (1.0, 2.0)), linewidth=0.8), "stage start (attach)")]


def _time_axis(ax, t_end: float) -> None:
    ax.set_xlabel("time $t$ (s)")
    ax.set_xlim(0.0, t_end if t_end > 0 else 1.0)


def _lines(ax, t, values, colors, scale=1.0, **kw) -> list:
    """One line per column, labelled S1, S2, ...; at scale :func:`_many_lines`. Returns the legend's
    extra entries (the envelope's at scale, else none)."""
    if at_scale(values.shape[1]):
        return _many_lines(ax, t, values, scale, **kw)
    for i in range(values.shape[1]):
        ax.plot(t, values[:, i] / scale, color=colors[i], label=f"S{i + 1}", **kw)
    return []


def types_text(types: Sequence[str]) -> str:
    """``18 × truss_bay13`` or ``truss_bay13, plate_a, ...``."""
    types = list(types)
    if types and all(t == types[0] for t in types):
        return f"{len(types)} × {types[0]}"
    return ", ".join(types) if len(types) <= 4 else ", ".join(types[:3]) + f", … ({len(types)}\u00a0substructures)"


# -- Fig. 5 --------------------------------------------------------------------


@_styled
def first_frequency_figure(
    stages: Sequence[int],
    frequencies_hz: Sequence[float],
    run_label: str,
    types: Sequence[str] = (),
    highlight: int | None = None,
) -> Figure:
    """First natural frequency (Hz, log scale) of stage 1..N (paper Fig. 5); ``highlight``: the run's own stage."""
    stages = np.asarray(stages, dtype=int)
    f = np.asarray(frequencies_hz, dtype=float)
    fig = Figure(figsize=(5.6, 3.7), layout="constrained")
    ax = fig.add_subplot()
    dense = len(stages) > 3 * LEGEND_MAX  # markers too close to be told apart: small filled ones
    ax.semilogy(
        stages,
        f,
        "o-",
        color="#1f4e79",
        markersize=1.5 if dense else 4,
        markerfacecolor="#1f4e79" if dense else "white",
        markeredgewidth=0.5 if dense else 1.0,
    )
    # Stages over more than a decade and beyond LEGEND_MAX: log N (f1 ~ 1/N^2 is a straight line there).
    log_n = stages[-1] > LEGEND_MAX and stages[-1] >= 10 * stages[0]
    ax.annotate(f"{f[0]:.4g} Hz", (stages[0], f[0]), textcoords="offset points", xytext=(7, 2), fontsize=7.5)
    if len(stages) > 1:
        ax.annotate(
            f"{f[-1]:.4g} Hz",
            (stages[-1], f[-1]),
            textcoords="offset points",
            xytext=(-4, -13),
            ha="right",
            fontsize=7.5,
        )
    if highlight is not None and highlight in set(stages.tolist()):
        i = int(np.flatnonzero(stages == highlight)[0])
        ax.plot(
            [highlight],
            [f[i]],
            "o",
            color="#1f4e79",
            markersize=6,
            zorder=5,
            label=f"this run: {highlight} substructures, $f_1$ = {f[i]:.4g} Hz",
        )
        ax.legend(loc="upper right")
    ax.set_xlabel("stage $N$ (number of substructures assembled)")
    ax.set_ylabel("first natural frequency $f_1$ (Hz)")
    if log_n:
        from matplotlib.ticker import LogLocator, ScalarFormatter

        ax.set_xscale("log")
        ax.xaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        ax.xaxis.set_major_formatter(ScalarFormatter())
        ax.xaxis.set_minor_formatter(mpl.ticker.NullFormatter())
        ax.set_xlim(stages[0] / 1.25, stages[-1] * 1.25)
        ax.grid(True, which="major", axis="x")
    else:
        ax.xaxis.set_major_locator(MaxNLocator(integer=True, nbins=min(len(stages), 18)))
        ax.set_xlim(stages[0] - 0.5, stages[-1] + 0.5 if len(stages) > 1 else stages[0] + 0.5)
    ax.set_ylim(f.min() / 2.5, f.max() * 2.0)  # room for the value labels
    ax.grid(True, which="minor", axis="y", linewidth=0.3, alpha=0.2)
    what = "First natural frequency per stage (root of substructure 1 fixed)"
    run = run_label + (f"; stage N = first N of {types_text(types)}" if len(types) else "")
    _title(ax, what, run)
    return fig


# -- Fig. 6 --------------------------------------------------------------------


@_styled
def tip_response_figure(data) -> Figure:
    """Tip-frame z displacement of every substructure vs t (paper Fig. 6)."""
    n = data.n_substructures
    scale, unit = _length_unit(_peak(data.tip_z))
    fig = Figure(figsize=_SINGLE, layout="constrained")
    ax = fig.add_subplot()
    extra = _lines(ax, data.t, data.tip_z, substructure_colors(n), scale)
    ax.axhline(0.0, color="0.5", linewidth=0.5, zorder=0)
    _time_axis(ax, data.t_end)
    ax.set_ylabel(f"tip displacement $z_\\mathrm{{tip}}$ ({unit})")
    _title(ax, "Tip-frame displacement of every substructure", data.label)
    _legend(ax, n, extra)
    return fig


# -- Fig. 7-8 ------------------------------------------------------------------


def _reference_order(a, b):
    """(mdma-like, tdma-like) from the methods when known, else (a, b)."""
    if (a.method or "").lower() == "tdma" and (b.method or "").lower() != "tdma":
        return b, a
    return a, b


def method_errors(a, b) -> tuple[np.ndarray, np.ndarray, np.ndarray, object, object]:
    """t, |tip_z_a - tip_z_b| (m) and its % of max|tip_z| of the TDMA run, on the common steps."""
    first, ref = _reference_order(a, b)
    rows = min(first.t.size, ref.t.size)
    err = np.abs(first.tip_z[:rows] - ref.tip_z[:rows])
    peak = np.nanmax(np.abs(ref.tip_z[:rows]), axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = 100.0 * err / np.where(peak > 0, peak, np.nan)
    return first.t[:rows], err, rel, first, ref


def _method_name(d, fallback: str) -> str:
    return d.method.upper() if d.method else fallback


@_styled
def method_error_figures(a, b) -> tuple[Figure, Figure]:
    """Absolute and relative difference of tip z between two runs, per substructure (paper Fig. 7, 8).

    The relative error of substructure i is |e_i(t)| / max_t |tip_z_i| of
    the TDMA run (the baseline), in %.
    """
    t, err, rel, first, ref = method_errors(a, b)
    n = err.shape[1]
    colors = substructure_colors(n)
    m1, m2 = _method_name(first, "A"), _method_name(ref, "B")
    run = f"{first.label} vs {ref.label}"
    t_end = float(t[-1]) if t.size else 0.0

    fig_abs = Figure(figsize=_SINGLE, layout="constrained")
    ax = fig_abs.add_subplot()
    scale, unit = _length_unit(_peak(err))
    extra = _lines(ax, t, err, colors, scale)
    _time_axis(ax, t_end)
    ax.set_ylim(bottom=0.0)
    ax.set_ylabel(f"$|z_\\mathrm{{tip}}^\\mathrm{{{m1}}} - z_\\mathrm{{tip}}^\\mathrm{{{m2}}}|$ ({unit})")
    _title(ax, f"Absolute {m1}-{m2} difference of the tip displacement (max {_sci(_peak(err))} m)", run)
    _legend(ax, n, extra)

    fig_rel = Figure(figsize=_SINGLE, layout="constrained")
    ax = fig_rel.add_subplot()
    extra = _lines(ax, t, rel, colors)
    _time_axis(ax, t_end)
    ax.set_ylim(bottom=0.0)
    ax.set_ylabel(f"relative error (% of max$_t |z_\\mathrm{{tip}}^\\mathrm{{{m2}}}|$)")
    _title(ax, f"Relative {m1}-{m2} difference of the tip displacement (max {_sci(_peak(rel))} %)", run)
    _legend(ax, n, extra)
    return fig_abs, fig_rel


# -- Fig. 10-11 ----------------------------------------------------------------


@_styled
def control_response_figure(data, open_loop=None) -> Figure:
    """Sensor y per substructure with control; ``open_loop`` (u = 0) dashed in the same colours (paper Fig. 10)."""
    n = data.n_substructures
    peak = max(_peak(data.y), _peak(open_loop.y) if open_loop is not None else 0.0)
    scale, unit = _length_unit(peak)
    colors = substructure_colors(max(n, open_loop.n_substructures if open_loop is not None else 0))
    fig = Figure(figsize=_SINGLE, layout="constrained")
    ax = fig.add_subplot()
    extra = []
    t_end = data.t_end
    if open_loop is not None:
        m = open_loop.n_substructures
        if at_scale(m):  # the uncontrolled curves of the same subset, and their envelope as an outline
            lo, hi = _envelope(open_loop.y)
            for edge in (lo, hi):
                ax.plot(open_loop.t, edge / scale, color="0.35", linestyle=(0, (3.5, 2.0)), linewidth=0.6, alpha=0.8)
            cmap = _position_colormap()
            peak = _column_peak(data.y)
            indices = representatives(m, also=() if peak is None else (peak,))
            line_colors = {i: cmap(i / (m - 1)) for i in indices}
        else:
            indices, line_colors = range(m), dict(enumerate(colors))
        for i in indices:
            ax.plot(
                open_loop.t,
                open_loop.y[:, i] / scale,
                color=line_colors[i],
                linestyle=(0, (3.5, 2.0)),
                linewidth=0.8,
                alpha=0.65,
            )
        extra = [
            (Line2D([], [], color="0.2"), "with control"),
            (Line2D([], [], color="0.2", linestyle=(0, (3.5, 2.0)), linewidth=0.8, alpha=0.65), "without control"),
        ]
        t_end = max(t_end, open_loop.t_end)
    extra = _lines(ax, data.t, data.y, colors, scale, linewidth=1.1) + list(extra)
    ax.axhline(0.0, color="0.5", linewidth=0.5, zorder=0)
    extra = extra + _stage_marks(ax, data)
    _time_axis(ax, t_end)
    ax.set_ylabel(f"sensor displacement $y$ ({unit})")
    run = data.label + (f"; dashed: {open_loop.label}" if open_loop is not None else "")
    _title(ax, "Vibration at the sensor frame under distributed cooperative control (Eq. 23)", run)
    _legend(ax, n, extra)
    return fig


@_styled
def control_force_figure(data) -> Figure:
    """Control force U of every substructure vs t (paper Fig. 11)."""
    n = data.n_substructures
    fig = Figure(figsize=_SINGLE, layout="constrained")
    ax = fig.add_subplot()
    extra = _lines(ax, data.t, data.u, substructure_colors(n), linewidth=1.0)
    ax.axhline(0.0, color="0.5", linewidth=0.5, zorder=0)
    marks = _stage_marks(ax, data)
    _time_axis(ax, data.t_end)
    ax.set_ylabel("control force $U$ (N)")
    _title(ax, f"Control force of every substructure (Eq. 23; peak |U| = {_peak(data.u):.3g} N)", data.label)
    _legend(ax, n, extra + marks)
    return fig


# -- assembly timeline ---------------------------------------------------------


@_styled
def stage_timeline_figure(data) -> Figure:
    """Per substructure: a bar from its attach time to the end, the stage's settling time; N vs t below."""
    n = data.n_substructures
    colors = substructure_colors(n)
    starts = np.asarray(data.stage_start_times, dtype=float)
    settle = starts + np.asarray(data.settling_times, dtype=float)
    t_end = data.t_end
    fig = Figure(figsize=(6.6, 4.6), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 1.2]})
    if at_scale(n):
        _timeline_at_scale(top, starts, settle, t_end)
    else:
        _timeline_bars(top, starts, settle, t_end, colors)
    _title(top, "Assembly timeline: attach and settling time of each stage", data.label)
    # number of substructures vs t
    present = np.isfinite(data.y).sum(axis=1)
    count = np.searchsorted(np.sort(starts), data.t, side="right") if not present.any() else present
    bottom.step(data.t, count, where="post", color="#1f4e79", linewidth=1.2)
    bottom.set_ylabel("$N$ attached")
    bottom.set_ylim(0, n + 0.8)
    bottom.yaxis.set_major_locator(MaxNLocator(integer=True, nbins=5))
    _time_axis(bottom, t_end)
    return fig


def _timeline_at_scale(top, starts: np.ndarray, settle: np.ndarray, t_end: float) -> None:
    """The timeline of many stages: the attached region shaded, the attach times as a curve, the
    settling times as dots and the slowest stage to settle named; substructure ticks thinned."""
    n = starts.size
    idx = np.arange(1, n + 1)
    top.fill_betweenx(idx, starts, t_end, color="#9ecae1", alpha=0.6, linewidth=0, step="mid")
    top.plot(starts, idx, color="k", linewidth=1.0)
    handles = [
        Patch(color="#9ecae1", alpha=0.6, linewidth=0, label="attached"),
        Line2D([], [], color="k", linewidth=1.0, label=f"attach (stage start), {n} stages"),
    ]
    settled = np.isfinite(settle)
    if settled.any():
        top.plot(settle[settled], idx[settled], linestyle="none", marker="o", markersize=1.6, color="#d95f02")
        handles.append(
            Line2D([], [], linestyle="none", marker="o", markersize=3, color="#d95f02", label="stage settled")
        )
        rel = settle - starts
        slowest = int(np.nanargmax(np.where(settled, rel, -np.inf)))
        top.annotate(
            f"slowest to settle: S{slowest + 1}, {rel[slowest]:.2f} s",
            (settle[slowest], slowest + 1),
            textcoords="offset points",
            xytext=(6, -4),
            fontsize=7.5,
        )
    if (~settled).any() and settled.any():
        handles.append(Line2D([], [], linestyle="none", label=f"{int((~settled).sum())} not settled"))
    top.set_ylim(n + 0.5, 0.5)
    top.yaxis.set_major_locator(MaxNLocator(integer=True, nbins=8))
    top.set_ylabel("substructure")
    top.grid(True)
    top.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)


def _timeline_bars(top, starts: np.ndarray, settle: np.ndarray, t_end: float, colors) -> None:
    """One bar per substructure from its attach time to the end, its settling marked."""
    n = starts.size
    for i in range(n):
        top.plot([starts[i], t_end], [i + 1, i + 1], color=colors[i], linewidth=4.0, solid_capstyle="butt", alpha=0.85)
        top.plot([starts[i]], [i + 1], marker="|", color="k", markersize=10, markeredgewidth=1.2)
        if np.isfinite(settle[i]):
            top.plot(
                [settle[i]],
                [i + 1],
                marker="o",
                color="white",
                markeredgecolor="k",
                markersize=5,
                markeredgewidth=1.0,
                zorder=5,
            )
    top.set_ylim(n + 0.7, 0.3)
    top.set_yticks(range(1, n + 1), [f"S{i}" for i in range(1, n + 1)])
    top.set_ylabel("substructure")
    top.grid(True, axis="x")
    top.grid(False, axis="y")
    top.legend(
        handles=[
            Line2D([], [], color="0.4", linewidth=4, label="attached"),
            Line2D([], [], marker="|", color="k", linestyle="none", markersize=9, label="attach (stage start)"),
            Line2D(
                [],
                [],
                marker="o",
                color="white",
                markeredgecolor="k",
                linestyle="none",
                markersize=5,
                label="stage settled",
            ),
        ],
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        borderaxespad=0.0,
    )
