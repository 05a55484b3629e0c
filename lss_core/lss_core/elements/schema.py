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

#: The range every physical quantity of a substructure type must lie in (inclusive, SI units):
#: wide enough for any material and size a space structure is built from, narrow enough that
#: a typo (a plate 1e-300 m thick, a modulus in the wrong unit by 1e9) is refused before it
#: makes matrices whose solves overflow.
PHYSICAL_BOUNDS = {
    "youngs_modulus": (1e6, 1e13),  # Pa: from soft polymers to beyond diamond (1.2e12)
    "density": (1.0, 1e5),  # kg/m^3: from foams to beyond osmium (22,590)
    "area": (1e-10, 1.0),  # m^2: a rod's cross-section
    "thickness": (1e-5, 1.0),  # m: a plate's thickness
    "length": (1e-3, 1e4),  # m: a bay, a side, a width, a substructure's length
    "gap": (0.0, 10.0),  # m: a panel joint's rigid link
    "damping_beta": (0.0, 1.0),  # s: stiffness-proportional damping
}


def bounded(quantity: str, description: str, default=...):
    """A pydantic Field for a physical ``quantity`` of :data:`PHYSICAL_BOUNDS`; the bounds end its description."""
    low, high = PHYSICAL_BOUNDS[quantity]
    return Field(default, ge=low, le=high, description=f"{description} ({low:g} .. {high:g})")


class SeedSchema(Schema):
    """Base of the seed file's models: an unknown key's error lists the allowed ones."""

    list_allowed_keys = True


class DampingSchema(SeedSchema):
    """``damping``: stiffness-proportional damping C = beta K."""

    stiffness_proportional: Real = bounded("damping_beta", "beta, s")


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
