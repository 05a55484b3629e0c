"""``lss``: the project's command line.

Each subcommand lives in its own module under :mod:`lss_cli` and
exposes ``register(subparsers)``, which adds its parser and sets
``func(args) -> int`` as the parser default.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from lss_core.control.applied import LawFailure
from lss_core.errors import InputError  # importing sim_node pins BLAS to one thread

#: Subcommand modules, in the order ``lss --help`` lists them.
SUBCOMMAND_MODULES = (
    "lss_cli.db",
    "lss_cli.modes",
    "lss_cli.linearize",
    "lss_cli.stability",
    "lss_cli.view_mode",
    "lss_cli.simulate",
    "lss_cli.campaign",
    "lss_cli.run",
    "lss_cli.control",
    "lss_cli.host",
    "lss_cli.controller",
    "lss_cli.launch",
    "lss_cli.bag",
    "lss_cli.plot",
    "lss_cli.bench",
)


class LssArgumentParser(argparse.ArgumentParser):
    """argparse's parser whose errors are one line: ``lss VERB: error: WHAT (see lss VERB --help)``.

    Every subcommand's parser is one (``add_subparsers`` makes its parsers of the parent's class).
    """

    def error(self, message: str):
        first = " ".join(str(message).split())
        self.exit(2, f"{self.prog}: error: {first} (see `{self.prog} --help`)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = LssArgumentParser(
        prog="lss",
        description="Modular dynamic modelling (MDMA) of on-orbit assembly of large space structures.",
        epilog="Every verb spells its shared options the same way (lss_cli.common): --plan NAME|FILE (a built-in "
        "plan or a plan YAML file), --out PATH (each verb's default in its --help), --domain N (the run's "
        "ROS_DOMAIN_ID: --domain, else $ROS_DOMAIN_ID, else 0), --database PATH.",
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
    except LawFailure as exc:  # the run itself failed (timeout policy abort): not bad input
        print(f"lss {args.command}: error: {exc}", file=sys.stderr)
        return 3
    except BrokenPipeError:  # output piped into e.g. head
        sys.stdout = open(os.devnull, "w")
        return 0
    except KeyboardInterrupt:
        print(f"lss {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
