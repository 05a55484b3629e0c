"""rosbag2 bags (Jazzy layout, MCAP storage), without ROS; split as ``rosbags.rosbag2`` splits its writer.

- :mod:`.metadata`: the ``metadata.yaml`` content (TypedDicts), QoS profiles
  and their version-9 YAML dump, :func:`read_metadata`;
- :mod:`.storage_mcap`: one ``.mcap`` file, written in chunks (:class:`~.storage_mcap.McapStorage`);
- :mod:`.writer`: :class:`Rosbag2McapWriter`, the bag front (topics, files, splitting);
- :mod:`.integrity`: :func:`~.integrity.scan_file`, what is readable in an ``.mcap`` file (every chunk's
  CRC, decompression and records checked; reading resumes after a damaged range);
- :mod:`.reindex`: :func:`reindex`, rebuilding ``metadata.yaml`` and repairing cut or damaged files;
- :mod:`.message_definitions`: ros2msg schema texts and RIHS01 type hashes
  from the installed ``share/<pkg>/msg`` files (no ROS needed), and message
  classes imported only for types the ament index lists.

The ``recorder`` rclpy node is :mod:`sim_node.recorder_node`. Importing this
package does not import ``mcap``: it is needed only to read or write a file.
"""

from lss_bag.message_definitions import (
    MessageDefinitionNotFound,
    import_message_class,
    message_definition_text,
    type_description_hash,
)
from lss_bag.metadata import (
    INT64_MAX,
    METADATA_VERSION,
    BagMetadata,
    QosProfile,
    qos_profile_dict,
    qos_profiles_yaml,
    read_metadata,
)
from lss_bag.reindex import reindex
from lss_bag.storage_mcap import DEFAULT_CHUNK_SIZE, MIN_SPLIT_SIZE, McapStorage
from lss_bag.writer import Rosbag2McapWriter

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "INT64_MAX",
    "METADATA_VERSION",
    "MIN_SPLIT_SIZE",
    "BagMetadata",
    "McapStorage",
    "MessageDefinitionNotFound",
    "QosProfile",
    "Rosbag2McapWriter",
    "import_message_class",
    "message_definition_text",
    "qos_profile_dict",
    "qos_profiles_yaml",
    "read_metadata",
    "reindex",
    "type_description_hash",
]
