"""The plant node's parameters (``/lss/plant``): one :class:`~lss_ros.node_parameters.ParameterSpec` table.

The physics comes from the run's resolved plan (``plan_file``, ``plan_hash``: :mod:`lss_ros.plan_source`):
h, rho_inf, mass, the loads, u_max and whether controllers answer are the plan's, not parameters. The
rest says how this run is carried out (``lss run`` writes them: :func:`lss_cli.run_config.plant_parameters`);
defaults and choices come from :mod:`lss_core.defaults`.
"""

from __future__ import annotations

from lss_core import defaults
from lss_ros.node_parameters import ParameterSpec
from lss_ros.plan_source import PLAN_PARAMETERS

PARAMETERS = (
    *PLAN_PARAMETERS,
    ParameterSpec("database", "", "substructure database path ('' = $LSS_DATABASE or the default path)"),
    ParameterSpec("control_period", 0.0, "controller sample period, s; a multiple of the plan's h (0 = h)", low=0.0),
    ParameterSpec("t_end", 0.0, "end of the run, s (0 = until the assembly manager finishes it)", low=0.0),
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
    ParameterSpec("gate_on_manager", True, "wait for the assembly manager's step ack before each step"),
    ParameterSpec(
        "controllers_batched",
        False,
        "controllers run in controller hosts (hosts:K, external): their commands come in the hosts' batches, "
        "so no control topic is read until a controller times out",
    ),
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
        "visualization_bytes_per_s",
        4_000_000.0,
        "at most this many bytes of live view per simulated second: a larger view (many substructures) is "
        "published on every k-th step of the visualization_rate grid, k from the last view's size (0 = no limit)",
        low=0.0,
    ),
    ParameterSpec(
        "wait_for_readers",
        "",
        "comma-separated fully qualified node names (e.g. /lss/recorder) that must read a new measurement topic "
        "(a volatile stream) before its first message goes out; given up on after startup_timeout",
    ),
    ParameterSpec(
        "wait_for_recorder",
        False,
        "the run's recorder (/lss/recorder) records it (the launch file's argument record): with record_streams, "
        "each new measurement topic waits for it as for wait_for_readers",
    ),
    ParameterSpec("record_streams", False, "the recorder records the per-substructure streams (launch argument)"),
    ParameterSpec("visualization_exaggeration", 100.0, "displacement scale factor of the live 3-D view", low=0.0),
)
