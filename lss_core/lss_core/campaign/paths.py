"""Paths into a plan's YAML mapping: ``controller.gains.last.kp``, ``loads[0].force``, ``stages[*].material.density``.

A path is dotted keys with ``[i]`` list indices (0-based, as YAML lists are
read); ``stages[*]`` stands for every stage (substructure instance) of the
plan. Below ``stages[i]`` the keys other than ``type`` and ``start`` are a
path into that instance's substructure *type* definition (the seed form of
``msgs_config/config/substructures.yaml``: ``material.youngs_modulus``,
``material.density``, ``damping.stiffness_proportional``, ``section.area``):
the instance then gets a derived type of its own (:mod:`lss_core.campaign.types`).
"""

from __future__ import annotations

import copy
import re
from dataclasses import dataclass

#: Every stage: one value per substructure instance.
EVERY = "*"
#: Keys of a plan's stage entry; any other key below ``stages[i]`` goes into the type definition.
STAGE_KEYS = ("type", "start")

_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[(?:\d+|\*)\])*)")
_INDEX = re.compile(r"\[(\d+|\*)\]")


@dataclass(frozen=True)
class PlanPath:
    """A parsed path: ``tokens`` are keys (str), list indices (int) and :data:`EVERY`."""

    text: str
    tokens: tuple

    def __str__(self) -> str:
        return self.text

    @property
    def is_stage(self) -> bool:
        """A path below ``stages[...]`` (applied after a ``sequence`` is expanded into stages)."""
        return len(self.tokens) >= 2 and self.tokens[0] == "stages"

    @property
    def is_material(self) -> bool:
        """A path into an instance's type definition (``stages[i].material.density``)."""
        return self.is_stage and len(self.tokens) >= 3 and self.tokens[2] not in STAGE_KEYS

    @property
    def type_tokens(self) -> tuple:
        """The part of a material path inside the type definition (``("material", "density")``)."""
        return self.tokens[2:] if self.is_material else ()

    @property
    def every(self) -> bool:
        return EVERY in self.tokens

    def for_instance(self, i: int) -> PlanPath:
        """This path with ``stages[*]`` replaced by ``stages[i]`` (i 0-based)."""
        tokens = tuple(i if t == EVERY else t for t in self.tokens)
        return PlanPath(format_tokens(tokens), tokens)


def format_tokens(tokens) -> str:
    """``("loads", 0, "force")`` -> ``"loads[0].force"``."""
    out = ""
    for t in tokens:
        if isinstance(t, int) or t == EVERY:
            out += f"[{t}]"
        else:
            out += ("." if out else "") + t
    return out


def parse_path(text: str) -> PlanPath:
    """Parse ``text``; ValueError with the reason for a malformed one.

    ``[*]`` is allowed only as ``stages[*]``, the first element.
    """
    if not isinstance(text, str) or not text:
        raise ValueError("must be a dotted path such as controller.gains.last.kp or loads[0].force")
    tokens: list = []
    for part in text.split("."):
        m = _TOKEN.fullmatch(part)
        if m is None:
            raise ValueError(f"{part!r} is not a key with optional [index] (keys: letters, digits, _)")
        tokens.append(m.group(1))
        for idx in _INDEX.findall(m.group(2)):
            tokens.append(EVERY if idx == EVERY else int(idx))
    for k, t in enumerate(tokens):
        if t == EVERY and not (k == 1 and tokens[0] == "stages"):
            raise ValueError("[*] is allowed only as stages[*] (every substructure instance)")
    return PlanPath(text, tuple(tokens))


class PathError(KeyError):
    """A path that does not lead anywhere in the mapping (``reason`` says where it stops)."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def get_value(data, tokens, default=PathError):
    """The value at ``tokens`` in the nested dicts/lists ``data``; ``default`` if absent (PathError if not given)."""
    node = data
    for k, t in enumerate(tokens):
        where = format_tokens(tokens[:k]) or "the plan"
        if isinstance(t, int):
            if not isinstance(node, list) or not 0 <= t < len(node):
                if default is not PathError:
                    return default
                size = len(node) if isinstance(node, list) else 0
                raise PathError(f"{where} has no entry [{t}] ({size} entries)")
            node = node[t]
        else:
            if not isinstance(node, dict) or t not in node:
                if default is not PathError:
                    return default
                raise PathError(f"{where} has no key {t!r}")
            node = node[t]
    return copy.deepcopy(node)


def set_value(data, tokens, value) -> None:
    """Set ``tokens`` in ``data`` to ``value``, creating missing mappings (never list entries).

    A list index must exist: ``loads[2].force`` on a plan with two loads is a PathError.
    """
    node = data
    for k, t in enumerate(tokens[:-1]):
        nxt = tokens[k + 1]
        where = format_tokens(tokens[: k + 1])
        if isinstance(t, int):
            if not isinstance(node, list) or not 0 <= t < len(node):
                size = len(node) if isinstance(node, list) else 0
                raise PathError(f"{format_tokens(tokens[:k]) or 'the plan'} has no entry [{t}] ({size} entries)")
            node = node[t]
        else:
            if not isinstance(node, dict):
                raise PathError(f"{format_tokens(tokens[:k]) or 'the plan'} is not a mapping")
            if node.get(t) is None:
                if isinstance(nxt, int):
                    raise PathError(f"{where} is not a list (the plan has none here)")
                node[t] = {}
            node = node[t]
    last = tokens[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or not 0 <= last < len(node):
            size = len(node) if isinstance(node, list) else 0
            raise PathError(f"{format_tokens(tokens[:-1])} has no entry [{last}] ({size} entries)")
    elif not isinstance(node, dict):
        raise PathError(f"{format_tokens(tokens[:-1]) or 'the plan'} is not a mapping")
    node[last] = copy.deepcopy(value)
