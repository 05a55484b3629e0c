"""``lss db``: create, inspect, extend and verify the substructure database.

::

    lss db init [--force] [--seed FILE]   create the database from the seed YAML
    lss db list [--json]                  types and assembly sequences
    lss db show TYPE [--json]             one type in full
    lss db import FILE.yaml               add or replace types / sequences
    lss db check [--json]                 verify; exit status 1 on a problem

Every command takes ``--database PATH`` (default
:func:`~lss_core.database.default_database_path`). ``list``, ``show``,
``import`` and ``check`` create a missing database from the seed first.
"""

from __future__ import annotations

import argparse
import json
import sys
from itertools import groupby
from pathlib import Path

from lss_cli.common import add_database_option

# lss_core.database (scipy, the seed) is imported where it is used: every ``lss`` command imports this
# module to register its parser, and ``lss launch`` (on a run's start-up path) needs none of it.

#: Display units of a type's parameters and geometry fields.
UNITS = {
    "youngs_modulus": "Pa",
    "density": "kg/m^3",
    "area": "m^2",
    "damping_beta": "s",
    "poisson_ratio": "",
    "bays": "",
    "bay_length": "m",
    "width": "m",
    "length": "m",
    "size_x": "m",
    "size_y": "m",
    "thickness": "m",
    "gap": "m",
    "flexural_rigidity": "N m",
}


def register(subparsers) -> None:
    """Add the ``db`` command and its subcommands to ``lss``."""
    parser = subparsers.add_parser(
        "db",
        help="substructure database: init, list, show, import, check",
        description="The substructure database (SQLite): substructure types with their stored matrices, "
        "and named assembly sequences.",
    )
    add_database_option(parser)
    sub = parser.add_subparsers(dest="db_command", metavar="DB_COMMAND")
    sub.required = True
    # After the subcommand too (lss db list --database P); SUPPRESS keeps a value given before it.
    common = argparse.ArgumentParser(add_help=False)
    add_database_option(common, default=argparse.SUPPRESS)

    p = sub.add_parser("init", parents=[common], help="create the database from the seed YAML")
    p.add_argument("--force", action="store_true", help="replace an existing database (atomically)")
    p.add_argument(
        "--seed",
        metavar="FILE",
        default=None,
        help="seed YAML (default $LSS_SEED, else substructures.yaml in the configuration directory)",
    )
    p.set_defaults(func=cmd_init)

    p = sub.add_parser("list", parents=[common], help="list substructure types and assembly sequences")
    p.add_argument("--json", action="store_true", help="print JSON instead of tables")
    p.set_defaults(func=cmd_list)

    p = sub.add_parser("show", parents=[common], help="show one substructure type")
    p.add_argument("type", metavar="TYPE", help="substructure type name")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_show)

    p = sub.add_parser("import", parents=[common], help="add or replace types and sequences from a YAML file")
    p.add_argument("file", metavar="FILE.yaml", help="file in the seed format")
    p.set_defaults(func=cmd_import)

    p = sub.add_parser("check", parents=[common], help="verify integrity, hashes and rebuilt matrices")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=cmd_check)


def _database_path(args) -> Path:
    from lss_core.database import default_database_path

    return Path(args.database) if getattr(args, "database", None) else default_database_path()


def _open(args, readonly: bool = True):
    """Open the database, creating it from the seed (with a note on stderr) if missing."""
    from lss_core.database import default_seed_path, open_database

    path = _database_path(args)
    existed = path.exists()
    db = open_database(path, create=True, readonly=readonly)
    if not existed:
        print(f"created {path} from {default_seed_path()}", file=sys.stderr)
    return db


# --------------------------------------------------------------------------
# Commands


def cmd_init(args) -> int:
    """``lss db init``: create (``--force``: re-create) the database from the seed."""
    from lss_core.database import create_database, default_seed_path, open_database

    seed = Path(args.seed) if args.seed else default_seed_path()
    path = create_database(_database_path(args), seed, force=args.force)
    with open_database(path, create=False) as db:
        n_types, n_seqs = len(db.type_names()), len(db.list_sequences())
    print(f"created {path} from {seed}: {n_types} substructure types, {n_seqs} assembly sequences")
    return 0


def cmd_list(args) -> int:
    """``lss db list``: a table of types and one of sequences (or ``--json``)."""
    with _open(args) as db:
        types, sequences = db.list_types(), db.list_sequences()
    if args.json:
        _print_json(
            {
                "database": str(db.path),
                "types": [type_json(t) for t in types],
                "sequences": [s.as_dict() for s in sequences],
            }
        )
        return 0
    print(f"database: {db.path}\n")
    print(
        _table(
            ("TYPE", "KIND", "NODES", "DOF", "RODS", "MASS [kg]", "LENGTH [m]", "HASH"),
            [
                (t.name, t.kind, t.n_nodes, t.n_dof, t.n_rods, f"{t.mass_kg:.4f}", f"{t.length:g}", t.content_hash[:12])
                for t in types
            ],
            right=(2, 3, 4, 5, 6),
        )
    )
    print()
    print(
        _table(
            ("SEQUENCE", "STAGES", "TYPES", "DESCRIPTION"),
            [(s.name, len(s.types), _composition(s.types), s.description) for s in sequences],
            right=(1,),
        )
    )
    return 0


def cmd_show(args) -> int:
    """``lss db show TYPE``: parameters, frames, DOF, mass, rigid-body modes, hash, sequences."""
    with _open(args) as db:
        info = db.show(args.type)
    if args.json:
        _print_json(info)
    else:
        print("\n".join(format_show(info)))
    return 0


def cmd_import(args) -> int:
    """``lss db import FILE``: one transaction; nothing is written if the file has an error."""
    with _open(args, readonly=False) as db:
        report = db.import_yaml(args.file)
    print(f"imported {report.source} into {db.path}")
    for label, names in (
        ("types added", report.types_added),
        ("types replaced", report.types_replaced),
        ("types unchanged", report.types_unchanged),
        ("sequences added", report.sequences_added),
        ("sequences replaced", report.sequences_replaced),
        ("sequences unchanged", report.sequences_unchanged),
    ):
        if names:
            print(f"  {label}: {', '.join(names)}")
    return 0


def cmd_check(args) -> int:
    """``lss db check``: exit status 0 if the database is sound, 1 if a problem was found."""
    with _open(args) as db:
        report = db.check()
    if args.json:
        _print_json(report.as_dict())
    else:
        for problem in report.problems:
            print(f"PROBLEM: {problem}")
        verdict = "OK" if report.ok else f"{len(report.problems)} problem(s)"
        print(f"{report.path}: {verdict} ({report.types_checked} types, {report.sequences_checked} sequences checked)")
    return 0 if report.ok else 1


# --------------------------------------------------------------------------
# Formatting


def type_json(summary) -> dict:
    """One type of ``db list --json``: the summary's fields, the length as ``length_m`` (as in ``db show --json``)."""
    d = summary.as_dict()
    d["length_m"] = d.pop("length")
    return d


def format_show(info: dict) -> list:
    """Lines of ``lss db show`` for a :meth:`SubstructureDatabase.show` dict."""
    lines = [f"{info['name']} ({info['kind']})"]
    if info["description"]:
        lines.append(f"  {info['description']}")
    lines += [
        f"  source:  {info['source']}",
        f"  created: {info['created']}",
        f"  hash:    {info['content_hash']}",
        "geometry:",
    ]
    for key, value in info["geometry"].items():
        shown = f"{len(value)} (see --json)" if isinstance(value, list) else f"{value:g} {UNITS.get(key, '')}"
        lines.append(f"  {key:<16}{shown}".rstrip())
    lines.append("parameters:")
    for key, value in info["parameters"].items():
        lines.append(f"  {key:<18}{value:g} {UNITS.get(key, '')}".rstrip())
    lines.append("frames:")
    for name, frame in info["frames"].items():
        where = f"frame {frame['spec']}" if isinstance(frame["spec"], int) else f"{len(frame['nodes'])} nodes"
        lines.append(f"  {name:<10}{where:<10}nodes {' '.join(str(n) for n in frame['nodes'])}")
    lines += [
        f"nodes {info['n_nodes']}, DOF {info['n_dof']}, "
        + (f"plate elements {info['n_elements']}" if info.get("n_elements") else f"rods {info['n_rods']}")
        + f", length {info['length_m']:g} m",
        f"mass {info['mass_kg']:.4f} kg",
        f"rigid-body modes {info['rigid_body_modes']}",
        "matrices:",
    ]
    for name, m in info["matrices"].items():
        lines.append(f"  {name:<16}{m['shape'][0]}x{m['shape'][1]}, nnz {m['nnz']}, sha256 {m['sha256'][:16]}")
    used = ", ".join(f"{s['name']} (x{s['count']})" for s in info["sequences"]) or "(none)"
    lines.append(f"sequences: {used}")
    return lines


def _composition(types) -> str:
    """``a a a b`` -> ``"a x3, b"``."""
    runs = [(name, len(list(group))) for name, group in groupby(types)]
    return ", ".join(name if n == 1 else f"{name} x{n}" for name, n in runs)


def _table(headers, rows, right=()) -> str:
    """Plain-text table; columns with index in ``right`` are right-aligned."""
    cells = [tuple(str(c) for c in headers)] + [tuple(str(c) for c in r) for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    lines = []
    for r in cells:
        parts = [c.rjust(w) if i in right else c.ljust(w) for i, (c, w) in enumerate(zip(r, widths))]
        lines.append("  ".join(parts).rstrip())
    return "\n".join(lines)


def _print_json(obj) -> None:
    print(json.dumps(obj, indent=2))
