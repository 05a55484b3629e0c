"""Reading a YAML launch file: the YAML itself, the ``launch:`` root, then every action's entity."""

from __future__ import annotations

import os
from dataclasses import dataclass

import yaml

from lss_launch.actions import Action, ArgInfo, parse_actions
from lss_launch.errors import LaunchFileError


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader (what launch_yaml uses), but a repeated key is an error."""


def _construct_mapping(loader, node, deep=False):
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=True)
        if key in seen and key != "<<":
            raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}", key_node.start_mark)
        seen.add(key)
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


@dataclass
class LaunchFile:
    """A parsed launch file: its absolute path and its top-level actions."""

    path: str
    actions: list[Action]

    def arguments(self) -> list[ArgInfo]:
        """The ``arg`` actions of this file (also inside groups; not those of included files)."""
        return [info for a in self.actions for info in a.arguments(a.condition is not None)]


def load(path) -> LaunchFile:
    """Read and check a YAML launch file (every action, attribute and substitution, also in branches
    whose condition will be false)."""
    path = os.path.abspath(os.fspath(path))
    if path.endswith((".py", ".xml")):
        raise LaunchFileError(
            path,
            "file",
            os.path.basename(path),
            "only YAML launch files are supported by lss launch (not Python or XML)",
        )
    try:
        with open(path, encoding="utf-8") as f:
            tree = yaml.load(f, Loader=_Loader)
    except FileNotFoundError:
        raise LaunchFileError(path, "file", path, "no such launch file") from None
    except OSError as exc:
        raise LaunchFileError(path, "file", path, f"cannot be read: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise LaunchFileError(path, "yaml", None, f"not valid YAML: {exc}") from None
    if not isinstance(tree, dict) or len(tree) != 1:
        raise LaunchFileError(
            path,
            "(root)",
            tree if not isinstance(tree, dict) else list(tree),
            "a launch file is a mapping with the single key 'launch'",
        )
    ((root, body),) = tree.items()
    if root != "launch":
        raise LaunchFileError(path, "(root)", root, "the root key must be 'launch'")
    if body is None:
        body = []
    if not isinstance(body, list):
        raise LaunchFileError(path, "launch", body, "must be a list of actions (- node: {...})")
    return LaunchFile(path, parse_actions(body, path, "launch"))
