"""Recording ROS 2 topics to rosbag2 bags (Jazzy layout, MCAP storage).

- :mod:`.message_definitions`: ros2msg schema texts and RIHS01 type hashes
  from the installed ``share/<pkg>/msg`` files (no ROS needed);
- :mod:`.rosbag2_writer`: :class:`Rosbag2McapWriter` (ROS-free) and
  :func:`reindex`;
- :mod:`.recorder_node`: the ``recorder`` rclpy node (imports rclpy; not
  imported here).
"""

from lss_bag.message_definitions import (
    MessageDefinitionNotFound,
    import_message_class,
    message_definition_text,
    type_description_hash,
)
from lss_bag.rosbag2_writer import Rosbag2McapWriter, qos_profile_dict, qos_profiles_yaml, read_metadata, reindex

__all__ = [
    "MessageDefinitionNotFound",
    "Rosbag2McapWriter",
    "import_message_class",
    "message_definition_text",
    "qos_profile_dict",
    "qos_profiles_yaml",
    "read_metadata",
    "reindex",
    "type_description_hash",
]
