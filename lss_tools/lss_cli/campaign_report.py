"""``lss campaign report DIR``: the best cases, a summary of every metric, and the figures.

Figures (PNG, into ``DIR/figures`` unless ``--out``): per grid parameter the metric against it
(one line per value of a second grid parameter), a heat map over the first two grid parameters,
and per metric the histogram and CDF over the dispersed cases; the base plan is marked on each.
"""

from __future__ import annotations

import math
import statistics
from pathlib import Path

from lss_cli.common import out_parent
from lss_core.campaign.metrics import METRICS, SMALLER_IS_BETTER

#: The metrics the figures show (when the campaign has them).
FIGURE_METRICS = ("settling_worst_s", "peak_tip_m", "peak_u_N", "rms_u_N")


def register_report(sub) -> None:
    p = sub.add_parser(
        "report",
        help="best cases, a summary and the figures of a campaign directory",
        description="Read DIR/results.parquet (rebuilt from the case results if older), print the best cases by "
        "a metric and a summary of every metric, and draw the figures (metric against a parameter, heat map over "
        "two, histogram and CDF under dispersions; the base plan marked).",
        parents=[out_parent("directory of the figures", "DIR/figures", metavar="FIGDIR")],
    )
    p.add_argument("directory", metavar="DIR", help="a campaign directory (lss campaign run --out DIR)")
    p.add_argument(
        "--metric",
        choices=SMALLER_IS_BETTER,
        default="settling_worst_s",
        help="rank the cases by this metric, smaller first (default %(default)s)",
    )
    p.add_argument("--top", type=int, default=5, metavar="N", help="best cases to list (default %(default)s)")
    p.add_argument("--no-figures", action="store_true", help="print only")
    p.set_defaults(func=cmd_report)


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _fmt(x) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return "nan" if math.isnan(x) else f"{x:.4g}"
    return str(x)


def _param_columns(record: dict) -> tuple[list[str], list[str]]:
    """(grid parameters, dispersed parameters): one column per grid path (its first instance), all instances."""
    grid, dispersed = [], []
    for v in record["variations"]:
        (grid if v["kind"] == "grid" else dispersed).extend(
            v["instances"][:1] if v["kind"] == "grid" else v["instances"]
        )
    return grid, dispersed


def ranked(rows: list[dict], metric: str) -> list[dict]:
    """The ok cases by ``metric``, smaller first, cases without a value last."""
    ok = [r for r in rows if r.get("status") == "ok"]
    return sorted(ok, key=lambda r: (not _finite(r.get(metric)), r.get(metric) if _finite(r.get(metric)) else 0.0))


def report_text(rows: list[dict], record: dict, metric: str, top: int) -> str:
    """The printed report: counts, the base plan, the best ``top`` cases, the metric summary, failures."""
    grid, dispersed = _param_columns(record)
    ok = [r for r in rows if r.get("status") == "ok"]
    failed = [r for r in rows if r.get("status") != "ok"]
    lines = [
        f"campaign {record['name']}: {len(rows)}/{len(record['cases'])} cases finished, {len(ok)} ok, "
        f"{len(failed)} failed (base plan {record['plan']}, {record['method']})"
    ]
    # The dispersed plan-level values first (a stage time), then the first instances of a material path.
    dispersed = sorted(dispersed, key=lambda p: p.startswith("stages["))
    shown = grid + dispersed[:3]
    base = next((r for r in rows if r.get("base")), None)
    if base is not None:
        lines.append(
            f"  base plan {base['id']}: {metric} {_fmt(base.get(metric))}, peak tip {_fmt(base.get('peak_tip_m'))} m, "
            f"peak U {_fmt(base.get('peak_u_N'))} N"
        )
    lines.append(f"best {min(top, len(ok))} by {metric} (smaller is better):")
    header = ["id", metric, "peak_tip_m", "peak_u_N", *shown]
    table = [
        [r["id"], *(_fmt(r.get(k)) for k in (metric, "peak_tip_m", "peak_u_N"))] for r in ranked(rows, metric)[:top]
    ]
    for row, r in zip(table, ranked(rows, metric)[:top], strict=True):
        row.extend(_fmt(r.get(f"param:{p}")) for p in shown)
    widths = [max(len(h), *(len(t[i]) for t in table)) if table else len(h) for i, h in enumerate(header)]
    lines.append("  " + "  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)))
    for t in table:
        lines.append("  " + "  ".join(c.ljust(w) for c, w in zip(t, widths, strict=True)))
    lines.append("summary over the ok cases (min / median / mean / max; n without a value):")
    for name, unit in METRICS.items():
        values = [r[name] for r in ok if _finite(r.get(name))]
        missing = len(ok) - len(values)
        if not values:
            lines.append(f"  {name:28s} -  ({missing} without a value)")
            continue
        stats = (min(values), statistics.median(values), statistics.fmean(values), max(values))
        note = f"; {missing} without a value" if missing else ""
        lines.append(f"  {name:28s} " + " / ".join(f"{s:.4g}" for s in stats) + f" {unit}{note}")
    if failed:
        lines.append(f"failed cases ({len(failed)}):")
        for r in failed[:10]:
            lines.append(f"  {r['id']}: {(r.get('error') or '').splitlines()[0][:200]}")
        if len(failed) > 10:
            lines.append(f"  ... and {len(failed) - 10} more (DIR/cases/<id>/result.json)")
    return "\n".join(lines)


def draw_figures(rows: list[dict], record: dict, out: Path) -> list[Path]:
    """The report's figures into ``out``; returns the files written."""
    from lss_plots.campaign_figures import dispersion_figure, heat_map_figure, metric_vs_parameter_figure
    from lss_plots.figures import save_figure

    out.mkdir(parents=True, exist_ok=True)
    grid, dispersed = _param_columns(record)
    base = next((r for r in rows if r.get("base")), None)
    metrics = [m for m in FIGURE_METRICS if any(_finite(r.get(m)) for r in rows)]
    written = []

    def save(fig, name):
        path = out / f"{name}.png"
        save_figure(fig, path)
        written.append(path)

    numeric = [p for p in grid if any(_finite(r.get(f"param:{p}")) for r in rows)]
    for metric in metrics:
        for k, p in enumerate(numeric):
            group = next((q for q in numeric if q != p), None) if len(numeric) > 1 else None
            fig = metric_vs_parameter_figure(rows, p, metric, base, group, f"{record['name']}: {metric} against {p}")
            save(fig, f"{metric}-vs-{k}-{_safe(p)}")
        if len(grid) >= 2:
            fig = heat_map_figure(rows, grid[0], grid[1], metric, base, f"{record['name']}: {metric}")
            save(fig, f"{metric}-heatmap")
        if dispersed:
            fig = dispersion_figure(rows, metric, base, f"{record['name']}: {metric} under the dispersions")
            save(fig, f"{metric}-dispersion")
    return written


def _safe(path: str) -> str:
    return "".join(c if c.isalnum() or c in "._-" else "_" for c in path)


def cmd_report(args) -> int:
    from lss_cli.campaign_table import read_table
    from lss_core.errors import InputError

    root = Path(args.directory)
    if not root.is_dir():
        raise InputError("DIR", "directory", str(root), "no such directory")
    if args.top < 1:
        raise InputError("--top", "top", args.top, "must be at least 1")
    rows, record = read_table(root)
    print(report_text(rows, record, args.metric, args.top))
    if not args.no_figures and rows:
        out = Path(args.out) if args.out is not None else root / "figures"
        files = draw_figures(rows, record, out)
        print(f"{len(files)} figures -> {out}")
    return 0
