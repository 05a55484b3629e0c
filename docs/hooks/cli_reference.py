"""The command reference (``reference/cli.md``), generated from the ``lss`` argparse parsers at build time.

An mkdocs hook (``hooks:`` in ``mkdocs.yml``): ``on_files`` adds the page to the site from
:func:`lss_cli.main.build_parser`, so the reference always shows the parsers of the checked-out
code and never goes stale. It needs ``lss_cli`` importable (``make setup`` installs it editable
into ``.venv``; ``make docs`` runs mkdocs from there).

``python docs/hooks/cli_reference.py`` prints the page.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
from pathlib import Path

#: Where the page appears in the site (``docs/`` relative); mkdocs.yml's nav names it.
PAGE = "reference/cli.md"
#: The width argparse wraps usage lines to, fixed so the page does not depend on the terminal.
USAGE_WIDTH = 100
#: Repository root: absolute paths under it in help texts (defaults such as the seed file) are shown relative.
REPO_ROOT = Path(__file__).resolve().parents[2]

_MARKDOWN_SPECIAL = re.compile(r"([\\*_\[\]#])")


def _escape(text: str) -> str:
    """Help text as Markdown: backtick spans stay code; elsewhere HTML and emphasis characters are escaped."""
    parts = text.split("`")
    if len(parts) % 2 == 0:  # an unpaired backtick: treat the whole text as plain
        parts = [text.replace("`", "'")]
    out = []
    for i, part in enumerate(parts):
        if i % 2:
            out.append(f"`{part}`")
        else:
            part = part.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
            out.append(_MARKDOWN_SPECIAL.sub(r"\\\1", part))
    return "".join(out)


def _relative(text: str) -> str:
    return text.replace(f"{REPO_ROOT}{os.sep}", "")


def _subparsers(parser: argparse.ArgumentParser) -> argparse._SubParsersAction | None:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action
    return None


def _children(sub: argparse._SubParsersAction) -> list[tuple[str, argparse.ArgumentParser, str]]:
    """(name, parser, help) of each subcommand in registration order; an alias is not a command of its own.

    ``sub.choices`` holds every subcommand, ``_choices_actions`` only those added with ``help=``.
    """
    helps = {choice.dest: choice.help for choice in sub._choices_actions}
    seen, children = set(), []
    for name, child in sub.choices.items():
        if id(child) in seen:
            continue
        seen.add(id(child))
        if helps.get(name) == argparse.SUPPRESS:
            continue
        children.append((name, child, helps.get(name) or ""))
    return children


def commands(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    """Every command path under ``parser``, depth first in registration order: ``("db",), ("db", "init"), ...``."""
    found = []
    sub = _subparsers(parser)
    if sub is None:
        return found
    for name, child, _ in _children(sub):
        found.append((*path, name))
        found.extend(commands(child, (*path, name)))
    return found


def _anchor(path: tuple[str, ...]) -> str:
    return "lss-" + "-".join(path)


def _render_parser(parser: argparse.ArgumentParser, path: tuple[str, ...], summary: str) -> list[str]:
    level = "#" * min(len(path) + 1, 6)
    title = " ".join(("lss", *path))
    lines = [f"{level} `{title}` {{#{_anchor(path)}}}", ""]
    if summary:
        lines += [_escape(summary[0].upper() + summary[1:]) + ".", ""]
    formatter = parser._get_formatter()
    lines += ["```text", _relative(parser.format_usage().strip()), "```", ""]
    if parser.description:
        if isinstance(formatter, argparse.RawDescriptionHelpFormatter):
            lines += ["```text", _relative(parser.description.strip()), "```", ""]
        else:
            lines += [_escape(_relative(" ".join(parser.description.split()))), ""]
    sub = _subparsers(parser)
    for group, title_text in (
        ([a for a in parser._actions if not a.option_strings], "Arguments"),
        ([a for a in parser._actions if a.option_strings], "Options"),
    ):
        items = []
        for action in group:
            if action.help == argparse.SUPPRESS or isinstance(action, argparse._HelpAction):
                continue
            if isinstance(action, argparse._SubParsersAction):
                for name, _, help_text in _children(action):
                    items.append(
                        f"- [`{name}`](#{_anchor((*path, name))})" + (f": {_escape(help_text)}" if help_text else "")
                    )
                continue
            invocation = formatter._format_action_invocation(action)
            help_text = _escape(_relative(" ".join(formatter._expand_help(action).split()))) if action.help else ""
            items.append(f"- `{invocation}`" + (f": {help_text}" if help_text else ""))
        if items:
            lines += [f"**{title_text}**", "", *items, ""]
    if parser.epilog:
        lines += ["```text", _relative(parser.epilog.strip()), "```", ""]
    if sub is not None:
        for name, child, help_text in _children(sub):
            lines += _render_parser(child, (*path, name), help_text)
    return lines


def render(parser: argparse.ArgumentParser | None = None) -> str:
    """The reference page as Markdown: one section per command and subcommand of ``parser`` (default ``lss``)."""
    saved = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(USAGE_WIDTH + 2)  # argparse wraps to COLUMNS - 2
    try:
        if parser is None:
            from lss_cli.main import build_parser

            parser = build_parser()
        lines = [
            "# Command reference",
            "",
            "Generated from the `lss` command's own argument parsers when the site is built",
            "(`docs/hooks/cli_reference.py`), so it matches the code it was built from.",
            "`lss COMMAND --help` prints the same on a terminal.",
            "",
            "```text",
            parser.format_usage().strip(),
            "```",
            "",
        ]
        children = _children(_subparsers(parser))
        lines += [f"- [`lss {name}`](#{_anchor((name,))}): {_escape(help_text)}" for name, _, help_text in children]
        lines.append("")
        for name, child, help_text in children:
            lines += _render_parser(child, (name,), help_text)
        return "\n".join(lines).rstrip() + "\n"
    finally:
        if saved is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = saved


def on_files(files, config):
    """mkdocs hook: add the generated page to the site's files."""
    from mkdocs.structure.files import File

    files.append(File.generated(config, PAGE, content=render()))
    return files


if __name__ == "__main__":
    sys.stdout.write(render())
