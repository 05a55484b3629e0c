"""The seed file's format comment: ``repeat`` is a sibling of ``types``, and the paths it names exist (issue 12 item 22)."""

from __future__ import annotations

import re
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
SEED = ROOT / "msgs_config" / "config" / "substructures.yaml"


def test_repeat_is_documented_as_a_sibling_of_types():
    header = [line for line in SEED.read_text().splitlines() if line.startswith("#")]
    text = "\n".join(header)
    assert "exactly one of these two keys" in text
    types_line = next(line for line in header if line.lstrip("# ").startswith("types:"))
    repeat_line = next(line for line in header if line.lstrip("# ").startswith("repeat:"))
    assert "repeat" not in types_line.split("a list")[0]  # not on the types line, as if it went under types
    assert len(repeat_line) - len(repeat_line.lstrip("# ")) == len(types_line) - len(types_line.lstrip("# "))
    # and the file itself uses it that way
    seqs = yaml.safe_load(SEED.read_text())["assembly_sequences"]
    assert all(("types" in s) != ("repeat" in s) for s in seqs.values())


def test_paths_named_in_the_comment_exist():
    text = SEED.read_text()
    for path in re.findall(r"\b[\w/]+\.(?:py|md)\b", text):
        assert (ROOT / path).exists(), path
