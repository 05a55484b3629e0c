"""Helpers shared by the lss subcommands: database access, ranges, progress."""

from __future__ import annotations

import os
import re
import sys
import tempfile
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


#: The ``--stages`` syntax of ``lss modes`` and ``lss plot`` (:func:`parse_stages`), for their --help.
STAGES_SYNTAX = "a stage N, a range A-B or a comma list of both (18, 1-18, 1,6,18, 1,3,5-7)"


def parse_stages(text, option: str = "--stages", limit: int | None = None, what: str = "the sequence") -> list:
    """The one ``--stages`` syntax of ``lss modes`` and ``lss plot``: sorted unique stage numbers >= 1.

    ``N`` (stage N), ``A-B`` (A to B), or a comma list of both (``1,6,18``, ``1,3,5-7``). With
    ``limit`` (the sequence's length), a range reaching past it is cut at ``limit``, a single
    stage past it is an error naming ``what``.
    """
    text = str(text)
    out = set()
    singles = []
    try:
        for part in text.split(","):
            part = part.strip()
            if "-" in part:
                lo, hi = (int(x) for x in part.split("-", 1))
                if lo > hi:
                    raise ValueError
                if limit is not None and lo <= limit < hi:
                    hi = limit
                out.update(range(lo, hi + 1))
            else:
                out.add(int(part))
                singles.append(int(part))
    except ValueError:
        raise InputError(
            option, option.lstrip("-"), text, "must be a stage N, a range like 1-18 or a list like 1,6,18 or 1,3,5-7"
        ) from None
    if not out or min(out) < 1:
        raise InputError(option, option.lstrip("-"), text, "stages are numbered from 1")
    if limit is not None and max(out) > limit:
        raise InputError(option, option.lstrip("-"), text, f"{what} has only {limit} substructures")
    return sorted(out)


_UNSAFE_NAME_CHARS = re.compile(r"[^A-Za-z0-9_.-]")


def safe_name(name, fallback: str = "plan") -> str:
    """``name`` usable as one path component of a default output path.

    Letters, digits and ``_ . -`` are kept, anything else becomes ``_``; leading dots are
    replaced too, so the result is never ``.``, ``..`` or a hidden file; empty -> ``fallback``.
    """
    text = _UNSAFE_NAME_CHARS.sub("_", str(name))
    stripped = text.lstrip(".")
    text = "_" * (len(text) - len(stripped)) + stripped
    return text[:120] or fallback


def check_writable_file(path, option: str = "--out") -> None:
    """Refuse (InputError) an output file that cannot be written, before any work is done.

    Creates the parent directories, then creates and removes a temporary file next to
    ``path``; an existing ``path`` must be a writable file.
    """
    from pathlib import Path

    path = Path(path)
    field = option.lstrip("-")
    if path.is_dir():
        raise InputError(option, field, str(path), "is a directory, not a file")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name[:40]}.", suffix=".tmp", dir=path.parent)
        os.close(fd)
        os.unlink(tmp)
        if path.exists() and not os.access(path, os.W_OK):
            raise PermissionError(13, "Permission denied")
    except OSError as exc:
        raise InputError(option, field, str(path), f"cannot be written: {exc.strerror or exc}") from None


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
