"""Helpers shared by the lss subcommands: the options every verb spells the same way, database
access, ranges, progress.

The one command-line grammar: a verb that takes a plan takes ``--plan NAME|FILE`` (a built-in
plan or a plan YAML file, :func:`resolve_plan`); a verb that writes takes ``--out PATH`` with a
default it documents (:func:`out_parent`, :func:`default_out`); a verb that joins a ROS graph
takes ``--domain`` (:data:`DOMAIN_HELP`, :func:`domain_id`) and, where it discovers other
machines, ``--discovery``/``--peer`` (:func:`graph_parent`); a verb that reads substructures takes
``--database`` (:func:`database_parent`). Each comes from one parent parser, given to
``add_parser(..., parents=[...])``. Old spellings keep working for a release and say so in one
line on stderr (:class:`DeprecatedAlias`, :func:`plan_text`).
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import tempfile
import time
from pathlib import Path

from lss_core.errors import InputError

# ----------------------------------------------------------------------------- the shared options

#: ``--plan``'s metavar in every verb.
PLAN_METAVAR = "NAME|FILE"
#: Valid ROS domain ids with Fast DDS on Linux: the ports 7400 + 250 d + ... must fit in 16 bits.
MAX_DOMAIN_ID = 232
#: ``--domain``'s help, the same words in every verb (tests/cli/test_grammar.py compares them).
DOMAIN_HELP = f"ROS domain of the run (ROS_DOMAIN_ID), 0-{MAX_DOMAIN_ID} (default: $ROS_DOMAIN_ID, else 0)"
#: ``--database``'s help in every verb.
DATABASE_HELP = (
    "substructure database (SQLite; default $LSS_DATABASE, else "
    "${XDG_DATA_HOME:-~/.local/share}/lss/substructures.sqlite, created from the seed on first use)"
)
#: The stem of every default output path: runs/PLAN-YYYYmmdd-HHMMSS (as ``lss run``'s directory).
DEFAULT_OUT_STEM = "runs/PLAN-YYYYmmdd-HHMMSS"


def builtin_plan_names() -> list[str]:
    """The built-in plans' names (the files of msgs_config/config/plans), sorted."""
    from lss_core.config_paths import plans_dir

    return sorted(p.stem for p in plans_dir().glob("*.yaml"))


def plan_parent(default: str | None = None, note: str = "") -> argparse.ArgumentParser:
    """A parent parser with ``--plan NAME|FILE`` (``args.plan``; ``default`` when not given; ``note``
    ends the help, e.g. what the verb does without a plan)."""
    parser = argparse.ArgumentParser(add_help=False)
    names = ", ".join(builtin_plan_names())
    parser.add_argument(
        "--plan",
        metavar=PLAN_METAVAR,
        default=default,
        help=f"the assembly plan: a built-in name ({names}) or a plan YAML file (format: docs/formats.md)"
        + (f"; default {default}" if default is not None else "")
        + (f"; {note}" if note else ""),
    )
    return parser


def resolve_plan(text, sequences=None, option: str = "--plan"):
    """The plan ``--plan TEXT`` names (:class:`lss_core.plan.Plan`), the one resolver of every verb.

    A bare name (no directory, no suffix) is a built-in plan, anything else a file. An unknown
    name or a missing file is an InputError naming ``option`` and ``text`` and listing the
    built-in names; an error inside the file names the file, as :func:`lss_core.plan.load_plan`.
    ``sequences``: name -> list of type names (the database's), for a plan's ``sequence:``.
    """
    from lss_core.plan import load_plan, parse_plan
    from lss_core.yaml_io import read_yaml

    text = str(text)
    path = Path(text)
    names = builtin_plan_names()
    if not path.suffix and path.name == text:
        if text not in names:
            raise InputError(option, "plan", text, f"no such built-in plan (built-in: {', '.join(names)}; or a file)")
        return load_plan(text, sequences=sequences)
    if not path.is_file():
        what = "is a directory, not a plan file" if path.is_dir() else "no such file"
        raise InputError(option, "plan", text, f"{what} (or a built-in plan: {', '.join(names)})")
    return parse_plan(read_yaml(path), str(path), sequences)


def plan_text(args, command: str, legacy: str = "case") -> str | None:
    """``args.plan``, or the deprecated positional ``legacy`` (``lss simulate CASE``) with one line on stderr.

    Both given: an InputError naming the two.
    """
    old = getattr(args, legacy, None)
    if old is None:
        return args.plan
    if args.plan is not None:
        raise InputError("command line", "--plan", args.plan, f"and a positional plan {old!r}: give --plan only")
    warn_deprecated(f"lss {command} {legacy.upper()} is deprecated: use lss {command} --plan {old}")
    return old


def warn_deprecated(text: str) -> None:
    """One line on stderr about an old spelling that still works (for one more release)."""
    print(text, file=sys.stderr, flush=True)


class DeprecatedAlias(argparse.Action):
    """An old spelling of an option (``-o`` for ``--out``): stores into the new option's ``dest`` and
    says once per spelling, on stderr, what to write instead (``-o is deprecated: use --out``)."""

    def __init__(self, option_strings, dest, replacement: str, **kwargs) -> None:
        kwargs.setdefault("help", argparse.SUPPRESS)
        kwargs.setdefault("default", argparse.SUPPRESS)  # the new option's default stands
        super().__init__(option_strings, dest, **kwargs)
        self.replacement = replacement

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        said = getattr(namespace, "_deprecated_said", set())
        if option_string not in said:
            warn_deprecated(f"{option_string} is deprecated: use {self.replacement}")
            said.add(option_string)
            namespace._deprecated_said = said
        setattr(namespace, self.dest, values)


def out_parent(
    what: str, default: str, metavar: str = "PATH", more: str = "", deprecated=()
) -> argparse.ArgumentParser:
    """A parent parser with ``--out PATH`` (``args.out``, None when not given: the verb then takes
    ``default``, which the help shows after ``what``, then ``more``) and its old spellings
    ``deprecated`` (e.g. ``("-o", "--output")``)."""
    parser = argparse.ArgumentParser(add_help=False)
    help_text = f"{what} (default {default})" + (f"; {more}" if more else "")
    parser.add_argument("--out", metavar=metavar, default=None, help=help_text)
    if deprecated:
        parser.add_argument(*deprecated, dest="out", metavar=metavar, action=DeprecatedAlias, replacement="--out")
    return parser


def default_out(name, suffix: str = "", base="runs", now: float | None = None) -> Path:
    """The default output of a verb: ``runs/NAME-YYYYmmdd-HHMMSS`` + ``suffix`` (:data:`DEFAULT_OUT_STEM`).

    ``name`` goes through :func:`safe_name`; ``now`` is the time (s since the epoch, default now).
    A path that exists already gets ``-2``, ``-3``, ... before ``suffix``: a default never
    overwrites an earlier output.
    """
    stem = Path(base) / f"{safe_name(name)}-{time.strftime('%Y%m%d-%H%M%S', time.localtime(now))}"
    path, k = Path(f"{stem}{suffix}"), 1
    while path.exists():
        k += 1
        path = Path(f"{stem}-{k}{suffix}")
    return path


def domain_parent() -> argparse.ArgumentParser:
    """A parent parser with ``--domain N`` (``args.domain``, None when not given; :func:`domain_id`)."""
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("--domain", type=int, default=None, metavar="N", help=DOMAIN_HELP)
    return parser


def graph_parent() -> argparse.ArgumentParser:
    """A parent parser for a verb that joins a run's ROS graph: ``--domain``, ``--discovery``, ``--peer``."""
    from lss_cli.discovery import add_discovery_options

    parser = domain_parent()
    add_discovery_options(parser)
    return parser


def domain_id(args) -> int:
    """The run's ROS domain: ``--domain``, else ``$ROS_DOMAIN_ID``, else 0; InputError outside 0-232."""
    if getattr(args, "domain", None) is not None:
        source, value = "--domain", args.domain
    else:
        text = os.environ.get("ROS_DOMAIN_ID", "").strip()
        if not text:
            return 0
        source = "$ROS_DOMAIN_ID"
        try:
            value = int(text)
        except ValueError:
            raise InputError(source, "domain", text, f"must be an integer 0-{MAX_DOMAIN_ID}") from None
    if not 0 <= value <= MAX_DOMAIN_ID:
        raise InputError(
            source,
            "domain",
            value,
            f"must be 0-{MAX_DOMAIN_ID} (Fast DDS on Linux: the ports 7400 + 250 * domain + ... must fit in 65535)",
        )
    return value


# ----------------------------------------------------------------------------- the run's key

#: ``--key``'s help in every verb that talks to a running run.
KEY_HELP = (
    "the run's key: its file, or the run's directory DIR (DIR/run.key, which `lss run` writes); "
    "default $LSS_RUN_KEY_FILE. An authenticated run refuses an unsigned request"
)
#: ``--run-id``'s help in every verb that talks to a running run.
RUN_ID_HELP = (
    "the run's id (32 hex digits) or a file holding it: every MAC of a run is bound to it; default DIR/run.id "
    "when --key names the run directory DIR or its run.key, else $LSS_RUN_ID"
)


class RunKeySource:
    """The run key a command signs with (``key``, a :class:`lss_core.auth.RunKey` or None), the file it
    came from (``path``) and how it was found (``source``: ``--key`` or ``$LSS_RUN_KEY_FILE``), and the
    run id its MACs are bound to (``run_id``, None: none found) and where it came from (``run_id_source``)."""

    def __init__(self, key, path: Path | None, source: str | None, run_id=None, run_id_source=None) -> None:
        self.key, self.path, self.source = key, path, source
        self.run_id, self.run_id_source = run_id, run_id_source

    def signer(self):
        """The :class:`lss_core.auth.Signer` of this key and run id."""
        from lss_core.auth import Signer

        return Signer(self.key, self.run_id)

    def describe(self) -> str:
        """One line saying which key file and run id are used, or that none is and where the run's are."""
        from lss_core.auth import KEY_FILE_ENV, RUN_ID_ENV

        if self.path is None:
            return (
                f"no run key (neither --key nor ${KEY_FILE_ENV}): the request goes unsigned; an authenticated "
                f"run refuses it: give --key DIR/run.key (DIR: lss run's output directory) or set {KEY_FILE_ENV}"
            )
        line = f"signing with the run key {self.path} (from {self.source})"
        if self.run_id is None:
            return (
                line + f", bound to no run: no run id (give --run-id or --key DIR, DIR/run.id, or set ${RUN_ID_ENV}); "
                "a run started by lss run refuses what is not bound to it"
            )
        return line + f" for run {self.run_id} (from {self.run_id_source})"


def key_parent() -> argparse.ArgumentParser:
    """A parent parser with ``--key FILE|DIR`` and ``--run-id ID|FILE`` (``args.key``, ``args.run_id``;
    :func:`resolve_run_key`)."""
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("--key", metavar="FILE|DIR", default=None, help=KEY_HELP)
    parser.add_argument("--run-id", metavar="ID|FILE", default=None, help=RUN_ID_HELP)
    return parser


def resolve_run_key(args, environ=None) -> RunKeySource:
    """The run's key and id, found one way by every command that talks to a run.

    The key: ``--key PATH`` (``args.key``): a key file, or a run directory whose ``run.key`` is read;
    else the file ``$LSS_RUN_KEY_FILE`` names; else no key (``key`` None: the request goes unsigned).
    The run id (:data:`lss_core.auth.RUN_ID_FILE`): ``--run-id ID|FILE`` (``args.run_id``); else the
    ``run.id`` of the run directory the key is in (``--key DIR`` or ``DIR/run.key``); else
    ``$LSS_RUN_ID``; else none (the MACs are bound to no run: a run started by ``lss run`` refuses
    them). A named file or directory that is not a readable key or run id is an InputError naming the
    option and the path.
    """
    from lss_core.auth import KEY_FILE_ENV, RUN_ID_ENV, RUN_ID_FILE, RunKey, check_run_id, read_run_id

    given = getattr(args, "key", None)
    env = os.environ if environ is None else environ
    if given:
        option, text = "--key", str(given)
    elif env.get(KEY_FILE_ENV, ""):
        option, text = f"${KEY_FILE_ENV}", env[KEY_FILE_ENV]
    else:
        return RunKeySource(None, None, None)
    path = Path(text).expanduser()
    if path.is_dir():
        if not (path / "run.key").exists():
            raise InputError(
                option, "key", text, "is a directory without run.key (lss run writes DIR/run.key): name the key file"
            )
        path = path / "run.key"
    try:
        key = RunKey.from_file(path)
    except ValueError as exc:
        raise InputError(option, "key", text, str(exc)) from None
    run_id, run_id_source = None, None
    given_id = getattr(args, "run_id", None)
    beside = path.parent / RUN_ID_FILE
    if given_id:
        given_id = str(given_id)
        if Path(given_id).expanduser().is_file():
            run_id, run_id_source = read_run_id(Path(given_id).expanduser()), f"--run-id {given_id}"
        else:
            try:
                run_id, run_id_source = check_run_id(given_id, "--run-id"), "--run-id"
            except ValueError as exc:
                raise InputError("--run-id", "run_id", given_id, f"is neither a run id nor a file: {exc}") from None
    elif path.name == "run.key" and beside.is_file():
        run_id, run_id_source = read_run_id(beside), str(beside.resolve())
    elif env.get(RUN_ID_ENV, ""):
        try:
            run_id, run_id_source = check_run_id(env[RUN_ID_ENV], f"${RUN_ID_ENV}"), f"${RUN_ID_ENV}"
        except ValueError as exc:
            raise InputError(f"${RUN_ID_ENV}", "run_id", env[RUN_ID_ENV], str(exc)) from None
    return RunKeySource(key, path.resolve(), option, run_id, run_id_source)


def database_parent() -> argparse.ArgumentParser:
    """A parent parser with ``--database PATH`` (``args.database``; :func:`open_db`)."""
    parser = argparse.ArgumentParser(add_help=False)
    add_database_option(parser)
    return parser


def add_database_option(parser, default=None) -> None:
    """``--database PATH`` on ``parser`` (``default=argparse.SUPPRESS`` on a subcommand that repeats its parent's)."""
    parser.add_argument("--database", metavar="PATH", default=default, help=DATABASE_HELP)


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

    from lss_core.plan import parse_swap, swap_after_end

    if not swaps:
        return plan
    added = []
    for text in swaps:
        swap = parse_swap(text, len(plan.stages))
        reason = swap_after_end(swap.t, plan.h, plan.t_end)
        if reason:
            raise InputError("--swap", "swap", text, reason)
        added.append(swap)
    return replace(plan, swaps=tuple(plan.swaps) + tuple(added))


def write_plan_with_swaps(plan, path):
    """Write ``plan``'s source file again with its swaps (all of them) to ``path``; returns path."""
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
