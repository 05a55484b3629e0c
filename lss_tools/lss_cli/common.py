"""Helpers shared by the lss subcommands: database access, ranges, progress."""

from __future__ import annotations

import sys
import time

from lss_core.errors import InputError


def add_database_option(parser) -> None:
    parser.add_argument(
        "--database",
        metavar="PATH",
        default=None,
        help="substructure database (SQLite); default $LSS_DATABASE or ~/.local/share/lss/substructures.sqlite, "
        "created from msgs_config/config/substructures.yaml on first use",
    )


def open_db(args):
    from lss_core.database import open_database

    return open_database(args.database, create=True, readonly=True)


def parse_stage_range(text: str, option: str = "--stages") -> list:
    """'1-18' or '1,3,5-7' -> sorted unique positive ints."""
    out = set()
    try:
        for part in text.split(","):
            part = part.strip()
            if "-" in part:
                lo, hi = (int(x) for x in part.split("-", 1))
                if lo > hi:
                    raise ValueError
                out.update(range(lo, hi + 1))
            else:
                out.add(int(part))
    except ValueError:
        raise InputError(option, option.lstrip("-"), text, "must be a range like 1-18 or a list like 1,3,5-7") from None
    if not out or min(out) < 1:
        raise InputError(option, option.lstrip("-"), text, "stages are numbered from 1")
    return sorted(out)


class ProgressBar:
    """A one-line progress display on stderr, shown only on a terminal."""

    def __init__(self, label: str, stream=None, min_interval: float = 0.1, unit: str = "steps") -> None:
        self.label = label
        self.unit = unit
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty()
        self.min_interval = min_interval
        self._last = 0.0
        self._t0 = time.perf_counter()

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if done < total and now - self._last < self.min_interval:
            return
        self._last = now
        frac = done / total if total else 1.0
        width = 30
        bar = "#" * int(frac * width) + "-" * (width - int(frac * width))
        rate = done / max(now - self._t0, 1e-9)
        self.stream.write(
            f"\r{self.label} [{bar}] {100 * frac:5.1f}%  {done}/{total} {self.unit}  {rate:,.0f} {self.unit}/s"
        )
        if done >= total:
            self.stream.write("\n")
        self.stream.flush()


def with_cli_swaps(plan, swaps):
    """The plan with ``--swap T:SUB:LAW[:k=v,...]`` options added to its swaps."""
    from dataclasses import replace

    from lss_core.plan import parse_swap

    if not swaps:
        return plan
    return replace(plan, swaps=tuple(plan.swaps) + tuple(parse_swap(text, len(plan.stages)) for text in swaps))


def write_plan_with_swaps(plan, path):
    """Write ``plan``'s source file again with its swaps (all of them) to ``path``; returns path."""
    from pathlib import Path

    import yaml

    from lss_core.yaml_io import read_yaml

    data = read_yaml(plan.source)
    data["plan"]["swaps"] = [
        {
            "t": sw.t,
            "substructure": sw.substructure,
            "law": sw.law,
            **({"params": dict(sw.params)} if sw.params else {}),
        }
        for sw in plan.swaps
    ]
    data["plan"]["name"] = plan.name
    Path(path).write_text(yaml.safe_dump(data, sort_keys=False))
    return Path(path)


def check_plan_types(plan, db) -> None:
    """Every stage's type must be in the database: an error naming the plan file, the stage and the type."""
    known = {t.name for t in db.list_types()}
    for i, stage in enumerate(plan.stages):
        if stage.type_name not in known:
            raise InputError(
                plan.source or plan.name,
                f"plan.stages[{i}].type",
                stage.type_name,
                f"unknown substructure type (database {db.path}: {', '.join(sorted(known))})",
            )
    for name in {s.type_name for s in plan.stages}:
        db.load_model(name)  # a corrupt stored model fails here, before anything starts
