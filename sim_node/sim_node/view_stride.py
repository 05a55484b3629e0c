"""How often the plant publishes its live 3-D view (``/lss/visualization``): a function of the view's size.

No ROS here: ``lss run``'s preflight (:mod:`lss_cli.run_preflight`) counts the views a bag will hold with
the same rule as the plant (:mod:`sim_node.plant_node`).
"""

from __future__ import annotations

import math


def view_stride(view_bytes: int, every: int, h: float, bytes_per_s: float) -> int:
    """Steps between two live views of ``view_bytes`` bytes: the smallest multiple of ``every`` (steps, the
    visualization_rate grid) at which views of that size make at most ``bytes_per_s`` bytes per simulated
    second of step ``h`` s (``bytes_per_s`` 0: ``every``)."""
    if bytes_per_s <= 0:
        return every
    return every * max(1, math.ceil(view_bytes / (every * h * bytes_per_s)))
