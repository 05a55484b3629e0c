"""Issue 12 item 4: a type name seen on the graph never names a module to import.

The recorder resolves a topic's type only when the ament index of an
installed ROS prefix lists it
(``share/ament_index/resource_index/rosidl_interfaces/<pkg>``, line
``msg/<Type>.msg``); any other type is warned about once and not recorded.
The "peer" here is a package on ``sys.path`` whose import would be seen in
``sys.modules``, and a monkeypatched ``importlib.import_module``.
"""

from __future__ import annotations

import importlib
import sys

import pytest

from lss_bag import message_definitions as md

pytestmark = pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")

EVIL = "lss_peer_named_pkg"
#: the packages the fake peers name
WATCHED = (EVIL, "os", "antigravity", "std_msgs")


@pytest.fixture()
def peer_package(tmp_path, monkeypatch):
    """An importable package EVIL with a msg module whose import would mark itself, not in any index."""
    (tmp_path / EVIL / "msg").mkdir(parents=True)
    (tmp_path / EVIL / "__init__.py").write_text("")
    (tmp_path / EVIL / "msg" / "__init__.py").write_text("class Path:\n    pass\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    imported = []
    real = importlib.import_module

    def spy(name, *args, **kwargs):
        if name.split(".")[0] in WATCHED:  # rclpy imports its own modules with import_module too
            imported.append(name)
        return real(name, *args, **kwargs)

    monkeypatch.setattr(importlib, "import_module", spy)
    yield imported
    for name in [m for m in sys.modules if m == EVIL or m.startswith(EVIL + ".")]:
        del sys.modules[name]


def test_a_type_not_in_the_ament_index_is_not_imported(peer_package):
    for type_name in (f"{EVIL}/msg/Path", "os/msg/Path", "antigravity/msg/Fly", "std_msgs/msg/NoSuchType"):
        with pytest.raises(md.MessageTypeNotInstalled, match="nothing was imported"):
            md.import_message_class(type_name)
    assert peer_package == []
    assert EVIL not in sys.modules and "antigravity" not in sys.modules
    with pytest.raises(ValueError):
        md.import_message_class("../evil/msg/X")
    with pytest.raises(md.MessageTypeNotInstalled):
        md.import_message_class("std_msgs/srv/String")  # a topic type is a message
    assert peer_package == []


def test_installed_messages_are_imported():
    pytest.importorskip("std_msgs.msg")
    assert md.import_message_class("std_msgs/msg/String").__name__ == "String"
    assert md.is_installed_message("std_msgs/String")
    assert "msg/String.msg" in md.installed_interfaces("std_msgs")
    assert md.installed_interfaces("no_such_package") is None


def test_the_index_decides(tmp_path, monkeypatch, peer_package):
    """Listed in an index under $AMENT_PREFIX_PATH, the same package is imported; a type it does not list is not."""
    index = tmp_path / "prefix" / md.AMENT_INTERFACES_INDEX
    index.mkdir(parents=True)
    (index / EVIL).write_text("msg/Path.idl\nmsg/Path.msg\n")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "prefix"))
    with pytest.raises(md.MessageTypeNotInstalled):
        md.import_message_class(f"{EVIL}/msg/Other")
    assert peer_package == []
    assert md.import_message_class(f"{EVIL}/msg/Path").__name__ == "Path"
    assert peer_package == [f"{EVIL}.msg"]


class _Info:
    def __init__(self, qos):
        self.qos_profile = qos
        self.topic_type_hash = "RIHS01_" + "0" * 64


def test_the_recorder_ignores_a_peer_type_and_warns_once(tmp_path, monkeypatch, peer_package):
    rclpy = pytest.importorskip("rclpy")
    from rclpy.qos import QoSProfile
    from rclpy.signals import SignalHandlerOptions

    from sim_node import recorder_node

    graph = [("/lss/peer", [f"{EVIL}/msg/Path"]), ("/lss/os", ["os/msg/Path"])]
    monkeypatch.setattr(recorder_node.RecorderNode, "get_topic_names_and_types", lambda self: graph)
    monkeypatch.setattr(
        recorder_node.RecorderNode, "get_publishers_info_by_topic", lambda self, name: [_Info(QoSProfile(depth=1))]
    )
    warnings = []
    monkeypatch.setattr(recorder_node.RecorderNode, "get_logger", lambda self: _Logger(warnings))
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = recorder_node.RecorderNode(
            context=context,
            parameter_overrides=[rclpy.parameter.Parameter("output", value=str(tmp_path / "bag"))],
        )
        try:
            for _ in range(3):
                node._discover()
            node._ignored.clear()  # even if it looks at the topics again, it warns once per topic
            node._discover()
        finally:
            node.close()
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    assert peer_package == [] and EVIL not in sys.modules
    assert node.writer.topics == {}
    assert len(warnings) == 2, warnings
    assert warnings[0].startswith(f"not recording /lss/peer: {EVIL}/msg/Path cannot be used")
    assert "not a message of an installed interface package" in warnings[0]
    assert warnings[1].startswith("not recording /lss/os: os/msg/Path cannot be used")


class _Logger:
    def __init__(self, sink):
        self.sink = sink

    def warning(self, text):
        self.sink.append(text)

    def info(self, text):
        pass
