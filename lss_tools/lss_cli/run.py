"""``lss run``: the main job, a distributed run recorded to a bag.

Writes the nodes' parameters from the plan, runs the run's launch file
(``msgs_config/launch/lss_run*.launch.yaml``) with ``lss launch``, shows a
one-line live progress display on a terminal and prints a summary at the end.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from lss_cli.common import add_database_option, check_plan_types, with_cli_swaps, write_plan_with_swaps
from lss_core import defaults
from lss_ros import ros_graph

LAUNCH_FILES = {"process": "lss_run.launch.yaml", "composed": "lss_run_composed.launch.yaml"}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "run",
        help="distributed run: plant, assembly manager, one controller per substructure, recorder",
        description="Run an assembly plan as a ROS 2 graph (lockstep, deterministic: equal to `lss simulate`) and "
        "record it to DIR/bag (rosbag2 layout, MCAP). DDS stays on loopback.",
    )
    p.add_argument("--plan", default="assembly10", help="c5, c10, assembly10 (default) or a plan YAML file")
    p.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="output directory (default runs/PLAN-YYYYmmdd-HHMMSS): bag/, summary.json, params.yaml, launch.log",
    )
    p.add_argument(
        "--deploy",
        choices=tuple(LAUNCH_FILES),
        default="process",
        help="process: one process per controller (default); composed: the whole run in one process",
    )
    p.add_argument(
        "--method", choices=defaults.METHODS, default=defaults.METHOD, help="plant model (default %(default)s)"
    )
    p.add_argument(
        "--timeout-policy",
        choices=defaults.TIMEOUT_POLICIES,
        default=defaults.TIMEOUT_POLICY,
        help="a controller command missing after --command-timeout becomes: the last one, zero, or aborts the run",
    )
    p.add_argument(
        "--command-timeout",
        type=float,
        default=defaults.COMMAND_TIMEOUT,
        help="wall s to wait for a command (default %(default)s)",
    )
    p.add_argument(
        "--free-running",
        type=float,
        default=None,
        metavar="RTF",
        help="free-running plant paced at this real-time factor (simulated s per wall s) instead of lockstep: "
        "it steps with the latest commands and does not wait (hardware-in-the-loop style; not deterministic)",
    )
    p.add_argument(
        "--swap",
        action="append",
        default=[],
        metavar="T:SUB:LAW[:k=v,...]",
        help="switch substructure SUB's control law to LAW (with parameters k=v) at the first step with t >= T s; "
        "repeatable; added to the plan's swaps",
    )
    p.add_argument("--respawn", action="store_true", help="restart a controller process that dies")
    p.add_argument("--no-record", action="store_true", help="do not record a bag")
    p.add_argument("--no-plots", action="store_true", help="do not write the figures into DIR/plots")
    p.add_argument("--domain", type=int, default=None, help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else 0)")
    add_database_option(p)
    p.set_defaults(func=run)


def _launch_file(deploy: str) -> Path:
    from lss_core.config_paths import config_dir

    return config_dir().parent / "launch" / LAUNCH_FILES[deploy]


class Progress:
    """Live one-line display from /clock and /lss/assembly_state (its own rclpy context)."""

    def __init__(self, domain: int, n_total: int, stream=sys.stderr):
        self.stream = stream
        self.enabled = stream.isatty()
        self.n_total = n_total
        self.t = 0.0
        self.stage = 0
        self.t0 = time.monotonic()
        self.stop = threading.Event()
        self.thread = None
        if self.enabled:
            self.thread = threading.Thread(target=self._run, args=(domain,), daemon=True)
            self.thread.start()

    def _run(self, domain: int) -> None:
        import rclpy
        from lss_msgs.msg import AssemblyState
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import qos_profile_sensor_data
        from rosgraph_msgs.msg import Clock

        ctx = Context()
        rclpy.init(context=ctx, domain_id=domain)
        node = rclpy.create_node("lss_run_progress", context=ctx)
        node.create_subscription(
            Clock,
            ros_graph.CLOCK_TOPIC,
            lambda m: setattr(self, "t", m.clock.sec + 1e-9 * m.clock.nanosec),
            qos_profile_sensor_data,
        )
        node.create_subscription(
            AssemblyState,
            ros_graph.ASSEMBLY_STATE_TOPIC,
            lambda m: setattr(self, "stage", m.stage),
            ros_graph.qos_profiles()["assembly_state"],
        )
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        last = 0.0
        while not self.stop.is_set():
            ex.spin_once(timeout_sec=0.05)
            now = time.monotonic()
            if now - last > 0.2:
                last = now
                rtf = self.t / max(now - self.t0, 1e-9)
                self.stream.write(
                    f"\rstage {self.stage}/{self.n_total}  t = {self.t:8.2f} s  real-time factor {rtf:6.1f}  "
                )
                self.stream.flush()
        node.destroy_node()
        ctx.try_shutdown()

    def close(self) -> None:
        if self.thread is not None:
            self.stop.set()
            self.thread.join(2)
            self.stream.write("\n")


def run(args) -> int:
    import yaml

    from lss_cli.run_config import controller_parameters_for, manager_parameters, plant_parameters
    from lss_core.database import default_database_path, open_database
    from lss_core.errors import InputError
    from lss_core.plan import load_plan

    db_path = Path(args.database) if args.database else default_database_path()
    db = open_database(db_path, create=True, readonly=True)
    plan = load_plan(args.plan, sequences=db.sequence)
    plan = with_cli_swaps(plan, args.swap)
    check_plan_types(plan, db)
    out = Path(args.out or f"runs/{plan.name}-{time.strftime('%Y%m%d-%H%M%S')}").resolve()
    bag = out / "bag"
    if bag.exists() and any(bag.iterdir()):
        raise InputError("--out", "out", str(out), "holds a bag already: choose another directory")
    out.mkdir(parents=True, exist_ok=True)
    plan_ref = str(Path(plan.source).resolve()) if plan.source else args.plan
    if args.swap:
        # The manager reads the plan from a file: write the plan with the added swaps next to the run.
        plan_ref = str(write_plan_with_swaps(plan, out / "plan.yaml"))
    params = {
        ros_graph.node_fqn(ros_graph.PLANT_NODE): plant_parameters(
            plan,
            str(db_path),
            args.method,
            "free_running" if args.free_running else "lockstep",
            args.timeout_policy,
            args.command_timeout,
            args.free_running or 1.0,
        ),
        ros_graph.node_fqn(ros_graph.MANAGER_NODE): manager_parameters(
            plan_ref,
            str(db_path),
            args.deploy,
            str(out / "summary.json"),
            args.respawn or plan.controller.respawn,
            str(out / "controllers"),
            wait_for_recorder=not args.no_record,
        ),
    }
    if args.deploy == "composed":  # the container that hosts the controllers takes their law and gains
        params[ros_graph.node_fqn(ros_graph.CONTROLLER_CONTAINER_NODE)] = controller_parameters_for(plan)
    params_file = out / "params.yaml"
    params_file.write_text(
        yaml.safe_dump({node: {"ros__parameters": p} for node, p in params.items()}, sort_keys=False)
    )
    domain = args.domain if args.domain is not None else int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
    env = {
        **os.environ,
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "ROS_DOMAIN_ID": str(domain),
        "LSS_DATABASE": str(db_path),
    }
    cmd = [
        sys.executable,
        "-m",
        "lss_cli.main",
        "launch",
        str(_launch_file(args.deploy)),
        f"params_file:={params_file}",
        f"bag:={bag}",
        f"record:={'false' if args.no_record else 'true'}",
    ]
    t0 = time.monotonic()
    with open(out / "launch.log", "wb") as log:
        # Its own session: a Ctrl-C on the terminal reaches lss run only, which forwards one SIGINT
        # (a second one would make the launcher escalate at once).
        proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        progress = Progress(domain, len(plan.stages))
        try:
            while proc.poll() is None:
                time.sleep(0.1)
        except KeyboardInterrupt:
            proc.send_signal(signal.SIGINT)
            proc.wait()
        finally:
            progress.close()
    wall = time.monotonic() - t0
    code = proc.returncode
    summary_path = out / "summary.json"
    if not summary_path.is_file():
        print(f"lss run: the run did not finish (exit code {code}); see {out / 'launch.log'}", file=sys.stderr)
        return code or 1
    summary = json.loads(summary_path.read_text())
    summary["wall_time_s"] = wall
    summary["real_time_factor"] = (summary.get("t_end_s") or 0.0) / wall if wall > 0 else None
    summary["bag"] = None if args.no_record else str(bag)
    summary_path.write_text(json.dumps(summary, indent=2) + "\n")
    settle = ", ".join("-" if s is None else f"{s:.2f}" for s in summary["settling_times_s"])
    print(
        f"{summary['plan']} ({args.deploy}): {summary['stages']} substructures, t = 0 .. {summary['t_end_s']:g} s, {summary['steps']} steps"
    )
    print(f"  stage start times (s): {', '.join(f'{t:g}' for t in summary['stage_start_times_s'])}")
    print(f"  settling times (s):    {settle}")
    print(f"  peak control force {summary['peak_control_force_n']:.6g} N, peak |y| {summary['peak_y_m']:.6g} m")
    print(f"  wall {wall:.2f} s, real-time factor {summary['real_time_factor']:.1f} -> {out}")
    if not args.no_record and not args.no_plots and code == 0:
        from lss_cli.main import main as lss_main

        lss_main(["plot", str(out), "--out", str(out / "plots"), "--database", str(db_path)])
    return code
