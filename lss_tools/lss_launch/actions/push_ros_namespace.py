"""``push-ros-namespace``: later nodes of the scope go below NAMESPACE."""

from __future__ import annotations

from lss_launch.actions.action import Action, expose_action
from lss_launch.entity import ConditionAttributes, Entity
from lss_launch.errors import LaunchFileError
from lss_launch.names import namespace_problem, prefix_namespace


class PushNamespaceAttributes(ConditionAttributes):
    namespace: str


@expose_action("push-ros-namespace")
class PushRosNamespace(Action):
    """Appends to the launch configuration ``ros_namespace`` (as launch_ros does)."""

    Attributes = PushNamespaceAttributes

    def __init__(self, entity: Entity, namespace):
        super().__init__(entity)
        self.namespace = namespace

    @classmethod
    def parse(cls, e: Entity) -> PushRosNamespace:
        return cls(e, e.subst("namespace"))

    def execute(self, context, scope) -> None:
        pushed = context.evaluate(self.namespace, scope)
        ns = prefix_namespace(scope.configs.get("ros_namespace"), pushed)
        problem = namespace_problem(ns)
        if problem:
            raise LaunchFileError(self.file, f"{self.field}.namespace", pushed, f"resulting namespace {ns!r} {problem}")
        scope.configs["ros_namespace"] = ns
