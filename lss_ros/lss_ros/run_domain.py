"""Whether a ROS domain already holds a run: a second run on it is refused before it starts (issue 21 item 5).

Two runs on one domain see each other's messages: each refuses the other's
(signed with another key) as forged, and the service calls of the second
reach the first one's plant too, which answers "not signed with the run's
key", so the second run always failed, late and for a reason that named
neither the other run nor the fix. ``lss run`` therefore looks at the domain
first (:func:`run_nodes_on_domain`) and refuses to start with
:func:`refusal`, which names the other run's nodes and ``--domain``.

A run is told by its nodes of fixed names, the plant and the assembly
manager; controller hosts (``lss host``) wait on the domain for a run and
are not one.
"""

from __future__ import annotations

import time

from lss_ros import ros_graph

#: The nodes every run has exactly one of.
RUN_NODES = (ros_graph.node_fqn(ros_graph.PLANT_NODE), ros_graph.node_fqn(ros_graph.MANAGER_NODE))
#: Wall s to look at the domain: a participant announces itself ten times at 0.1 s when it starts and
#: every 0.5 s after (msgs_config/config/fastdds_profile.xml), so a run there is seen within about 0.5 s.
LOOK_FOR = 1.0
#: Wall s between two looks at the graph while waiting.
_POLL = 0.05


def run_nodes_on_domain(domain: int, look_for: float = LOOK_FOR) -> list[str]:
    """The nodes of :data:`RUN_NODES` on ROS domain ``domain`` (sorted; [] if none is seen within ``look_for`` s).

    Returns as soon as one is seen. Uses a context and a node of its own (``/lss_domain_check``), shut
    down before it returns; the discovery range is the environment's (ROS_AUTOMATIC_DISCOVERY_RANGE).
    """
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(domain))
    try:
        node = rclpy.create_node("lss_domain_check", context=ctx, start_parameter_services=False, enable_rosout=False)
        try:
            end = time.monotonic() + look_for
            while True:
                names = {f"{ns.rstrip('/')}/{name}" for name, ns in node.get_node_names_and_namespaces()}
                seen = sorted(names & set(RUN_NODES))
                if seen or time.monotonic() >= end:
                    return seen
                time.sleep(_POLL)
        finally:
            node.destroy_node()
    finally:
        ctx.try_shutdown()


def refusal(domain: int, nodes) -> str:
    """Why a run on ``domain`` is refused, and the fix, when ``nodes`` (of another run) are there."""
    return (
        f"another run is on ROS domain {domain} ({', '.join(nodes)} on the graph): two runs on one domain "
        f"take each other's messages for forged ones and the second fails; give this run a domain of its own "
        f"with --domain N, or wait for the other run to end"
    )
