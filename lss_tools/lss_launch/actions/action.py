"""The base of every launch action, the action registry and the parsing of action lists.

As in ros2/launch's frontend, an action class is registered under its YAML name with
``@expose_action("node")``; it declares its attributes as an ``Attributes`` model, builds itself from
a validated :class:`~lss_launch.entity.Entity` in ``parse`` and performs itself in ``execute``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import TYPE_CHECKING, ClassVar

from lss_launch.entity import ConditionAttributes, Entity, SubstText, to_bool
from lss_launch.errors import LaunchFileError

if TYPE_CHECKING:
    from lss_launch.actions.arg import ArgInfo
    from lss_launch.context import LaunchContext, Scope

#: YAML action name -> action class, in registration order.
REGISTRY: dict[str, type[Action]] = {}

#: ros2 launch actions that lss launch does not implement (rejected with a dedicated message).
KNOWN_UNSUPPORTED_ACTIONS = (
    "set_env",
    "set-env",
    "unset_env",
    "unset-env",
    "append_env",
    "prepend_env",
    "timer",
    "log",
    "shutdown",
    "set_parameter",
    "set_parameters_from_file",
    "set_remap",
    "set_use_sim_time",
    "set_ros_log_dir",
    "push_ros_namespace",
    "node_container",
    "composable_node_container",
    "load_composable_node",
    "composable_node",
    "lifecycle_node",
    "for",
    "for_each",
    "reset",
    "register_event_handler",
    "set_launch_configuration",
)


def expose_action(name: str) -> Callable[[type[Action]], type[Action]]:
    """Class decorator: the action class for ``- name: {...}`` entries."""

    def register(cls: type[Action]) -> type[Action]:
        if name in REGISTRY:
            raise RuntimeError(f"launch action {name!r} registered twice ({REGISTRY[name]} and {cls})")
        cls.kind = name
        REGISTRY[name] = cls
        return cls

    return register


class Action(ABC):
    """A parsed action: where it is (file, field), its condition, and how it performs itself."""

    kind: ClassVar[str] = ""
    Attributes: ClassVar[type[ConditionAttributes]] = ConditionAttributes

    def __init__(self, entity: Entity):
        self.file = entity.file
        self.field = entity.field
        self.condition = _condition(entity)

    @classmethod
    def prepare(cls, data):
        """The attribute mapping from the YAML value of the action (an action may accept a shorthand)."""
        return {} if data is None else data

    @classmethod
    @abstractmethod
    def parse(cls, entity: Entity) -> Action:
        """The action from its validated entity; checks what the attribute types cannot."""

    @abstractmethod
    def execute(self, context: LaunchContext, scope: Scope) -> None:
        """Perform the action (its condition holds)."""

    def arguments(self, conditional: bool) -> list[ArgInfo]:
        """The ``arg`` actions this action declares (for ``--show-args``); most declare none."""
        return []

    def visit(self, context: LaunchContext, scope: Scope) -> None:
        """Execute the action if its ``if`` / ``unless`` condition allows it."""
        if self.condition is not None:
            kind, s = self.condition
            value = to_bool(context.evaluate(s, scope), s)
            if value != (kind == "if"):
                return
        self.execute(context, scope)


def _condition(e: Entity) -> tuple[str, SubstText] | None:
    c_if, c_unless = e.subst("if"), e.subst("unless")
    if c_if is not None and c_unless is not None:
        raise e.error("unless", c_unless.raw, "if and unless cannot be used together")
    if c_if is not None:
        return ("if", c_if)
    if c_unless is not None:
        return ("unless", c_unless)
    return None


def parse_actions(items: list, file: str, field: str) -> list[Action]:
    """The actions of a list (the file's ``launch:`` or a group's ``children``)."""
    return [parse_action(item, file, f"{field}[{i}]") for i, item in enumerate(items)]


def parse_action(item, file: str, field: str) -> Action:
    """One ``- kind: {attributes}`` entry."""
    if not isinstance(item, dict) or len(item) != 1:
        raise LaunchFileError(file, field, item, "an action is a mapping with one key, the action type (e.g. node:)")
    ((kind, data),) = item.items()
    cls = REGISTRY.get(kind)
    if cls is None:
        if kind in KNOWN_UNSUPPORTED_ACTIONS:
            reason = f"{kind!r} is a ros2 launch action that lss launch does not support"
        else:
            reason = "unknown action"
        raise LaunchFileError(file, field, kind, f"{reason} (supported: {', '.join(REGISTRY)})")
    where = f"{field}.{kind}"
    data = cls.prepare(data)
    if not isinstance(data, dict):
        raise LaunchFileError(file, where, data, f"the attributes of {kind} must be a mapping")
    return cls.parse(Entity.parse(data, cls.Attributes, file, where, kind))
