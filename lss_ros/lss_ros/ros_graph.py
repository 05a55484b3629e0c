"""Names and QoS of the simulator's ROS 2 graph: the one home of these facts.

Every node (plant, assembly manager, controllers, recorder) and tool takes
topic and service names and QoS profiles from here.
"""

from __future__ import annotations

NAMESPACE = "/lss"

CLOCK_TOPIC = "/clock"
DIAGNOSTICS_TOPIC = "/diagnostics"
ASSEMBLY_STATE_TOPIC = NAMESPACE + "/assembly_state"
STEP_ACK_TOPIC = NAMESPACE + "/assembly_manager/step_ack"
PLANT_STEP_TOPIC = NAMESPACE + "/plant/step"
VISUALIZATION_TOPIC = NAMESPACE + "/visualization"
#: lss_msgs/ControllerHostAnnouncement: which substructures each controller host serves (latched).
CONTROLLER_HOSTS_TOPIC = NAMESPACE + "/controller_hosts"
#: lss_msgs/ControlCommandBatch: each controller host's commands of a step in one message (to the plant).
COMMAND_BATCH_TOPIC = NAMESPACE + "/controller_commands"
APPEND_SERVICE = NAMESPACE + "/plant/append_substructure"
PLANT_CONTROL_SERVICE = NAMESPACE + "/plant/control"
MANAGER_CONTROL_SERVICE = NAMESPACE + "/assembly_manager/control"

PLANT_NODE = "plant"
MANAGER_NODE = "assembly_manager"
RECORDER_NODE = "recorder"
CONTROLLER_CONTAINER_NODE = "controller_container"

#: History of the lockstep topics' writers: the samples a reader that matches late still gets.
LOCKSTEP_WRITER_DEPTH = 1000
#: History of the hosts' load services and their clients (requests and answers not yet taken are kept).
LOAD_SERVICE_DEPTH = 1000
#: History of a reader of the plant's step (``plant_step_reader``), samples.
PLANT_STEP_READER_DEPTH = 5000

#: What a run's recorder records by default: the namespace, the clock and the diagnostics.
RECORDED_TOPICS = (NAMESPACE + "/**", CLOCK_TOPIC, DIAGNOSTICS_TOPIC)


def node_fqn(name: str) -> str:
    """Fully qualified name of a node of the run, e.g. ``/lss/plant`` (the key of a parameters file)."""
    return f"{NAMESPACE}/{name}"


def substructure_namespace(index: int) -> str:
    """``/lss/substructure_<i>`` for 1-based substructure ``index``."""
    if index < 1:
        raise ValueError(f"substructure index {index} must be >= 1")
    return f"{NAMESPACE}/substructure_{index}"


def measurement_topic(index: int) -> str:
    return substructure_namespace(index) + "/measurement"


def control_topic(index: int) -> str:
    return substructure_namespace(index) + "/control"


def is_stream_topic(topic: str) -> bool:
    """Whether ``topic`` is one of the loop's streams: a per-substructure ``/lss/substructure_<i>/measurement``
    or ``/control``, the hosts' command batches or the manager's step acks.

    ``/lss/plant/step`` carries what they do (every measurement of a step, the U applied and the law
    that computed it), one message a step. A run's recorder leaves the streams out unless asked
    (``record_streams``): each is one more message per step (per substructure, or per host) to record.
    """
    return topic.startswith(NAMESPACE + "/substructure_") or topic in (COMMAND_BATCH_TOPIC, STEP_ACK_TOPIC)


def controller_node_name(index: int) -> str:
    return f"controller_{index}"


def controller_host_node_name(host: int) -> str:
    """``controller_host_<k>``: the k-th controller host of ``--deploy hosts:K`` (1-based)."""
    return f"controller_host_{host}"


def load_controller_service(host_node: str) -> str:
    """``/lss/<host>/load_controller`` (lss_msgs/srv/LoadController) of a controller host node."""
    return f"{NAMESPACE}/{host_node}/load_controller"


def switch_law_service(index: int) -> str:
    """``/lss/controller_<i>/switch_law`` (lss_msgs/srv/SwitchControlLaw)."""
    return f"{NAMESPACE}/{controller_node_name(index)}/switch_law"


def parse_node_names(text: str) -> list[str]:
    """``"/a, /b"`` -> ``["/a", "/b"]`` (a ``wait_for_readers`` parameter)."""
    return [name for name in (x.strip() for x in text.split(",")) if name]


def endpoint_node(info) -> str:
    """The fully qualified name of the node of a graph endpoint (an rclpy TopicEndpointInfo)."""
    return f"{info.node_namespace.rstrip('/')}/{info.node_name}"


#: The run's channels that have one writer of the run's own: the plant's step, the manager's state and acks.
SINGLE_WRITER_TOPICS = (PLANT_STEP_TOPIC, ASSEMBLY_STATE_TOPIC, STEP_ACK_TOPIC)


def foreign_writers(node) -> list[str]:
    """The channels of :data:`SINGLE_WRITER_TOPICS` that have more than one writer on the graph.

    Only the plant writes its step and only the manager the state and the acks: a second writer is a
    peer on the domain (a forger, or the nodes of another run). ``node``: an rclpy node. A graph
    query per topic (a few µs each): call it every 0.1 s or so, not per message.
    """
    return [t for t in SINGLE_WRITER_TOPICS if node.count_publishers(t) > 1]


def _can_match(offered, requested) -> bool:
    """Whether a reader that requests ``requested`` can match a writer that offers ``offered`` (rclpy QoS).

    The writers here are reliable: a reader is incompatible only if it asks for a history that a
    volatile writer does not keep, or for reliability from a best-effort one. (rclpy's
    qos_check_compatible is no help with the graph's profiles: it reads their "infinite" deadline and
    lease as requested ones.)
    """
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    if offered.durability == DurabilityPolicy.VOLATILE and requested.durability == DurabilityPolicy.TRANSIENT_LOCAL:
        return False
    return not (
        offered.reliability == ReliabilityPolicy.BEST_EFFORT and requested.reliability == ReliabilityPolicy.RELIABLE
    )


def unmatchable_readers(node, publisher, topic: str, names) -> list[str]:
    """The nodes of ``names`` that read ``topic`` only through readers ``publisher`` can never match.

    Such a node is on the graph, but waiting for it gains nothing: e.g. a recorder that chose a
    transient-local reader because the first writer it saw on a volatile topic was a peer's
    transient-local one (issue 21 item 3). ``node``: an rclpy node; ``publisher``: its publisher of ``topic``.
    """
    offered = publisher.qos_profile
    by_node: dict[str, bool] = {}
    for r in node.get_subscriptions_info_by_topic(topic):
        name = endpoint_node(r)
        by_node[name] = by_node.get(name, False) or _can_match(offered, r.qos_profile)
    return [name for name in names if name in by_node and not by_node[name]]


def readers_matched(node, publisher, topic: str, names) -> bool:
    """Whether each node of ``names`` (fully qualified) reads ``topic`` and ``publisher`` has matched them.

    The graph says who subscribes; the writer's own count of matched readers
    says that it has matched them too (the graph and the writer learn of a
    reader at about the same moment, not at once). The count covers every
    reader, so it must reach the number of readers on the graph whose QoS can
    match at all (a reader that requests more than is offered never does). A
    node of ``names`` whose every reader of the topic is one of those is not
    waited for (:func:`unmatchable_readers`): it would never be matched.
    ``node``: an rclpy node; ``publisher``: its rclpy publisher of ``topic``.
    """
    offered = publisher.qos_profile
    on_graph = node.get_subscriptions_info_by_topic(topic)
    readers = [r for r in on_graph if _can_match(offered, r.qos_profile)]
    names_on_graph = {endpoint_node(r) for r in readers}
    never = {endpoint_node(r) for r in on_graph} - names_on_graph
    wanted = set(names) - never
    return wanted <= names_on_graph and publisher.get_subscription_count() >= len(readers)


def qos_profiles():
    """The QoS profiles, built on demand so this module imports without rclpy.

    Returns a dict with (writers' profiles unless it says reader):

    ``plant_step``, ``command_batch``, ``step_ack``
        The lockstep exchange's writers (every controller reads the plant's
        step, the plant reads the hosts' command batches and the manager's
        acks): RELIABLE, TRANSIENT_LOCAL, KEEP_LAST 1000
        (:data:`LOCKSTEP_WRITER_DEPTH`). A reader that matches a writer late (a
        controller started for a new substructure, a respawned one, a host
        that reloads a controller, a link that comes back) still gets the steps
        it missed; the readers in the loop drop the stale ones (the plant gate,
        the controllers). Depth 1 was tried: a reader that matched during a
        step lost that step's message.
    ``measurement``, ``control``
        The per-substructure streams (measurements for observers and the
        recorder; commands for them and, from a controller in a process of its
        own, for the plant): RELIABLE, VOLATILE, KEEP_LAST 1000. A late joiner
        (``ros2 topic echo``, Foxglove) gets the steps from the one it joined
        at, with no replay of old ones; the depth serves reliable repair to a
        reader that falls behind. Their writers hold a new topic's first
        messages until the readers the run waits for (``wait_for_readers``:
        the plant, the recorder, a test's collector) have matched
        (:mod:`lss_ros.stream_writer`), so nothing is lost from the loop or
        the bag.
    ``lockstep_reader``
        The exchange's readers that take every message (the plant's acks):
        RELIABLE, TRANSIENT_LOCAL, KEEP_ALL. A reader
        keeps what DDS delivered until its callback takes it, so a busy process
        falls behind without losing a sample, and a flood of forged messages
        (a peer without the run's key) cannot push a real one out of the
        history (KEEP_LAST 1000 could, once 1000 forged ones came first).
    ``plant_step_reader``
        The readers of the plant's step (the controllers, the hosts, the manager), through
        :class:`lss_ros.authentic_reader.AuthenticReader`: RELIABLE, TRANSIENT_LOCAL, KEEP_LAST
        :data:`PLANT_STEP_READER_DEPTH`. The reader takes every waiting sample at once, drops the forged
        ones (checked on their bytes, a few µs each) and hands on the authentic ones (a controller: the
        newest step only, so one that joins late or fell behind answers the newest step, not the up to
        1000 old steps the topic replays). A forged sample displaces the real one only once the reader
        is 5000 samples behind (0.85 s of a flood of 5,900 forged steps a second). KEEP_ALL was worse
        under such a flood: its history is bounded all the same (Fast DDS's resource limits), and once
        full it refuses a sample, the plant's step too, whose repair then loses the race for each freed
        slot to the flood (a run held at a stage change for the rest of a 20 s flood); depth 1 lost the
        real step to any forged one that landed before it was taken.
    ``control_reader``, ``batch_reader``
        The plant's readers of the control topics (VOLATILE) and of the
        command batches (TRANSIENT_LOCAL): RELIABLE, KEEP_ALL. A flood of
        foreign messages on the topic cannot push the real controller's
        command out of the reader's history (KEEP_LAST would drop the oldest).
    ``assembly_state``
        RELIABLE, TRANSIENT_LOCAL, KEEP_LAST 1 (the manager's writer): latched,
        so a controller that starts late still learns the structure and its
        neighbours.
    ``assembly_state_reader``
        The run's readers of the assembly state (controllers, hosts): RELIABLE,
        TRANSIENT_LOCAL, KEEP_ALL, through an ``AuthenticReader``: a forged
        state cannot take the latched real one's place in the reader.
    ``controller_hosts``
        RELIABLE, TRANSIENT_LOCAL, KEEP_LAST 100 (a host's writer): each host
        publishes one announcement, latched, so a manager that starts after
        the hosts still learns what each serves.
    ``controller_hosts_reader``
        The manager's reader of the announcements: RELIABLE, TRANSIENT_LOCAL,
        KEEP_ALL: one sample per host, and no flood of forged announcements
        can push a real one out (a depth-100 reader lost them at 2000 msg/s).
    ``load_service``
        A controller host's ``load_controller``, ``unload_controller`` and the manager's clients of them:
        RELIABLE, VOLATILE, KEEP_LAST :data:`LOAD_SERVICE_DEPTH`. The services' default (KEEP_LAST 10)
        drops the oldest of more than 10 requests or answers not yet taken: a manager that sent 500 loads
        to a busy host got no answer to most of them and sent them again, and again (N = 1000).
    ``clock``
        RELIABLE, VOLATILE, KEEP_LAST 10 (readable by the BEST_EFFORT clock
        subscriptions of ``use_sim_time`` nodes).
    ``diagnostics``
        RELIABLE, VOLATILE, KEEP_LAST 10.
    ``visualization``
        RELIABLE, VOLATILE, KEEP_LAST 10: the plant's live 3-D view
        (visualization_msgs/MarkerArray); reliable and best-effort readers (RViz) both match.

    The recorder reads every topic with the reliability and durability its
    writers offer and a history of its own (KEEP_LAST 1000, as rosbag2 does),
    so it records everything from step 0 while it is less than 1000 messages
    behind on a topic.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    def profile(depth, durability=DurabilityPolicy.VOLATILE):
        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE, durability=durability
        )

    latched_step = profile(LOCKSTEP_WRITER_DEPTH, DurabilityPolicy.TRANSIENT_LOCAL)

    def keep_all(durability):
        return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE, durability=durability)

    return {
        "load_service": profile(LOAD_SERVICE_DEPTH),
        "control_reader": keep_all(DurabilityPolicy.VOLATILE),
        "batch_reader": keep_all(DurabilityPolicy.TRANSIENT_LOCAL),
        "lockstep_reader": keep_all(DurabilityPolicy.TRANSIENT_LOCAL),
        "plant_step_reader": profile(PLANT_STEP_READER_DEPTH, DurabilityPolicy.TRANSIENT_LOCAL),
        "measurement": profile(LOCKSTEP_WRITER_DEPTH),
        "control": profile(LOCKSTEP_WRITER_DEPTH),
        "command_batch": latched_step,
        "step_ack": latched_step,
        "plant_step": latched_step,
        "assembly_state": profile(1, DurabilityPolicy.TRANSIENT_LOCAL),
        "assembly_state_reader": keep_all(DurabilityPolicy.TRANSIENT_LOCAL),
        "controller_hosts": profile(100, DurabilityPolicy.TRANSIENT_LOCAL),
        "controller_hosts_reader": keep_all(DurabilityPolicy.TRANSIENT_LOCAL),
        "clock": profile(10),
        "diagnostics": profile(10),
        "visualization": profile(10),
    }
