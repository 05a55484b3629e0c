"""Linear models of a stage for control design (ROS-free).

- :mod:`lss_core.linear.state_space`: the constrained structure of a stage as
  a first-order state-space model in independent coordinates (full or
  reduced to its lowest modes), open or closed loop;
- :mod:`lss_core.linear.feedback`: the static output-feedback gains of a
  plan's linear control laws (Eq. 23);
- :mod:`lss_core.linear.poles`: closed-loop poles, frequencies and damping
  ratios per stage;
- :mod:`lss_core.linear.export`: ``.npz``, ``.mat`` and python-control.
"""

from lss_core.linear.state_space import StateSpaceModel, linearize_stage

__all__ = ["StateSpaceModel", "linearize_stage"]
