"""README.md is a newcomer's page: short, its links resolve, its commands are the code's commands."""

from __future__ import annotations

import contextlib
import io
import re
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from doc_commands import REPO, lss_commands

from lss_cli.main import build_parser

README = REPO / "README.md"
#: Issue 20 item 7: "README at most about 300 lines".
MAX_README_LINES = 300
#: Inline Markdown links and images, [text](target); code spans are skipped before matching.
LINK = re.compile(r"!?\[[^\]\n]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
CODE_SPAN = re.compile(r"`[^`\n]*`")
DOC_FILES = [README, *sorted((REPO / "docs").rglob("*.md"))]


def github_slug(heading: str) -> str:
    """The id GitHub (and mkdocs.yml's pymdownx slugify) gives a heading: lower case, punctuation dropped."""
    text = re.sub(r"\{#[^}]*\}\s*$", "", heading).strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(markdown: str) -> set[str]:
    """The heading ids of a Markdown file (explicit ``{#id}`` included)."""
    found = set()
    in_fence = False
    for line in markdown.splitlines():
        if line.lstrip().startswith("```"):
            in_fence = not in_fence
            continue
        m = re.match(r"^#{1,6}\s+(.*)$", line)
        if m and not in_fence:
            found.add(github_slug(m.group(1)))
            explicit = re.search(r"\{#([^}]+)\}\s*$", m.group(1))
            if explicit:
                found.add(explicit.group(1))
    return found


def relative_links(path: Path) -> list[str]:
    links = []
    in_fence = False
    for line in path.read_text().splitlines():
        if line.lstrip().startswith("```"):
            in_fence = not in_fence
            continue
        if not in_fence:
            links += LINK.findall(CODE_SPAN.sub("", line))
    return [t for t in links if not re.match(r"^[a-zA-Z][a-zA-Z0-9+.-]*:", t)]


def test_readme_is_at_most_300_lines():
    lines = README.read_text().count("\n")
    assert lines <= MAX_README_LINES, f"README.md has {lines} lines; move the detail into docs/ (at most 300)"


def test_every_relative_link_of_the_readme_resolves():
    links = relative_links(README)
    assert links, "README.md links to no file: the link pattern does not match"
    broken = []
    for target in links:
        path, _, anchor = target.partition("#")
        file = (README.parent / path).resolve() if path else README
        if not file.exists():
            broken.append(f"{target}: no such file")
        elif anchor and file.suffix == ".md" and anchor not in anchors(file.read_text()):
            broken.append(f"{target}: no heading #{anchor} in {file.relative_to(REPO)}")
    assert not broken, "README.md has broken links:\n" + "\n".join(broken)


def test_the_link_check_sees_a_broken_link(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("# Title\n\nsee [a](missing.md), [b](#title) and `[c](not_a_link.md)`\n")
    assert relative_links(page) == ["missing.md", "#title"]
    assert "title" in anchors(page.read_text())
    assert github_slug("5. Time integration: generalized-α (Eq. 14-21)") == "5-time-integration-generalized-α-eq-14-21"


def _parse(argv: list[str]):
    """Parse ``lss argv`` as the command line would: (namespace or None, what argparse printed)."""
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            return build_parser().parse_args(argv), err.getvalue()
    except SystemExit:
        return None, err.getvalue()


@pytest.mark.parametrize("path", DOC_FILES, ids=lambda p: str(p.relative_to(REPO)))
def test_every_lss_command_in_the_documents_parses_in_its_current_spelling(path):
    bad = []
    for number, argv in lss_commands(path):
        args, said = _parse(argv)
        where = f"{path.relative_to(REPO)}:{number}: lss {' '.join(argv)}"
        if args is None:
            bad.append(f"{where}: {said.strip().splitlines()[-1] if said.strip() else 'refused'}")
        elif said.strip():  # a deprecation line: the documents use the current spelling
            bad.append(f"{where}: {said.strip()}")
        elif getattr(args, "case", None) is not None:  # lss simulate CASE, the old positional plan
            bad.append(f"{where}: the plan is given positionally; write --plan {args.case}")
    assert not bad, "commands in the documents that lss does not take as written:\n" + "\n".join(bad)


def test_the_readme_shows_commands_and_the_check_refuses_a_wrong_one():
    assert len(lss_commands(README)) >= 4, "README.md should show the tour's commands in code blocks"
    assert _parse(["simulate", "--plan", "c5", "--bogus"])[0] is None
    assert _parse(["nosuchverb"])[0] is None


def test_the_readme_command_table_names_only_real_verbs():
    text = README.read_text()
    table = text[text.index("## Commands at a glance") :]
    table = table[: table.index("\n## ", 1)]
    named = set(re.findall(r"^\| `lss ([a-z]+)`", table, flags=re.M))
    verbs = set(next(a for a in build_parser()._actions if hasattr(a, "choices") and a.choices).choices)
    assert named, "the README's command table lists no verb"
    assert named <= verbs, f"README lists verbs lss does not have: {sorted(named - verbs)}"


def test_the_readme_says_first_that_the_venv_has_no_ros2_command():
    text = README.read_text()
    assert "no `ros2` command" in text
    assert text.index("no `ros2` command") < text.index("## Quick start")


def test_the_workspace_readme_names_every_package_it_links():
    text = (REPO / "ros2_ws" / "README.md").read_text()
    links = sorted(p.name for p in (REPO / "ros2_ws" / "src").iterdir() if p.is_symlink())
    words = {3: "three", 4: "four", 5: "five", 6: "six", 7: "seven", 8: "eight"}
    assert links, "ros2_ws/src links no package"
    missing = [name for name in links if f"`src/{name}` -> `../../{name}`" not in text]
    assert not missing, f"ros2_ws/README.md does not list the links {missing}"
    assert f"the {words.get(len(links), len(links))} packages" in text
