"""Every default value of the simulator, and the choices it offers: the one home of these facts.

Plans, the nodes' :class:`~lss_ros.node_parameters.ParameterSpec` tables,
``lss`` options and ``run_config`` all import them from here, so changing a
default is one line (in the manner of python-control's ``config.defaults``).
Units are SI; "wall s" is wall-clock time, "s" simulated time.
"""

from __future__ import annotations

# -- numerics (docs/model.md §5) -------------------------------------------
#: Time step, s.
H = 0.01
#: Generalized-α spectral radius at infinity (numerical dissipation), 0..1.
RHO_INF = 0.9

# -- models -------------------------------------------------------------------
#: Element mass matrices a substructure type provides.
MASS_KINDS = ("consistent", "lumped")
MASS = "consistent"
#: Dynamic models: MDMA (blocks + multipliers) or TDMA (merged nodes, the baseline).
METHODS = ("mdma", "tdma")
METHOD = "mdma"

# -- control --------------------------------------------------------------------
#: The law a plan's controllers run unless it names another (Eq. 23).
CONTROL_LAW = "pd_consensus"
#: Where a substructure sits in the chain, which selects its gains (Eq. 24): the root, inside, the tip.
POSITIONS = ("first", "middle", "last")
#: The units of the consensus-PD gains of Eq. 23: position, velocity, coordination position and velocity.
GAIN_UNITS = {"kp": "N/m", "kd": "N s/m", "kc": "N/m", "kcd": "N s/m"}
#: Saturation of the control force |U|, N: generous (Eq. 24 on the reference cases stays below 3 N);
#: a law that asks for more is clipped, and the clip is counted and reported.
U_MAX = 1000.0

# -- the distributed run ----------------------------------------------------------
#: What a command that did not arrive in time becomes.
TIMEOUT_POLICIES = ("hold_last", "zero", "abort")
TIMEOUT_POLICY = "hold_last"
#: Wall s the plant waits for a step's command before the timeout policy applies.
COMMAND_TIMEOUT = 1.0
#: Wall s the plant waits for the first command of a newly attached controller.
CONTROLLER_STARTUP_TIMEOUT = 30.0
#: Wall s the manager waits for the plant and the first controllers.
MANAGER_STARTUP_TIMEOUT = 60.0
#: Where the controllers run unless ``--deploy`` says otherwise: one process each. The deployments
#: themselves are registered strategies (lss_core.deployments).
DEPLOYMENT = "process"
#: Controller hosts of ``--deploy hosts`` when no K is given.
HOSTS = 2
#: Wall s ``--deploy external`` waits for hosts to announce every substructure before it gives up.
HOST_WAIT = 30.0
#: Plant modes: lockstep (each step waits for its commands) or free running.
PLANT_MODES = ("lockstep", "free_running")
