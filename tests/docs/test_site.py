"""The user guide's site: its navigation, the generated command reference, and links to repository files."""

from __future__ import annotations

import argparse
import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]
DOCS = REPO / "docs"
HOOKS = DOCS / "hooks"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"docs_hooks_{name}", HOOKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


cli_reference = _load("cli_reference")
repo_links = _load("repo_links")


class _MkdocsLoader(yaml.SafeLoader):
    """mkdocs.yml with its ``!!python/...`` tags read as plain values (the tests need only the nav)."""


_MkdocsLoader.add_multi_constructor("tag:yaml.org,2002:python/", lambda loader, suffix, node: None)


def mkdocs_config() -> dict:
    return yaml.load((REPO / "mkdocs.yml").read_text(), Loader=_MkdocsLoader)


def nav_pages(nav) -> list[str]:
    pages = []
    for item in nav:
        value = next(iter(item.values())) if isinstance(item, dict) else item
        if isinstance(value, list):
            pages += nav_pages(value)
        elif isinstance(value, str) and not re.match(r"^[a-z]+://", value):
            pages.append(value)
    return pages


def doc_pages() -> set[str]:
    """Every Markdown page under docs/ (the hooks excluded), POSIX paths relative to docs/."""
    return {p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md") if HOOKS not in p.parents}


def test_the_nav_lists_every_page_under_docs_and_nothing_else():
    config = mkdocs_config()
    listed = nav_pages(config["nav"])
    assert len(listed) == len(set(listed)), "a page is listed twice in mkdocs.yml's nav"
    generated = {cli_reference.PAGE}
    missing_from_nav = doc_pages() - set(listed)
    not_a_page = set(listed) - doc_pages() - generated
    assert not missing_from_nav, f"pages under docs/ that mkdocs.yml's nav does not list: {sorted(missing_from_nav)}"
    assert not not_a_page, f"mkdocs.yml's nav lists pages that do not exist: {sorted(not_a_page)}"
    assert cli_reference.PAGE in listed, "the generated command reference is not in the nav"


def test_the_site_uses_the_hooks_and_the_material_theme():
    config = mkdocs_config()
    assert config["theme"]["name"] == "material"
    assert set(config["hooks"]) == {"docs/hooks/cli_reference.py", "docs/hooks/repo_links.py"}
    assert config["docs_dir"] == "docs"


def _verbs() -> list[tuple[str, ...]]:
    from lss_cli.main import build_parser

    return cli_reference.commands(build_parser())


def test_the_command_reference_names_every_verb_and_subcommand():
    from lss_cli.main import SUBCOMMAND_MODULES

    page = cli_reference.render()
    paths = _verbs()
    assert len([p for p in paths if len(p) == 1]) == len(SUBCOMMAND_MODULES)
    missing = [p for p in paths if f"`lss {' '.join(p)}` {{#{cli_reference._anchor(p)}}}" not in page]
    assert not missing, f"the command reference has no section for: {missing}"


def test_the_command_reference_lists_each_option_with_its_help():
    parser = argparse.ArgumentParser(prog="lss")
    sub = parser.add_subparsers(dest="command")
    verb = sub.add_parser("frob", help="frob a plan", description="Frob <things> with *care*.")
    verb.add_argument("--plan", metavar="NAME|FILE", help="the plan (default %(default)s)", default="c5")
    verb.add_argument("--hidden", help=argparse.SUPPRESS)
    inner = verb.add_subparsers(dest="what")
    inner.add_parser("deep", help="a nested one").add_argument("item", help="an item")
    page = cli_reference.render(parser)
    assert "## `lss frob` {#lss-frob}" in page
    assert "### `lss frob deep` {#lss-frob-deep}" in page
    assert "- `--plan NAME|FILE`: the plan (default c5)" in page
    assert "Frob &lt;things&gt; with \\*care\\*." in page
    assert "--hidden" not in page
    assert "- `item`: an item" in page
    assert "- [`deep`](#lss-frob-deep): a nested one" in page


def test_the_command_reference_shows_no_path_of_this_checkout():
    assert str(REPO) not in cli_reference.render()


def test_every_link_to_a_repository_file_resolves():
    missing = {}
    for page in sorted(doc_pages()):
        _, broken = repo_links.rewrite((DOCS / page).read_text(), page, DOCS, REPO, None)
        if broken:
            missing[page] = broken
    assert not missing, f"links to repository files that do not exist: {missing}"


def test_repository_links_are_rewritten_and_broken_ones_reported():
    text = (
        "see [`tests/docs/`](../tests/docs/), [the make file](../Makefile), [model](model.md), "
        "[gone](../no_such_file.py), `[in code](../nope.py)`, [web](https://example.org/x)\n"
        "```\n[fenced](../nope_either.py)\n```\n"
    )
    out, missing = repo_links.rewrite(text, "page.md", DOCS, REPO, None)
    assert missing == ["../no_such_file.py"]
    assert "`tests/docs/`" in out and "[`tests/docs/`]" not in out
    assert "the make file (`Makefile`)" in out
    assert "[model](model.md)" in out and "[web](https://example.org/x)" in out
    assert "`[in code](../nope.py)`" in out and "[fenced](../nope_either.py)" in out
    out, _ = repo_links.rewrite(text, "page.md", DOCS, REPO, "https://example.org/lss")
    assert "[the make file](https://example.org/lss/blob/main/Makefile)" in out
    assert "(https://example.org/lss/tree/main/tests/docs)" in out


def test_the_topic_table_names_every_topic_and_service_of_the_graph():
    from lss_ros import ros_graph

    page = (DOCS / "topics.md").read_text()
    names = {v for k, v in vars(ros_graph).items() if k.endswith(("_TOPIC", "_SERVICE")) and isinstance(v, str)}
    names |= {"/lss/substructure_<i>/measurement", "/lss/substructure_<i>/control"}
    assert ros_graph.measurement_topic(3) == "/lss/substructure_3/measurement"
    missing = sorted(n for n in names if f"`{n}`" not in page)
    assert not missing, f"docs/topics.md does not list: {missing}"


def test_formats_md_is_not_the_site_index_and_the_old_docs_readme_is_gone():
    assert (DOCS / "index.md").is_file()
    assert not (DOCS / "README.md").exists(), "docs/README.md and docs/index.md would both be the site's index"
    index = (DOCS / "index.md").read_text()
    for page in ("formats.md", "model.md", "checks.md", "reference/cli.md", "benchmarks.md"):
        assert f"({page}" in index, f"docs/index.md does not link {page}"
    assert "not implemented yet" not in index.lower()


def test_the_site_builds_strictly(tmp_path):
    pytest.importorskip("mkdocs", reason="mkdocs is not installed: make docs installs requirements-docs.txt")
    pytest.importorskip("material", reason="mkdocs-material is not installed: make docs installs it")
    mkdocs = Path(sys.executable).parent / "mkdocs"
    command = [str(mkdocs)] if mkdocs.exists() else [sys.executable, "-m", "mkdocs"]
    done = subprocess.run(
        [*command, "build", "--strict", "-q", "-d", str(tmp_path / "site")],
        cwd=REPO,
        capture_output=True,
        text=True,
        env={**__import__("os").environ, "NO_MKDOCS_2_WARNING": "1"},
        timeout=300,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert (tmp_path / "site" / "reference" / "cli" / "index.html").is_file()
