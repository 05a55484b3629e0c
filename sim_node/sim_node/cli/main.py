"""``lss``: the project's command line.

Each subcommand lives in its own module under :mod:`sim_node.cli` and
exposes ``register(subparsers)``, which adds its parser and sets
``func(args) -> int`` as the parser default.
"""

from __future__ import annotations

import argparse
import os
import importlib
import sys

from sim_node.dynamics.errors import InputError  # importing sim_node pins BLAS to one thread

#: Subcommand modules, in the order ``lss --help`` lists them.
SUBCOMMAND_MODULES = (
    "sim_node.cli.db",
    "sim_node.cli.modes",
    "sim_node.cli.simulate",
    "sim_node.cli.run",
    "sim_node.cli.controller",
    "sim_node.cli.launch",
    "sim_node.cli.bag",
    "sim_node.cli.plot",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lss",
        description="Modular dynamic modelling (MDMA) of on-orbit assembly of large space structures.",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    subparsers.required = True
    for name in SUBCOMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"lss {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into e.g. head
        sys.stdout = open(os.devnull, "w")
        return 0
    except KeyboardInterrupt:
        print(f"lss {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
