"""A growing structure stepped with frame forces, and the record of a run.

:class:`StructureSimulator` is what both the offline loop
(:mod:`lss_core.offline`) and the plant node drive.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from lss_core import defaults
from lss_core.dynamics.assembly import MDMAStructure
from lss_core.dynamics.mdma_integrator import MDMAIntegrator
from lss_core.dynamics.substructure import SubstructureModel
from lss_core.dynamics.tdma import TDMAIntegrator

METHODS = ("mdma", "tdma")


@dataclass
class StepOutputs:
    """Sampled outputs of every present substructure at t_k, each shape (N,).

    y, tip_z in m; ydot, tip_zdot in m/s (docs/model.md section 4).
    """

    y: np.ndarray
    ydot: np.ndarray
    tip_z: np.ndarray
    tip_zdot: np.ndarray


class FrameAverages:
    """Means of a vector over each substructure's frame DOF: y, ẏ, tip_z (docs/model.md sections 4, 8).

    Frames of equal size (every truss: 4 corners) are one (N, k) gather and a
    mean; frames of different sizes (a truss frame and a panel edge) a padded
    gather with weights 1/k_s.
    """

    def __init__(self, dof_lists) -> None:
        self._lists = [np.asarray(d, dtype=np.int64) for d in dof_lists]
        self._build()

    def _build(self) -> None:
        sizes = {d.size for d in self._lists}
        if len(sizes) == 1:
            self._index, self._weights = np.vstack(self._lists), None
            return
        width = max(sizes)
        self._index = np.zeros((len(self._lists), width), dtype=np.int64)
        self._weights = np.zeros((len(self._lists), width))
        for s, d in enumerate(self._lists):
            self._index[s, : d.size] = d
            self._weights[s, : d.size] = 1.0 / d.size

    def append(self, dofs) -> None:
        self._lists.append(np.asarray(dofs, dtype=np.int64))
        if self._weights is None and dofs.size == self._index.shape[1]:
            self._index = np.vstack([self._index, self._lists[-1][None, :]])
        else:
            self._build()

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """The mean of ``x`` over each substructure's frame, (N,)."""
        if self._weights is None:
            return x[self._index].mean(axis=1)
        return (x[self._index] * self._weights).sum(axis=1)


class StructureSimulator:
    """A growing structure and its integrator, stepped with frame forces.

    The one object the offline loop and the plant node drive: it owns the
    integrator of the chosen method and the output index arrays, and knows
    which substructures are present and when each was attached.
    """

    def __init__(
        self,
        first: SubstructureModel,
        h: float,
        rho_inf: float,
        mass: str = defaults.MASS,
        method: str = defaults.METHOD,
    ):
        if method not in METHODS:
            raise ValueError(f"method {method!r} not one of {METHODS}")
        self.method = method
        if method == "mdma":
            structure = MDMAStructure(mass)
            structure.append(first)
            self.integrator = MDMAIntegrator(structure, h, rho_inf)
        else:
            self.integrator = TDMAIntegrator([first], h, rho_inf, mass)
        self.models: list[SubstructureModel] = [first]
        self.attach_times: list[float] = [0.0]
        self._index_outputs()
        self._needs_init = True

    @property
    def n_present(self) -> int:
        return len(self.models)

    @property
    def step_index(self) -> int:
        return self.integrator.step_index

    @property
    def t(self) -> float:
        return self.integrator.t

    def _index_outputs(self) -> None:
        self._sensor = FrameAverages(self.integrator.frame_z_dof_lists("sensor"))
        self._tip = FrameAverages(self.integrator.frame_z_dof_lists("tip"))

    def append(self, model: SubstructureModel) -> None:
        """Attach ``model`` at the tip now; the next :meth:`step` re-initialises.

        MDMA: constant time (one block, one constraint row per root-frame DOF,
        one factor block row, one row of output indices); the consistent re-initialisation at the next
        step is one O(N) solve. TDMA rebuilds its merged model (the baseline).
        """
        self.integrator.append(model)
        self.models.append(model)
        self.attach_times.append(self.t)
        if self.method == "mdma":
            block = self.integrator.structure.blocks[-1]
            self._sensor.append(block.frame_z_dofs("sensor"))
            self._tip.append(block.frame_z_dofs("tip"))
        else:
            self._index_outputs()
        self._needs_init = True

    def outputs(self) -> StepOutputs:
        q, v = self.integrator.q, self.integrator.v
        return StepOutputs(self._sensor(q), self._sensor(v), self._tip(q), self._tip(v))

    def prepare(self, forces: np.ndarray) -> None:
        """Consistent accelerations for this step's forces if the stage just changed."""
        if self._needs_init:
            self.integrator.initialize(forces)
            self._needs_init = False

    def predict(self) -> None:
        """The force-independent part of the next step, computed ahead (the plant calls it while it waits for
        the step's commands): the next :meth:`step` is bit for bit what it is without it. Integrators
        without ``predict`` compute everything in their step."""
        predict = getattr(self.integrator, "predict", None)
        if predict is not None:
            predict()

    def step(self, forces: np.ndarray) -> None:
        """Advance one step with frame forces (N, 2) [actuator, tip], N."""
        self.prepare(forces)
        self.integrator.step(forces)

    def constraint_residuals(self):
        return self.integrator.constraint_residuals()


@dataclass
class SimulationResult:
    """A finished run; arrays have steps+1 rows, columns per substructure.

    Columns of a substructure not yet attached hold NaN.
    """

    t: np.ndarray
    tip_z: np.ndarray
    y: np.ndarray
    ydot: np.ndarray
    u: np.ndarray
    constraint_residual: np.ndarray
    constraint_velocity_residual: np.ndarray
    stage_start_step: np.ndarray
    meta: dict[str, object] = field(default_factory=dict)
    settling_time: np.ndarray = field(default_factory=lambda: np.zeros(0))  # s per stage, NaN: not settled / no rule

    def save(self, path) -> None:
        np.savez_compressed(
            path,
            t=self.t,
            tip_z=self.tip_z,
            y=self.y,
            ydot=self.ydot,
            u=self.u,
            constraint_residual=self.constraint_residual,
            constraint_velocity_residual=self.constraint_velocity_residual,
            stage_start_step=self.stage_start_step,
            settling_time=self.settling_time,
            meta=np.array(json.dumps(self.meta, sort_keys=True, default=str)),  # JSON text: any reader can parse it
        )
