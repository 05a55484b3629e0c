"""docs/formats.md is generated from the schema models and must match them."""

from __future__ import annotations

from pathlib import Path

from pydantic import BaseModel

from lss_core import plan, schema_docs, seed, stage_rule
from lss_core.elements import plate as plate_kind
from lss_core.elements import schema as element_schema
from lss_core.elements import truss as truss_kind

DOC = Path(__file__).resolve().parents[2] / "docs" / "formats.md"


def test_docs_formats_md_is_up_to_date_with_the_schema():
    assert DOC.is_file(), "docs/formats.md is missing: run python -m lss_core.schema_docs"
    assert DOC.read_text() == schema_docs.render(), "docs/formats.md is out of date: run python -m lss_core.schema_docs"


def test_the_check_mode_reports_a_stale_file(tmp_path):
    out = tmp_path / "formats.md"
    assert schema_docs.main(["--out", str(out), "--check"]) == 1
    assert schema_docs.main(["--out", str(out)]) == 0
    assert schema_docs.main(["--out", str(out), "--check"]) == 0
    out.write_text(out.read_text().replace("time step, s", "time step"))
    assert schema_docs.main(["--out", str(out), "--check"]) == 1


def _schema_models():
    for module in (plan, seed, stage_rule, element_schema, truss_kind, plate_kind):
        for value in vars(module).values():
            if isinstance(value, type) and issubclass(value, BaseModel) and value.__module__ == module.__name__:
                yield value


def test_every_field_of_every_format_model_has_a_description_and_appears_in_the_doc():
    text = schema_docs.render()
    models = list(_schema_models())
    assert len(models) > 15
    for model in models:
        for name, field in model.model_fields.items():
            assert field.description, f"{model.__name__}.{name} has no description"
            assert f"| `{name}` | " in text, f"{model.__name__}.{name} is not documented"
        is_base = any(other is not model and issubclass(other, model) for other in models)
        if not model.__name__.startswith("_") and not is_base:
            assert f"### {model.__name__}" in text, model.__name__
