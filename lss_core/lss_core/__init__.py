"""The ROS-free library of the simulator: physics, database, plans, control laws.

Layers (docs/architecture.md): this package imports NumPy, SciPy, PyYAML,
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

# A step is a few small dense products: a multi-threaded BLAS is several times
# slower on 2 cores and changes summation order between runs. One thread,
# set before NumPy is first imported (callers may override).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_var, "1")
