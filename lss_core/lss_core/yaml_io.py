"""Reading the project's YAML files: YAML 1.2 numbers, duplicate keys refused.

PyYAML's default (YAML 1.1) reads ``7.0e10`` as a string and ``yes`` as a
boolean; every configuration file of the project (seed, plans, parameters)
is read with :func:`read_yaml` instead, so numbers are numbers and errors
name the file and line.
"""

from __future__ import annotations

import re
from pathlib import Path

import yaml

from lss_core.errors import InputError


class StrictLoader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 numbers/booleans and duplicate-key errors."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            self._reject_duplicate_keys(node)
        return super().construct_mapping(node, deep=deep)

    def _reject_duplicate_keys(self, node):
        seen = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = self.construct_object(key_node, deep=True)
            try:
                hash(key)
            except TypeError:
                continue  # the base class reports unhashable keys
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    "while constructing a mapping",
                    node.start_mark,
                    f"found duplicate key {key!r} (first given on line {seen[key] + 1})",
                    key_node.start_mark,
                )
            seen[key] = key_node.start_mark.line


def _install_yaml12_resolvers(loader) -> None:
    bool_tag, float_tag, int_tag = (f"tag:yaml.org,2002:{t}" for t in ("bool", "float", "int"))
    loader.yaml_implicit_resolvers = {
        first: [(tag, rx) for tag, rx in resolvers if tag not in (bool_tag, float_tag, int_tag)]
        for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
    }
    loader.add_implicit_resolver(bool_tag, re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF"))
    loader.add_implicit_resolver(
        int_tag, re.compile(r"^(?:[-+]?(?:0|[1-9][0-9_]*)|0x[0-9a-fA-F_]+)$"), list("-+0123456789")
    )
    loader.add_implicit_resolver(
        float_tag,
        re.compile(
            r"""^(?:[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+
                |[-+]?[0-9][0-9_]*\.[0-9_]*
                |[-+]?\.[0-9][0-9_]*(?:[eE][-+]?[0-9]+)?
                |[-+]?\.(?:inf|Inf|INF)
                |\.(?:nan|NaN|NAN))$""",
            re.X,
        ),
        list("-+0123456789."),
    )


_install_yaml12_resolvers(StrictLoader)


def read_yaml(path) -> object:
    """Read a YAML file; unreadable files and syntax errors raise InputError.

    A syntax error names the file and the 1-based line, with that line's text
    as the value.
    """
    src = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(src, "(file)", src, f"cannot read the file: {exc}") from exc
    return parse_yaml_text(text, src)


#: Most nodes a document may hold once its aliases are expanded (a seed or plan holds thousands):
#: an alias "bomb" (each level a list of the one before) stays small as a node graph but
#: explodes when validated, hashed or printed.
MAX_EXPANDED_NODES = 1_000_000
#: Deepest nesting of collections a document may have.
MAX_DEPTH = 64


def _line(text: str, mark) -> str:
    lines = text.splitlines()
    return lines[mark.line].strip()[:80] if mark.line < len(lines) else ""


def _expanded_size(root, source: str, text: str = "") -> int:
    """Nodes of the document rooted at ``root`` with every alias expanded; InputError past the limits.

    Memoised per node, so it costs the node graph's size, not the expansion's. Iterative (an
    explicit stack), so a deep document cannot exhaust Python's recursion limit here.
    """
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    stack = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if key in size:
            continue
        children = []
        if isinstance(node, yaml.SequenceNode):
            children = node.value
        elif isinstance(node, yaml.MappingNode):
            children = [n for pair in node.value for n in pair]
        if not done:
            stack.append((node, True))
            stack.extend((c, False) for c in children if id(c) not in size)
            continue
        size[key] = 1 + sum(size[id(c)] for c in children)
        depth[key] = 1 + max((depth[id(c)] for c in children), default=0)
        if size[key] > MAX_EXPANDED_NODES:
            raise InputError(
                source,
                f"line {node.start_mark.line + 1}",
                _line(text, node.start_mark),
                f"expands to more than {MAX_EXPANDED_NODES:,} values (aliases of aliases?): refused",
            )
        if depth[key] > MAX_DEPTH:
            raise InputError(
                source,
                f"line {node.start_mark.line + 1}",
                _line(text, node.start_mark),
                f"nests deeper than {MAX_DEPTH} levels: refused",
            )
    return size[id(root)]


def _load(text: str, source: str) -> object:
    loader = StrictLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _expanded_size(node, source, text)
        return loader.construct_document(node)
    finally:
        loader.dispose()


def parse_yaml_text(text: str, source: str) -> object:
    """Parse YAML text (see :func:`read_yaml`); ``source`` names it in errors.

    Refused with an InputError too: a document that expands beyond :data:`MAX_EXPANDED_NODES`
    values or nests deeper than :data:`MAX_DEPTH`, and a scalar Python cannot hold (an integer
    beyond its 4300-digit limit).
    """
    try:
        return _load(text, source)
    except RecursionError:
        raise InputError(source, "(yaml)", "(the document)", f"nests deeper than {MAX_DEPTH} levels: refused") from None
    except ValueError as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(source, "(yaml)", "(a scalar)", f"a value cannot be read: {exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        problem = getattr(exc, "problem", None) or str(exc)
        if mark is None:
            raise InputError(source, "(yaml)", None, f"YAML syntax error: {problem}") from exc
        lines = text.splitlines()
        shown = lines[mark.line].strip() if mark.line < len(lines) else ""
        raise InputError(
            source, f"line {mark.line + 1}", shown, f"YAML syntax error at column {mark.column + 1}: {problem}"
        ) from exc
