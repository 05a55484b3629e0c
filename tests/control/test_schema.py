"""Configuration errors from the schema name the file, the field and the value."""

import pytest
from pydantic import Field

from lss_core.errors import InputError
from lss_core.schema import Schema, validate


class Inner(Schema):
    force: float = Field(gt=0)


class Outer(Schema):
    name: str
    loads: list[Inner] = []


def test_a_bad_nested_value_is_reported_with_its_dotted_path():
    with pytest.raises(InputError) as err:
        validate(Outer, {"name": "x", "loads": [{"force": 1.0}, {"force": -2.0}]}, "p.yaml", "plan")
    assert (err.value.source, err.value.field, err.value.value) == ("p.yaml", "plan.loads[1].force", -2.0)
    assert "greater than 0" in err.value.reason


def test_an_unknown_key_is_refused_by_name():
    with pytest.raises(InputError) as err:
        validate(Outer, {"name": "x", "colour": "red"}, "p.yaml", "plan")
    assert (err.value.field, err.value.value, err.value.reason) == ("plan.colour", "red", "unknown key")


def test_a_missing_key_prints_as_missing():
    with pytest.raises(InputError, match=r"p\.yaml: plan\.name = missing"):
        validate(Outer, {}, "p.yaml", "plan")
