"""The ``lss`` command lines written in README.md and the docs pages' code blocks."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
#: A shell prompt before a command in an example (``A$ lss run ...``).
PROMPT = re.compile(r"^(?:[A-Za-z0-9_-]*\$\s+)")


def code_lines(text: str):
    """(line number, line) of every line inside a fenced (```) or indented (4 spaces) code block.

    Indented blocks are recognised only after a blank line, outside lists' continuation lines that
    hold fenced blocks; that is the Markdown these pages use.
    """
    in_fence = False
    fence_lang = ""
    previous_blank = True
    in_indented = False
    for number, line in enumerate(text.splitlines(), 1):
        stripped = line.strip()
        if stripped.startswith("```"):
            in_fence = not in_fence
            fence_lang = stripped[3:].strip() if in_fence else ""
            in_indented = False
            previous_blank = False
            continue
        if in_fence:
            if fence_lang in ("", "text", "bash", "sh", "console", "shell"):
                yield number, line
            continue
        if line.startswith("    ") and (previous_blank or in_indented) and stripped:
            in_indented = True
            yield number, line
        elif stripped:
            in_indented = False
        previous_blank = not stripped


def lss_commands(path: Path) -> list[tuple[int, list[str]]]:
    """(line number, argv after ``lss``) of every ``lss ...`` (or ``.venv/bin/lss ...``) line in ``path``'s code."""
    found = []
    for number, line in code_lines(path.read_text()):
        text = PROMPT.sub("", line.strip())
        for prefix in ("lss ", ".venv/bin/lss "):
            if text.startswith(prefix):
                argv = shlex.split(text[len(prefix) :], comments=True)
                found.append((number, argv))
    return found
