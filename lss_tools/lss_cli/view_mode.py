"""``lss view-mode``: a stage's mode shape, animated, as a MarkerArray for RViz or Foxglove.

Publishes ``visualization_msgs/MarkerArray`` on ``/lss/mode_shape`` (frame
``lss``, the live view's markers: rods as line lists, panels as triangle
lists) at ``--rate`` Hz: the node positions x + a sin(2π t / T) φ of mode
M of stage K, with a the largest displacement (``--amplitude``, m) and T the
animation period (``--period``, s; the mode's own period is far too slow to
watch at N = 1000). QoS: reliable, volatile, KEEP_LAST 10, as
``/lss/visualization``, so reliable and best-effort readers both match.
"""

from __future__ import annotations

import math
import time

from lss_cli.common import database_parent, graph_parent, open_db, plan_parent, resolve_plan

#: The topic, under the project's namespace.
MODE_SHAPE_TOPIC = "/lss/mode_shape"
NODE_NAME = "view_mode"


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "view-mode",
        help="publish a stage's mode shape, animated, for RViz or Foxglove",
        description="Publish mode M of stage K (the plan's first K substructures, root fixed) as an animated "
        f"visualization_msgs/MarkerArray on {MODE_SHAPE_TOPIC} (frame lss) until Ctrl-C or --duration.",
        parents=[plan_parent(), database_parent(), graph_parent()],
    )
    p.add_argument("--stage", type=int, required=True, metavar="K", help="the stage: the plan's first K substructures")
    p.add_argument("--mode", type=int, default=1, metavar="M", help="the mode, 1 = the lowest (default 1)")
    p.add_argument(
        "--amplitude", type=float, default=None, help="largest drawn displacement, m (default a tenth of the length)"
    )
    p.add_argument("--period", type=float, default=2.0, help="animation period, s of wall time (default 2)")
    p.add_argument("--rate", type=float, default=20.0, help="frames per second (default 20)")
    p.add_argument("--duration", type=float, default=None, help="stop after this many s (default: run until Ctrl-C)")
    p.set_defaults(func=run)


def check_options(args, n_stages: int) -> None:
    """InputError for a value out of range, naming the option."""
    from lss_core.errors import InputError

    if not 1 <= args.stage <= n_stages:
        raise InputError("--stage", "stage", args.stage, f"the plan has stages 1 .. {n_stages}")
    if args.mode < 1:
        raise InputError("--mode", "mode", args.mode, "modes are numbered from 1")
    for option, value in (("--period", args.period), ("--rate", args.rate)):
        if not (math.isfinite(value) and value > 0):
            raise InputError(option, option.lstrip("-"), value, "must be a positive number")
    if args.amplitude is not None and not (math.isfinite(args.amplitude) and args.amplitude > 0):
        raise InputError("--amplitude", "amplitude", args.amplitude, "must be a positive length in m")
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise InputError("--duration", "duration", args.duration, "must be a positive time in s")


def frame_dofs(shapes, mode: int, amplitude: float, t: float, period: float):
    """Node DOF values (n_nodes, 3) of the animation at wall time t (s): a sin(2π t / T) φ."""
    return amplitude * math.sin(2 * math.pi * t / period) * shapes.dof_shapes[mode]


def run(args) -> int:
    from lss_cli.service_call import cli_node
    from lss_core.linear.mode_shapes import stage_mode_shapes
    from lss_core.visualization import TrussView

    db = open_db(args)
    plan = resolve_plan(args.plan, sequences=db.sequence)
    check_options(args, len(plan.stages))
    models = [db.load_model(s.type_name) for s in plan.stages[: args.stage]]
    shapes = stage_mode_shapes(models, args.mode, plan.mass)
    mode = args.mode - 1
    amplitude = args.amplitude if args.amplitude is not None else 0.1 * max(shapes.length, 1e-9)
    print(
        f"{plan.name} stage {args.stage}, mode {args.mode}: {shapes.frequencies_hz[mode]:.6g} Hz, drawn "
        f"+-{amplitude:g} m every {args.period:g} s on {MODE_SHAPE_TOPIC} (Ctrl-C ends)",
        flush=True,
    )
    import rclpy
    from visualization_msgs.msg import MarkerArray

    from lss_ros.ros_graph import qos_profiles
    from sim_node.visualization_markers import marker_array

    ctx, node = cli_node(args, NODE_NAME, namespace="/lss")
    view: TrussView = shapes.view
    publisher = node.create_publisher(MarkerArray, MODE_SHAPE_TOPIC, qos_profiles()["visualization"])
    start = time.monotonic()
    frames = 0
    try:
        while rclpy.ok(context=ctx):
            t = time.monotonic() - start
            if args.duration is not None and t >= args.duration:
                break
            u = frame_dofs(shapes, mode, amplitude, t, args.period)
            publisher.publish(marker_array(view.markers(u), node.get_clock().now().to_msg()))
            frames += 1
            time.sleep(max(0.0, start + frames / args.rate - time.monotonic()))
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    print(f"published {frames} frames", flush=True)
    return 0
