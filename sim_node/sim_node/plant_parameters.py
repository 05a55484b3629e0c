"""The plant node's parameters (``/lss/plant``): one :class:`~lss_ros.node_parameters.ParameterSpec` table.

``lss run`` writes their values from the plan (:func:`lss_cli.run_config.plant_parameters`); defaults
and choices come from :mod:`lss_core.defaults`.
"""

from __future__ import annotations

from lss_core import defaults
from lss_core.plan import LOAD_FRAMES, LOAD_TARGETS
from lss_ros.node_parameters import ParameterSpec

PARAMETERS = (
    ParameterSpec("database", "", "substructure database path ('' = $LSS_DATABASE or the default path)"),
    ParameterSpec("h", defaults.H, "time step, s", low=1e-6, high=1.0),
    ParameterSpec("rho_inf", defaults.RHO_INF, "generalized-alpha spectral radius at infinity", low=0.0, high=1.0),
    ParameterSpec("control_period", 0.0, "controller sample period, s; a multiple of h (0 = h)", low=0.0),
    ParameterSpec("t_end", 0.0, "end of the run, s (0 = until the assembly manager finishes it)", low=0.0),
    ParameterSpec("mass", defaults.MASS, "element mass matrix", choices=defaults.MASS_KINDS),
    ParameterSpec(
        "method",
        defaults.METHOD,
        "dynamic model: mdma (blocks + multipliers) or tdma (merged)",
        choices=defaults.METHODS,
    ),
    ParameterSpec(
        "mode",
        defaults.PLANT_MODES[0],
        "lockstep (wait for every command) or free_running (wall-clock paced)",
        choices=defaults.PLANT_MODES,
    ),
    ParameterSpec("real_time_factor", 1.0, "free-running pace: simulated s per wall s", low=1e-3, high=1e4),
    ParameterSpec("u_max", defaults.U_MAX, "saturation of the control force |U|, N (clips are counted)", low=1e-9),
    ParameterSpec("expect_controllers", True, "wait for a controller command from every attached substructure"),
    ParameterSpec("gate_on_manager", True, "wait for the assembly manager's step ack before each step"),
    ParameterSpec(
        "command_timeout",
        defaults.COMMAND_TIMEOUT,
        "wall s to wait for a step's command before the timeout policy applies",
        low=1e-3,
    ),
    ParameterSpec(
        "startup_timeout",
        defaults.CONTROLLER_STARTUP_TIMEOUT,
        "wall s to wait for the first command of a newly attached controller",
        low=1e-3,
    ),
    ParameterSpec(
        "timeout_policy", defaults.TIMEOUT_POLICY, "what a missing command becomes", choices=defaults.TIMEOUT_POLICIES
    ),
    ParameterSpec(
        "disturbance.target",
        "newest",
        "substructure(s) the disturbance acts on: every, newest, or a number",
        check=lambda v: (
            None
            if v in LOAD_TARGETS or v.isdigit()
            else f"disturbance.target = {v!r}: every, newest or a 1-based number"
        ),
    ),
    ParameterSpec("disturbance.frame", "tip", "frame the disturbance acts on", choices=LOAD_FRAMES),
    ParameterSpec("disturbance.force", 0.0, "disturbance z force, N (Eq. 25: 2.0)"),
    ParameterSpec("disturbance.start", 0.0, "disturbance window start, s", low=0.0),
    ParameterSpec("disturbance.end", -1.0, "disturbance window end, s, inclusive (-1 = never ends)", low=-1.0),
    ParameterSpec("disturbance.each_stage", False, "window measured from each stage's start (the assembly impact)"),
    ParameterSpec(
        "status_period",
        1.0,
        "wall s between /diagnostics status reports (the manager takes 2 s of silence for a dead plant)",
        low=0.01,
        high=1.0,
    ),
    ParameterSpec(
        "visualization_rate",
        10.0,
        "live 3-D view on /lss/visualization (MarkerArray), Hz of simulation time (0 = off)",
        low=0.0,
    ),
    ParameterSpec(
        "wait_for_readers",
        "",
        "comma-separated fully qualified node names (e.g. /lss/recorder) that must read a new measurement topic "
        "(a volatile stream) before its first message goes out; given up on after startup_timeout",
    ),
    ParameterSpec("visualization_exaggeration", 100.0, "displacement scale factor of the live 3-D view", low=0.0),
)
