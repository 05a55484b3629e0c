"""The plant, assembly-manager and recorder nodes: thin ROS 2 shells over :mod:`lss_core`."""

import lss_core  # noqa: F401  (pins BLAS to one thread before NumPy loads)
