"""Seed-file schema parts every element kind's type schema shares (docs/formats.md).

The base model of the seed file's models, structural damping, frame names
and the checks on the required frames and on root against tip.
"""

from __future__ import annotations

import re
from typing import Annotated

from pydantic import AfterValidator, Field, Strict

from lss_core.dynamics.substructure import REQUIRED_FRAMES
from lss_core.schema import Real, Schema, field_error

_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]*$")


def check_name(what: str):
    """A validator of names (types, sequences, frames): letters, digits, '_', '.', '-'."""

    def check(value: str) -> str:
        if not _NAME_RE.match(value):
            raise ValueError(
                f"{what} names must be strings of letters, digits, '_', '.', '-' starting with a letter or '_'"
            )
        return value

    return AfterValidator(check)


FrameName = Annotated[str, Strict(), check_name("frame")]


class SeedSchema(Schema):
    """Base of the seed file's models: an unknown key's error lists the allowed ones."""

    list_allowed_keys = True


class DampingSchema(SeedSchema):
    """``damping``: stiffness-proportional damping C = beta K."""

    stiffness_proportional: Real = Field(ge=0, description="beta, s")


def required_frames(frames: dict) -> dict:
    """``frames`` if it names every frame of REQUIRED_FRAMES; FieldError naming the first missing."""
    for key in REQUIRED_FRAMES:
        if key not in frames:
            raise field_error((key,), None, f"required frame missing; every type needs: {', '.join(REQUIRED_FRAMES)}")
    return frames


FRAMES_TEXT = "interface and I/O frames; root, tip, sensor and actuator are required, more names are allowed"


def node_index_text(n_nodes: int) -> str:
    return f"the index of one of the {n_nodes} nodes,"


def check_root_tip(frames: dict, spec: dict) -> None:
    """Root and tip frames (node tuples in ``frames``) have one node count and no common node.

    ``spec`` holds the tip frame as written in the file (shown in the error).
    """
    root, tip = frames["root"], frames["tip"]
    shown = spec["tip"] if isinstance(spec["tip"], int) else list(spec["tip"])
    if len(root) != len(tip):
        raise field_error(
            ("frames", "tip"),
            shown,
            f"tip frame has {len(tip)} nodes but root frame has {len(root)}; they are joined node by node "
            "and must have the same node count",
        )
    if set(root) & set(tip):
        raise field_error(("frames", "tip"), shown, "root and tip frames must not share nodes")
