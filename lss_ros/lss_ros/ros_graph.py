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
APPEND_SERVICE = NAMESPACE + "/plant/append_substructure"
PLANT_CONTROL_SERVICE = NAMESPACE + "/plant/control"
MANAGER_CONTROL_SERVICE = NAMESPACE + "/assembly_manager/control"

PLANT_NODE = "plant"
MANAGER_NODE = "assembly_manager"
RECORDER_NODE = "recorder"
CONTROLLER_CONTAINER_NODE = "controller_container"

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


def qos_profiles():
    """The QoS profiles, built on demand so this module imports without rclpy.

    Returns a dict with:

    ``measurement``, ``control``, ``step_ack``, ``plant_step``
        RELIABLE, TRANSIENT_LOCAL, KEEP_LAST 1000: lockstep traffic, one
        writer per topic; the depth lets a slow reader (a recorder) fall
        1000 steps behind before a reliable writer overwrites what it has
        not yet acknowledged; a
        reader that matches late (a controller started for a new
        substructure, a neighbour that just subscribed) still gets the
        step's message, so no step waits on discovery.
    ``control_reader``
        The plant's reader of a control topic: RELIABLE, TRANSIENT_LOCAL,
        KEEP_ALL. A flood of foreign messages on the topic cannot push the
        real controller's command out of the reader's history (KEEP_LAST
        would drop the oldest); a reliable writer that outruns the plant is
        held back by the unacknowledged samples instead.
    ``assembly_state``
        RELIABLE, TRANSIENT_LOCAL, KEEP_LAST 1: latched, so a controller that
        starts late still learns the structure and its neighbours.
    ``clock``
        RELIABLE, VOLATILE, KEEP_LAST 10 (readable by the BEST_EFFORT clock
        subscriptions of ``use_sim_time`` nodes).
    ``diagnostics``
        RELIABLE, VOLATILE, KEEP_LAST 10.
    ``visualization``
        RELIABLE, VOLATILE, KEEP_LAST 10: the plant's live 3-D view
        (visualization_msgs/MarkerArray); reliable and best-effort readers (RViz) both match.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    def profile(depth, durability=DurabilityPolicy.VOLATILE):
        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE, durability=durability
        )

    lockstep = profile(1000, DurabilityPolicy.TRANSIENT_LOCAL)
    keep_all = QoSProfile(
        history=HistoryPolicy.KEEP_ALL,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    return {
        "control_reader": keep_all,
        "measurement": lockstep,
        "control": lockstep,
        "step_ack": lockstep,
        "plant_step": lockstep,
        "assembly_state": profile(1, DurabilityPolicy.TRANSIENT_LOCAL),
        "clock": profile(10),
        "diagnostics": profile(10),
        "visualization": profile(10),
    }
