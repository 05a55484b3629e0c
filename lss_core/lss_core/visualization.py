"""The live 3-D view of the structure as marker data (ROS-free: NumPy only).

:class:`TrussView` holds what does not change during a stage: the undeformed
global node coordinates, each substructure's lines as pairs of global node
indices (a truss's rods; a panel's element edges), a panel's surface as
triangles, and its actuator-frame nodes. :meth:`TrussView.markers` turns a
displacement vector (3 per node) and an exaggeration factor into the data of
a ``visualization_msgs/MarkerArray`` (:class:`MarkerData`, one per marker):

- per substructure i (1-based), a ``LINE_LIST`` in namespace
  ``substructure_<i>`` with id i: the rods (a panel: its mesh lines) of the
  deformed shape ``x + exaggeration * u``, two points per line, one colour
  per substructure from :data:`PALETTE`, line width :data:`LINE_WIDTH`;
- per panel i, a ``TRIANGLE_LIST`` in namespace ``panel_<i>`` with id i: its
  deformed surface, two triangles per element, its colour at alpha
  :data:`PANEL_ALPHA`;
- one ``SPHERE_LIST`` in namespace ``actuators`` (id 0): the centroid of each
  substructure's actuator frame, deformed the same way, coloured like its
  substructure.

What each substructure draws (lines, triangles) and how its node DOF become
a drawn displacement is its element kind's (:mod:`lss_core.elements`): a
panel node's DOF are (w, θx, θy), it is drawn displaced by (0, 0, w).
All coordinates are in the frame :data:`FRAME_ID` (global x along the
structure, m). :mod:`sim_node.visualization_markers` builds the message.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lss_core.dynamics.substructure import DOF_PER_NODE
from lss_core.elements.registry import element_kind

FRAME_ID = "lss"
LINE_WIDTH = 0.05  # m, scale.x of the LINE_LIST markers
ACTUATOR_DIAMETER = 0.4  # m, scale of the SPHERE_LIST marker
ACTUATOR_NAMESPACE = "actuators"
LINE_LIST = "LINE_LIST"
SPHERE_LIST = "SPHERE_LIST"
TRIANGLE_LIST = "TRIANGLE_LIST"
PANEL_ALPHA = 0.6  # opacity of a panel's surface

#: RGBA, one per substructure (cycled beyond 20): Tableau 20, dark tones first.
PALETTE: tuple[tuple[float, float, float, float], ...] = tuple(
    (int(h[0:2], 16) / 255.0, int(h[2:4], 16) / 255.0, int(h[4:6], 16) / 255.0, 1.0)
    for h in (
        "1f77b4",
        "ff7f0e",
        "2ca02c",
        "d62728",
        "9467bd",
        "8c564b",
        "e377c2",
        "7f7f7f",
        "bcbd22",
        "17becf",
        "aec7e8",
        "ffbb78",
        "98df8a",
        "ff9896",
        "c5b0d5",
        "c49c94",
        "f7b6d2",
        "c7c7c7",
        "dbdb8d",
        "9edae5",
    )
)


def substructure_color(index: int) -> tuple[float, float, float, float]:
    """RGBA of 1-based substructure ``index`` (distinct for the first len(PALETTE))."""
    return PALETTE[(index - 1) % len(PALETTE)]


def substructure_namespace(index: int) -> str:
    return f"substructure_{index}"


def panel_namespace(index: int) -> str:
    return f"panel_{index}"


@dataclass(frozen=True)
class MarkerData:
    """The content of one Marker: ``points`` (n, 3) m, in :data:`FRAME_ID`.

    ``colors`` is (n, 4) RGBA per point or None (then ``color`` for all);
    ``scale`` is (x, y, z), m.
    """

    ns: str
    id: int
    type: str
    points: np.ndarray
    color: tuple[float, float, float, float]
    scale: tuple[float, float, float]
    colors: np.ndarray | None = None


class TrussView:
    """Undeformed geometry and rod topology of a structure; see the module docstring.

    Parameters
    ----------
    node_xyz : (n_nodes, 3)
        Undeformed global node coordinates, m.
    rod_nodes : sequence of (n_rods_s, 2) int arrays
        Per substructure, the global node indices of each rod.
    actuator_nodes : sequence of int arrays
        Per substructure, the global node indices of its actuator frame.
    redrawn : sequence of (ElementKind, int array), optional
        Per element kind whose node DOF are not the drawn (x, y, z) displacement
        (a panel's (w, θx, θy), drawn at (0, 0, w)), the global indices of its nodes.
    triangles : sequence of (n_tri_s, 3) int arrays, optional
        Per substructure, the global node triples of its surface (empty for a truss).
    """

    def __init__(
        self, node_xyz, rod_nodes: Sequence, actuator_nodes: Sequence, redrawn: Sequence = (), triangles: Sequence = ()
    ) -> None:
        self.node_xyz = np.ascontiguousarray(node_xyz, dtype=np.float64)
        if self.node_xyz.ndim != 2 or self.node_xyz.shape[1] != 3:
            raise ValueError(f"node_xyz must have shape (n_nodes, 3), not {self.node_xyz.shape}")
        if len(rod_nodes) != len(actuator_nodes):
            raise ValueError("rod_nodes and actuator_nodes must list the same substructures")
        n = self.node_xyz.shape[0]
        self.segments: list[np.ndarray] = []  # per substructure: node index of each line-list point
        for rods in rod_nodes:
            rods = np.asarray(rods, dtype=np.int64)
            if rods.ndim != 2 or rods.shape[1] != 2:
                raise ValueError(f"rods must have shape (n_rods, 2), not {rods.shape}")
            self.segments.append(rods.reshape(-1))
        self.actuators = [np.asarray(a, dtype=np.int64).reshape(-1) for a in actuator_nodes]
        for idx in self.segments + self.actuators:
            if idx.size and (idx.min() < 0 or idx.max() >= n):
                raise ValueError(f"node index out of range 0..{n - 1}")
        # All line points at once, then split: one fancy-indexing pass per call.
        self._all_segments = np.concatenate(self.segments) if self.segments else np.zeros(0, dtype=np.int64)
        self._splits = np.cumsum([s.size for s in self.segments])[:-1]
        self.colors = np.array([substructure_color(i + 1) for i in range(self.n_substructures)]).reshape(-1, 4)
        self.redrawn = [(kind, np.asarray(nodes, dtype=np.int64).reshape(-1)) for kind, nodes in redrawn]
        self.triangles = [np.asarray(t, dtype=np.int64).reshape(-1) for t in triangles]

    @property
    def n_substructures(self) -> int:
        return len(self.segments)

    @property
    def n_nodes(self) -> int:
        return int(self.node_xyz.shape[0])

    # -- from a simulator --------------------------------------------------
    @classmethod
    def from_structure(cls, structure) -> TrussView:
        """From an :class:`~lss_core.dynamics.assembly.MDMAStructure` (q in block order, 3 per node)."""
        rods, actuators, triangles, nodes = [], [], [], []
        for block in structure.blocks:
            kind = element_kind(block.model.kind)
            first = block.dof_offset // DOF_PER_NODE
            rods.append(first + kind.drawn_lines(block.model))
            actuators.append(first + np.asarray(block.model.frames["actuator"], dtype=np.int64))
            triangles.append(first + kind.drawn_triangles(block.model))
            nodes.append((kind, first + np.arange(block.model.n_nodes)))
        return cls(structure.global_node_xyz(), rods, actuators, _redrawn(nodes), triangles)

    @classmethod
    def from_tdma_model(cls, model) -> TrussView:
        """From a :class:`~lss_core.dynamics.tdma.TDMAModel` (merged nodes, ``node_map``)."""
        parts = [(m, nm, element_kind(m.kind)) for m, nm in zip(model.models, model.node_map)]
        rods = [nm[kind.drawn_lines(m)] for m, nm, kind in parts]
        actuators = [nm[list(m.frames["actuator"])] for m, nm, _ in parts]
        triangles = [nm[kind.drawn_triangles(m)] for m, nm, kind in parts]
        return cls(model.node_xyz, rods, actuators, _redrawn([(kind, nm) for _, nm, kind in parts]), triangles)

    @classmethod
    def from_simulator(cls, sim) -> TrussView:
        """From a :class:`~lss_core.dynamics.simulation.StructureSimulator` of either method."""
        if sim.method == "tdma":
            return cls.from_tdma_model(sim.integrator.model)
        return cls.from_structure(sim.integrator.structure)

    # -- state -------------------------------------------------------------
    def deformed(self, u, exaggeration: float = 1.0) -> np.ndarray:
        """``x + exaggeration * u`` per node, (n_nodes, 3); ``u`` is 3 per node (flat or (n, 3)), m."""
        u = np.asarray(u, dtype=np.float64)
        if u.size != 3 * self.n_nodes:
            raise ValueError(f"displacement has {u.size} entries, expected 3 x {self.n_nodes} nodes")
        u = u.reshape(self.n_nodes, 3)
        if self.redrawn:
            u = u.copy()
            for kind, nodes in self.redrawn:
                u[nodes] = kind.drawn_displacement(u[nodes])
        return self.node_xyz + float(exaggeration) * u

    def markers(self, u, exaggeration: float = 1.0) -> list[MarkerData]:
        """The marker data of the deformed structure (module docstring)."""
        x = self.deformed(u, exaggeration)
        lines = x[self._all_segments]
        parts = np.split(lines, self._splits) if self.n_substructures > 1 else [lines]
        out = [
            MarkerData(
                substructure_namespace(i + 1), i + 1, LINE_LIST, pts, substructure_color(i + 1), (LINE_WIDTH, 0.0, 0.0)
            )
            for i, pts in enumerate(parts)
        ]
        for i, tri in enumerate(self.triangles):
            if tri.size:
                r, g, b, _ = substructure_color(i + 1)
                out.append(
                    MarkerData(
                        panel_namespace(i + 1), i + 1, TRIANGLE_LIST, x[tri], (r, g, b, PANEL_ALPHA), (1.0, 1.0, 1.0)
                    )
                )
        centroids = np.array([x[a].mean(axis=0) for a in self.actuators]).reshape(-1, 3)
        out.append(
            MarkerData(
                ACTUATOR_NAMESPACE,
                0,
                SPHERE_LIST,
                centroids,
                (1.0, 1.0, 1.0, 1.0),
                (ACTUATOR_DIAMETER,) * 3,
                self.colors,
            )
        )
        return out


def _redrawn(nodes) -> list:
    """[(kind, global nodes)] of the kinds whose DOF are not the drawn displacement, their nodes joined."""
    by_kind: dict = {}
    for kind, idx in nodes:
        if not kind.dof_is_displacement:
            by_kind.setdefault(kind.name, (kind, []))[1].append(idx)
    return [(kind, np.concatenate(parts)) for kind, parts in by_kind.values()]


def node_displacements(sim) -> np.ndarray:
    """The simulator's current displacement of every node of its view, (n_nodes, 3), m.

    MDMA: q itself (block order, 3 per node). TDMA: q expanded to every
    node, the fixed root frame's DOF zero, an eliminated panel root edge from
    its joint. A panel node's 3 values are (w, θx, θy) (see :meth:`TrussView.deformed`).
    """
    q = np.asarray(sim.integrator.q, dtype=np.float64)
    if sim.method == "tdma":
        q = sim.integrator.model.expand(q)
    return q.reshape(-1, DOF_PER_NODE)
