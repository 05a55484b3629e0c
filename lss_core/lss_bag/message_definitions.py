"""ROS 2 message definitions for MCAP schemas, found on disk (no ROS needed).

A type name such as ``lss_msgs/msg/SubstructureMeasurement`` (or the short
``lss_msgs/SubstructureMeasurement``) is looked up as
``share/<pkg>/msg/<Type>.msg`` under every ROS prefix
(:func:`lss_core.config_paths.ros_prefixes`: ``$AMENT_PREFIX_PATH``, then
``sys.prefix``).

The schema text (MCAP schema encoding ``ros2msg``) is built the way
rosbag2_storage_mcap's ``MessageDefinitionCache::get_full_text`` builds it:
the type's own ``.msg`` text verbatim, then for every dependency not yet
written, depth first, ``"\\n"``, a line of exactly 80 ``=``, a line
``MSG: pkg/Type`` and that type's text (recursively). As in rosbag2, the
dependencies of one message are visited in sorted order of their
``pkg/Type`` names (rosbag2 keeps them in a ``std::set``). Field types are
resolved with arrays (``T[]``, ``T[N]``, ``T[<=N]``), bounded strings
(``string<=N``) and constants understood, a type name without a package
taken from the same package, and ``Header`` meaning ``std_msgs/Header``.

:func:`import_message_class` imports a type's Python module only when the
ament index lists the type (``share/ament_index/resource_index/rosidl_interfaces/<pkg>``
under a ROS prefix): a type name advertised by a peer never names a module to import.

The RIHS01 type hash comes from the ``share/<pkg>/msg/<Type>.json`` that
rosidl installs next to the ``.msg`` (``type_hashes[0].hash_string``).
"""

from __future__ import annotations

import functools
import importlib
import json
import re
from pathlib import Path

from lss_core.config_paths import ros_prefixes

__all__ = [
    "AMENT_INTERFACES_INDEX",
    "SEPARATOR",
    "MessageDefinitionNotFound",
    "MessageTypeNotInstalled",
    "dependencies",
    "find_interface_file",
    "import_message_class",
    "installed_interfaces",
    "is_installed_message",
    "message_definition_text",
    "normalize_type_name",
    "search_prefixes",
    "split_type_name",
    "type_description_hash",
]

#: Where rosidl lists each interface package's interfaces, under a ROS prefix.
AMENT_INTERFACES_INDEX = Path("share/ament_index/resource_index/rosidl_interfaces")
#: The line between definitions in a ros2msg schema: exactly 80 ``=``.
SEPARATOR = "=" * 80

PRIMITIVE_TYPES = frozenset(
    {
        "bool",
        "byte",
        "char",
        "float32",
        "float64",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "string",
        "wstring",
    }
)

_TYPE_NAME = re.compile(r"^([A-Za-z][A-Za-z0-9_]*)/(?:(msg|srv|action)/)?([A-Za-z][A-Za-z0-9_]*)$")
_FIELD_TYPE = re.compile(r"^([A-Za-z0-9_/]+?)(?:<=\d+)?(?:\[[^\]]*\])?$")
_MAX_DEPTH = 50


class MessageDefinitionNotFound(LookupError):
    """No ``.msg`` (or ``.json``) file for a type in any search prefix."""


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """``'pkg/msg/Type'`` or ``'pkg/Type'`` -> ``('pkg', 'msg', 'Type')``."""
    match = _TYPE_NAME.match(type_name)
    if not match:
        raise ValueError(f"not a ROS 2 interface type name: {type_name!r} (expected pkg/msg/Type)")
    package, namespace, name = match.groups()
    return package, namespace or "msg", name


def normalize_type_name(type_name: str) -> str:
    """The full name ``pkg/msg/Type`` used for topics and MCAP schema names."""
    package, namespace, name = split_type_name(type_name)
    return f"{package}/{namespace}/{name}"


def search_prefixes() -> list[Path]:
    """The ROS prefixes, in :func:`lss_core.config_paths.ros_prefixes` order."""
    return ros_prefixes()


def find_interface_file(type_name: str, extension: str = ".msg") -> Path:
    """Path of ``share/<pkg>/<msg>/<Type><extension>`` in the first prefix that has it."""
    package, namespace, name = split_type_name(type_name)
    tried = []
    for prefix in search_prefixes():
        path = prefix / "share" / package / namespace / (name + extension)
        if path.is_file():
            return path
        tried.append(str(path))
    raise MessageDefinitionNotFound(f"no {name}{extension} for {type_name}; looked in: {', '.join(tried)}")


@functools.cache
def _read_text(type_name: str) -> str:
    return find_interface_file(type_name, ".msg").read_text(encoding="utf-8")


def _field_dependency(token: str, package: str) -> str | None:
    """The ``pkg/Type`` a field type token refers to, or None for a primitive."""
    match = _FIELD_TYPE.match(token)
    if not match:
        return None
    base = match.group(1)
    if base in PRIMITIVE_TYPES:
        return None
    if "/" in base:
        try:
            dep_package, _, dep_name = split_type_name(base)
        except ValueError:
            return None
        return f"{dep_package}/{dep_name}"
    if base == "Header":
        return "std_msgs/Header"
    return f"{package}/{base}"


def dependencies(text: str, package: str) -> list[str]:
    """Sorted ``pkg/Type`` names of the non-primitive field types in a .msg text."""
    found = set()
    for line in text.splitlines():
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        parts = stripped.split(None, 1)
        if len(parts) < 2:
            continue
        dep = _field_dependency(parts[0], package)
        if dep is not None:
            found.add(dep)
    return sorted(found)


@functools.cache
def message_definition_text(type_name: str) -> str:
    """The full ros2msg schema text of a message type (see the module docstring)."""
    package, namespace, name = split_type_name(type_name)
    if namespace != "msg":
        raise ValueError(f"{type_name}: only msg types have a topic schema")
    root = f"{package}/{name}"
    seen: set[str] = set()

    def append(current: str, depth: int) -> str:
        if depth <= 0:
            raise RecursionError(f"max depth reached resolving the definition of {type_name}")
        text = _read_text(current)
        result = text
        for dep in dependencies(text, current.split("/", 1)[0]):
            if dep in seen or dep == root:
                continue
            seen.add(dep)
            result += "\n" + SEPARATOR + "\n" + "MSG: " + dep + "\n" + append(dep, depth - 1)
        return result

    return append(root, _MAX_DEPTH)


@functools.cache
def type_description_hash(type_name: str) -> str:
    """The ``RIHS01_<sha256>`` hash rosidl installed for a type, from its ``.json``."""
    path = find_interface_file(type_name, ".json")
    data = json.loads(path.read_text(encoding="utf-8"))
    try:
        entry = data["type_hashes"][0]
        hash_string = entry["hash_string"]
    except (KeyError, IndexError, TypeError) as err:
        raise MessageDefinitionNotFound(f"{path}: no type_hashes[0].hash_string") from err
    if entry.get("type_name") not in (None, normalize_type_name(type_name)):
        raise MessageDefinitionNotFound(f"{path}: type_hashes[0] is {entry.get('type_name')}, not {type_name}")
    return hash_string


class MessageTypeNotInstalled(ImportError):
    """A type name that is not a message of an installed interface package (the ament index)."""


def installed_interfaces(package: str) -> frozenset[str] | None:
    """The interfaces an installed package declares, or None if no ROS prefix lists it.

    ``<prefix>/share/ament_index/resource_index/rosidl_interfaces/<package>``
    (written by rosidl for every interface package) holds one interface per
    line, for example ``msg/ControlCommand.msg`` and ``msg/ControlCommand.idl``.
    The first prefix of :func:`search_prefixes` that lists the package is used
    (an overlay hides the underlay), as ament_index does. Not cached: a
    package installed while a recorder runs is found.
    """
    if not _TYPE_NAME.match(f"{package}/T"):  # a name that could leave the index directory
        return None
    for prefix in search_prefixes():
        path = prefix / AMENT_INTERFACES_INDEX / package
        if path.is_file():
            try:
                text = path.read_text(encoding="utf-8")
            except (OSError, UnicodeDecodeError):
                return None
            return frozenset(line.strip() for line in text.splitlines() if line.strip())
    return None


def is_installed_message(type_name: str) -> bool:
    """Whether ``pkg/msg/Type`` is a message the ament index lists (``msg/Type.msg`` or ``.idl``)."""
    try:
        package, namespace, name = split_type_name(type_name)
    except ValueError:
        return False
    interfaces = installed_interfaces(package)
    return namespace == "msg" and interfaces is not None and bool({f"msg/{name}.msg", f"msg/{name}.idl"} & interfaces)


def import_message_class(type_name: str):
    """The Python message class of an installed message type: ``import_module(pkg + '.msg').Type``.

    A type name often comes from a peer on the graph, so nothing is imported
    unless the ament index lists ``msg/<Type>`` for the package
    (:func:`is_installed_message`); otherwise :class:`MessageTypeNotInstalled`
    (an ImportError) is raised before any import.
    """
    package, namespace, name = split_type_name(type_name)
    if not is_installed_message(type_name):
        raise MessageTypeNotInstalled(
            f"{normalize_type_name(type_name)} is not a message of an installed interface package "
            f"(no msg/{name} in share/{AMENT_INTERFACES_INDEX.relative_to('share')}/{package} under "
            f"{', '.join(str(p) for p in search_prefixes())}); nothing was imported"
        )
    module = importlib.import_module(f"{package}.{namespace}")
    try:
        return getattr(module, name)
    except AttributeError as err:
        raise ImportError(f"{package}.{namespace} has no {name}") from err
