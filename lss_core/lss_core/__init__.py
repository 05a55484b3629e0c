"""The ROS-free library of the simulator: physics, database, plans, control laws.

Layers (docs/architecture.md): this package imports NumPy, SciPy, PyYAML, threadpoolctl,
pydantic and the standard library only (python-control, the optional extra,
inside :func:`lss_core.linear.export.to_control`); nodes and tools build on it.

- :mod:`lss_core.dynamics`: substructure models, MDMA assembly, the
  generalized-α integrators, TDMA, modal analysis;
- :mod:`lss_core.elements`: the element kinds (truss, plate) and the joint
  rules between them, one module per kind;
- :mod:`lss_core.linear`: a stage's state-space model, its poles and mode
  shapes, for control design;
- :mod:`lss_core.database`, :mod:`lss_core.seed`: the substructure database
  and its seed file;
- :mod:`lss_core.plan`, :mod:`lss_core.assembly_schedule`,
  :mod:`lss_core.stage_rule`: assembly plans and when stages attach;
- :mod:`lss_core.control`: the control laws (Eq. 23 and others);
- :mod:`lss_core.lockstep`: the ROS-free state machines the nodes drive;
- :mod:`lss_core.offline`: the closed loop without ROS;
- :mod:`lss_core.defaults`: every default value, in one place.
"""

import os as _os
import sys as _sys

# A step is a few small dense products: a multi-threaded BLAS is several times
# slower on 2 cores, and its threads split a product differently from one thread,
# so a run would not equal the same plan run elsewhere bit for bit (the nodes
# run one thread). One thread, set before NumPy is first imported; a caller that
# imported NumPy first (a user's script) has its BLAS pool limited here instead.
# A caller that sets one of the variables keeps its choice.
_BLAS_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
_caller_chose = any(_var in _os.environ for _var in _BLAS_VARIABLES)
for _var in _BLAS_VARIABLES:
    _os.environ.setdefault(_var, "1")
if "numpy" in _sys.modules and not _caller_chose:
    from threadpoolctl import threadpool_limits as _threadpool_limits

    _threadpool_limits(1)
