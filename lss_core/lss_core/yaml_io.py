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


def parse_yaml_text(text: str, source: str) -> object:
    """Parse YAML text (see :func:`read_yaml`); ``source`` names it in errors."""
    try:
        return yaml.load(text, Loader=StrictLoader)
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
