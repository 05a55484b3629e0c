"""Links from a docs page to a file of the repository outside ``docs/`` (``../tests/...``, ``../Makefile``).

On GitHub such a relative link opens the file; the built site has no copy of it, and mkdocs would warn
(a failure under ``--strict``) without checking that the file exists. This mkdocs hook checks every such
link against the working tree and warns when its target does not exist (so ``mkdocs build --strict``
fails on a broken link to the repository too). A link that resolves is rewritten: to
``{repo_url}/blob/main/PATH`` (``tree`` for a folder) when ``mkdocs.yml`` sets ``repo_url``, else to the
path as inline code, since the site has nothing to link to.
"""

from __future__ import annotations

import logging
import posixpath
import re
from pathlib import Path

log = logging.getLogger("mkdocs.hooks.repo_links")

#: An inline Markdown link or image: [text](target) or [text](target "title"); not reference-style links.
#: Scanned left to right, so a code span (text, not a link) and a link whose text holds a code span are both
#: taken whole.
TOKEN = re.compile(
    r"(?P<code>`[^`\n]*`)"
    r"|(?P<bang>!?)\[(?P<text>[^\]\n]*)\]\((?P<target>[^)\s]+)(?P<title>\s+\"[^\"]*\")?\)"
)
FENCE = re.compile(r"^(```|~~~)")


def repo_target(page_src: str, target: str, docs_dir: Path, repo_root: Path) -> str | None:
    """The repository-relative path a link points to when it leaves ``docs_dir``, else None.

    ``page_src`` is the page's path under ``docs_dir`` (POSIX); ``target`` the link's target. External
    links, absolute links and links that stay inside ``docs_dir`` give None (mkdocs checks those).
    """
    if re.match(r"^[a-zA-Z][a-zA-Z0-9+.-]*:", target) or target.startswith(("/", "#")):
        return None
    path = target.split("#", 1)[0].split("?", 1)[0]
    if not path:
        return None
    docs_rel = docs_dir.resolve().relative_to(repo_root.resolve()).as_posix()
    joined = posixpath.normpath(posixpath.join(docs_rel, posixpath.dirname(page_src), path))
    if joined.startswith("../") or joined == "..":
        return joined  # outside the repository: reported as missing
    if joined == docs_rel or joined.startswith(docs_rel + "/"):
        return None
    return joined


def rewrite(markdown: str, page_src: str, docs_dir: Path, repo_root: Path, repo_url: str | None) -> tuple[str, list]:
    """``markdown`` with its links to repository files rewritten, and the list of targets that do not exist."""
    missing = []
    out = []
    in_fence = False

    def replace(match: re.Match) -> str:
        if match.group("code"):
            return match.group(0)
        target = match.group("target")
        rel = repo_target(page_src, target, docs_dir, repo_root)
        if rel is None:
            return match.group(0)
        full = repo_root / rel
        if rel.startswith("..") or not full.exists():
            missing.append(target)
            return match.group(0)
        if repo_url:
            kind = "tree" if full.is_dir() else "blob"
            anchor = "#" + target.split("#", 1)[1] if "#" in target else ""
            return f"{match.group('bang')}[{match.group('text')}]({repo_url.rstrip('/')}/{kind}/main/{rel}{anchor})"
        text = match.group("text")
        shown = rel + ("/" if full.is_dir() else "")
        if text.strip("`").rstrip("/") in (rel, posixpath.basename(rel)):
            return f"`{shown}`"
        return f"{text} (`{shown}`)"

    for line in markdown.split("\n"):
        if FENCE.match(line.lstrip()):
            in_fence = not in_fence
            out.append(line)
            continue
        if in_fence:
            out.append(line)
            continue
        out.append(TOKEN.sub(replace, line))
    return "\n".join(out), missing


def on_page_markdown(markdown, page, config, files):
    """mkdocs hook: check and rewrite the page's links to repository files."""
    docs_dir = Path(config["docs_dir"])
    repo_root = Path(config["config_file_path"]).resolve().parent
    text, missing = rewrite(markdown, page.file.src_uri, docs_dir, repo_root, config.get("repo_url"))
    for target in missing:
        log.warning("Doc file '%s' links to '%s', which is not a file of the repository.", page.file.src_uri, target)
    return text
