"""MDMA simulator: the ROS-free dynamics core (:mod:`sim_node.dynamics`), the
offline loop, the plant and assembly-manager nodes, and the ``lss`` tools."""

import os as _os

# A step is a few small dense products: a multi-threaded BLAS is several times
# slower on 2 cores and changes summation order between runs. One thread,
# set before NumPy is first imported (callers may override).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_var, "1")
