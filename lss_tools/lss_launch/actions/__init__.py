"""The actions of a YAML launch file, one module each, registered with :func:`~.action.expose_action`.

Importing this package registers them; the import order is the order ``supported: ...`` lists them
in error messages. Adding an action: write a module with an ``@expose_action("name")`` subclass of
:class:`~.action.Action` (its ``Attributes`` model, ``parse`` and ``execute``) and import it here.
"""

# isort: off
# The registration order, kept by hand: the order of ``supported: ...`` in error messages.
from lss_launch.actions import arg, let, node, executable, include, group, push_ros_namespace  # noqa: F401

# isort: on
from lss_launch.actions.action import KNOWN_UNSUPPORTED_ACTIONS, REGISTRY, Action, parse_actions
from lss_launch.actions.arg import Arg, ArgInfo

__all__ = ["KNOWN_UNSUPPORTED_ACTIONS", "REGISTRY", "Action", "Arg", "ArgInfo", "parse_actions"]
