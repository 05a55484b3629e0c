"""The lowest mode shapes of a stage, as node displacements ready to draw.

The modes are those of the constrained structure (:func:`lss_core.linear.state_space.lowest_modes`
on the null space of Φ, checked the same way), expanded back to every DOF,
φ = T ψ, and handed to :class:`lss_core.visualization.TrussView`, which knows
how each element kind is drawn (a panel's (w, θx, θy) is drawn at (0, 0, w)).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lss_core import defaults
from lss_core.dynamics.assembly import build_structure
from lss_core.dynamics.substructure import SubstructureModel
from lss_core.linear.state_space import lowest_modes, stage_matrices
from lss_core.visualization import TrussView


@dataclass
class StageModeShapes:
    """The lowest modes of one stage.

    frequencies_hz : ndarray, shape (n_modes,)
    shapes : ndarray, shape (n_modes, n_nodes, 3)
        Each mode's drawn node displacement (x, y, z), scaled so that its largest |component| is 1 (-).
    dof_shapes : ndarray, shape (n_modes, n_nodes, 3)
        The same modes as node DOF values (a panel node's (w, θx, θy)), same scale: what
        :meth:`TrussView.markers` and :meth:`TrussView.deformed` take.
    view : TrussView
        The undeformed geometry and what to draw.
    """

    stage: int
    frequencies_hz: np.ndarray
    shapes: np.ndarray
    dof_shapes: np.ndarray
    view: TrussView

    @property
    def length(self) -> float:
        """Extent of the structure along x, m."""
        x = self.view.node_xyz[:, 0]
        return float(x.max() - x.min())

    def deformed(self, mode: int, amplitude: float) -> np.ndarray:
        """Node positions (n_nodes, 3), m, of mode ``mode`` (0-based) with its largest displacement ``amplitude`` m."""
        return self.view.node_xyz + amplitude * self.shapes[mode]


def stage_mode_shapes(
    models: Sequence[SubstructureModel], count: int = 6, mass: str = defaults.MASS
) -> StageModeShapes:
    """The lowest ``count`` mode shapes of the stage made of ``models`` (first root fixed)."""
    structure = build_structure(models, mass)
    sm = stage_matrices(structure)
    omega2, psi, _, _ = lowest_modes(sm.stiffness, sm.mass, count, sm.strain)
    phi = structure.constraint_null_space() @ psi  # (n_dof, count)
    view = TrussView.from_structure(structure)
    shapes = np.empty((count, view.n_nodes, 3))
    dof_shapes = np.empty_like(shapes)
    for m in range(count):
        drawn = view.deformed(phi[:, m]) - view.node_xyz
        scale = np.abs(drawn).max()
        shapes[m], dof_shapes[m] = drawn / scale, phi[:, m].reshape(-1, 3) / scale
    return StageModeShapes(len(models), np.sqrt(np.maximum(omega2, 0.0)) / (2 * np.pi), shapes, dof_shapes, view)
