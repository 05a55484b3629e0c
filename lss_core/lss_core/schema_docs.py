"""Markdown reference of the configuration formats, rendered from the schema models.

``python -m lss_core.schema_docs`` writes ``docs/formats.md`` (``--check``
only compares); a test fails when the file is out of date with the models,
so the documentation of every field (type, default, constraints,
description with unit) has one source: the :class:`~lss_core.schema.Schema`
models in :mod:`lss_core.plan`, :mod:`lss_core.stage_rule` and
:mod:`lss_core.seed` and :mod:`lss_core.campaign.spec`.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from pydantic import BaseModel

#: JSON-schema keywords shown in the "constraints" column, and how.
_CONSTRAINTS = {
    "exclusiveMinimum": "> {}",
    "minimum": ">= {}",
    "exclusiveMaximum": "< {}",
    "maximum": "<= {}",
    "minItems": "at least {} items",
    "maxItems": "at most {} items",
    "pattern": "matches `{}`",
}


def _ref_name(ref: str) -> str:
    return ref.rsplit("/", 1)[-1]


def _type(node: dict) -> str:
    """A short type text for a JSON-schema node (links to other tables as [Name](#name))."""
    if "$ref" in node:
        name = _ref_name(node["$ref"])
        return f"[{name}](#{name.lower()})"
    if "const" in node:
        return f"`{json.dumps(node['const'])}`"
    if "enum" in node:
        return " | ".join(f"`{json.dumps(v)}`" for v in node["enum"])
    for key in ("anyOf", "oneOf"):
        if key in node:
            return " | ".join(_type(n) for n in node[key])
    kind = node.get("type")
    if kind == "array":
        if "prefixItems" in node:
            return "[" + ", ".join(_type(n) for n in node["prefixItems"]) + "]"
        return f"list of {_type(node.get('items', {}))}"
    if kind == "object":
        values = node.get("additionalProperties")
        return f"mapping name → {_type(values)}" if isinstance(values, dict) else "mapping"
    if kind == "null":
        return "none"
    return {"number": "number", "integer": "integer", "string": "string", "boolean": "boolean"}.get(kind, "any")


def _constraints(node: dict) -> str:
    found = []
    for n in [node, *node.get("anyOf", []), *node.get("oneOf", [])]:
        found += [fmt.format(n[k]) for k, fmt in _CONSTRAINTS.items() if k in n]
        items = n.get("items")
        if isinstance(items, dict) and "prefixItems" in items:
            pass  # a fixed-length list: its type says how many
        elif isinstance(items, dict):
            found += [f"each {fmt.format(items[k])}" for k, fmt in _CONSTRAINTS.items() if k in items]
        values = n.get("additionalProperties")
        if isinstance(values, dict):
            found += [f"each {fmt.format(values[k])}" for k, fmt in _CONSTRAINTS.items() if k in values]
    return ", ".join(dict.fromkeys(found))


def _cell(text: str) -> str:
    """Text for a table cell: reST ``code`` as Markdown `code`, pipes escaped, one line."""
    return str(text).replace("``", "`").replace("|", "\\|").replace("\n", " ")


def _default(prop: dict, required: bool) -> str:
    if required:
        return "required"
    if "default" not in prop:
        return ""
    value = prop["default"]
    return "none" if value is None else f"`{json.dumps(value)}`"


def _refs(node) -> list[str]:
    """Names of the definitions ``node`` refers to, in order of appearance."""
    if isinstance(node, dict):
        out = [_ref_name(node["$ref"])] if "$ref" in node else []
        for value in node.values():
            out += _refs(value)
        return out
    if isinstance(node, list):
        return [r for item in node for r in _refs(item)]
    return []


def model_tables(model: type[BaseModel], level: int = 3) -> str:
    """Markdown: one table (field, type, default, constraints, description) per model below ``model``."""
    schema = model.model_json_schema()
    defs = schema.pop("$defs", {})
    defs[schema["title"]] = schema
    order: list[str] = []
    todo = [schema["title"]]
    while todo:
        name = todo.pop(0)
        if name in order:
            continue
        order.append(name)
        todo += [r for r in _refs(defs[name].get("properties", {})) if r not in order]
    parts = []
    for name in order:
        node = defs[name]
        required = set(node.get("required", ()))
        rows = [
            f"| `{field}` | {_cell(_type(prop))} | {_cell(_default(prop, field in required))} | "
            f"{_cell(_constraints(prop))} | {_cell(prop.get('description', ''))} |"
            for field, prop in node.get("properties", {}).items()
        ]
        parts.append(
            "\n".join(
                [
                    f"{'#' * level} {name}",
                    "",
                    _cell(node.get("description", "")),
                    "",
                    "| field | type | default | constraints | description, unit |",
                    "|---|---|---|---|---|",
                    *rows,
                ]
            )
        )
    return "\n\n".join(parts) + "\n"


def render() -> str:
    """The text of docs/formats.md."""
    from lss_core.campaign.metrics import results_table_markdown
    from lss_core.campaign.spec import CampaignFileSchema
    from lss_core.plan import PlanFileSchema
    from lss_core.seed import SeedFileSchema

    return "\n".join(
        [
            "# Configuration formats",
            "",
            "<!-- Generated by `python -m lss_core.schema_docs` from the schema models; do not edit. -->",
            "",
            "Every file is validated against these tables: an unknown key, a value of the wrong type or",
            "out of range is reported as `FILE: dotted.field = VALUE: reason`. Numbers are finite",
            "(no .nan, .inf), a string is never read as a number and `yes`/`no` are not booleans.",
            "Cross-field rules (stage starts, substructure numbers, registered laws, node indices,",
            "known types, mechanisms, matching interfaces) are listed in the model descriptions and",
            "in `lss_core.plan` / `lss_core.seed`.",
            "",
            "## Assembly plans (`msgs_config/config/plans/*.yaml`)",
            "",
            model_tables(PlanFileSchema),
            "## Substructure seed and import files (`msgs_config/config/substructures.yaml`)",
            "",
            model_tables(SeedFileSchema),
            "## Campaign files (`msgs_config/config/campaigns/*.yaml`)",
            "",
            "What `lss campaign run SPEC.yaml` takes; [Campaigns](campaigns.md) explains paths, grids,",
            "distributions and material dispersions.",
            "",
            model_tables(CampaignFileSchema),
            "### The results table (`DIR/results.parquet`)",
            "",
            "One row per finished case (pyarrow; `pandas.read_parquet` reads it):",
            "",
            results_table_markdown(),
        ]
    )


def default_path() -> Path:
    """``docs/formats.md`` of the source tree this module belongs to."""
    return Path(__file__).resolve().parents[2] / "docs" / "formats.md"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="Write (or --check) docs/formats.md from the schema models.")
    parser.add_argument("--out", type=Path, default=default_path(), help="output file (default: docs/formats.md)")
    parser.add_argument("--check", action="store_true", help="only report whether the file is up to date")
    args = parser.parse_args(argv)
    text = render()
    if args.check:
        current = args.out.read_text() if args.out.is_file() else ""
        if current != text:
            print(f"{args.out} is out of date: run python -m lss_core.schema_docs", file=sys.stderr)
            return 1
        return 0
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
