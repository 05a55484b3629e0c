"""What an element kind is: the objects :mod:`lss_core.elements.registry` holds.

An :class:`ElementKind` is one kind of substructure (the ``kind`` of a
:class:`~lss_core.dynamics.substructure.SubstructureModel`): the seed forms
that build it (:class:`SeedForm`, a ``kind:`` value of the seed file with
its schema), how a newly attached one takes its initial state, how TDMA
assembles its elements from geometry and material, its strain energy for
the modal refinement, and how it is drawn. A :class:`JointRule` joins the
tip of one kind to the root of another (docs/model.md sections 3 and 8).

The physics stays in :mod:`lss_core.dynamics` (``truss.py``, ``plate.py``,
``joints.py``, ``rigid_attach.py``); a kind's module
(:mod:`lss_core.elements.truss`, :mod:`lss_core.elements.plate`) calls it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

#: Relative tolerance (of the largest coordinate, at least 1 m) for
#: interface-frame positions to coincide when substructures are joined.
INTERFACE_TOL = 1e-9


@dataclass(frozen=True)
class TypeDefinition:
    """A validated substructure type.

    Attributes
    ----------
    name, kind, description : str
        ``kind`` is the seed form (``bay_truss``, ``truss``, ``plate``), not the model's kind.
    spec : dict
        The normalised, JSON-serialisable definition (defaults filled in,
        numbers as float/int); :func:`lss_core.seed.parse_type` of it gives the same type.
    model : SubstructureModel
        The matrices computed from ``spec``.
    rigid_body_modes : int
        Zero-energy modes of the free stiffness (6 for a truss, 3 for a plate once validated).
    """

    name: str
    kind: str
    description: str
    spec: dict
    model: Any
    rigid_body_modes: int


@dataclass(frozen=True)
class Interface:
    """What joining a type to its neighbours needs (docs/model.md section 3).

    Attributes
    ----------
    root_xyz, tip_xyz : ndarray, shape (n_frame_nodes, 3)
        Local coordinates of the root and tip frame nodes, m.
    length : float
        x offset to the next substructure, m.
    kind : str
        The element kind (``ElementKind.name``: which joint it takes).
    """

    root_xyz: np.ndarray
    tip_xyz: np.ndarray
    length: float
    kind: str = "truss"

    @classmethod
    def of(cls, node_xyz, frames: Mapping[str, Iterable[int]], length: float, kind: str = "truss") -> Interface:
        """From stored geometry; ``kind`` is an element kind or a seed form (KeyError if neither)."""
        from lss_core.elements.registry import kind_of

        xyz = np.asarray(node_xyz, dtype=np.float64)
        return cls(xyz[list(frames["root"])], xyz[list(frames["tip"])], float(length), kind_of(kind).name)

    @classmethod
    def of_model(cls, model) -> Interface:
        return cls.of(model.node_xyz, model.frames, model.length, model.kind)


@dataclass(frozen=True)
class SeedForm:
    """One ``kind:`` value of the seed file and what reads it.

    Attributes
    ----------
    name : str
        The ``kind:`` value (``bay_truss``).
    schema : type
        Its :class:`~lss_core.schema.Schema` model; its ``kind`` field is ``Literal[name]``.
        The seed file's union of type schemas is made of these, in registration order.
    build : callable(name, validated schema, source, path) -> TypeDefinition
        The matrices of a validated type and the checks that need them (mechanisms);
        raises :class:`~lss_core.errors.InputError` naming ``path``. The definition's
        ``spec`` validates against ``schema`` again (the database rebuilds from it) and
        has ``geometry`` and ``frames`` entries (``lss db show`` prints them).
    estimate_dof : callable(raw entry) -> (n_dof, field, value) or None
        The DOF the raw (unvalidated) entry would have, the field that says so and its
        value, for the memory check before anything is built; None while not checkable.
    """

    name: str
    schema: type
    build: Callable
    estimate_dof: Callable[[dict], tuple | None]


@dataclass(frozen=True)
class Attachment:
    """What a substructure attached during a run starts from (docs/model.md sections 5 and 8).

    Attributes
    ----------
    new_xyz : ndarray (n_nodes, 3)
        Undeformed global positions of the new substructure's nodes, m.
    root_nodes : sequence of int
        Its root frame's local nodes.
    tip_xyz : ndarray (n_tip, 3)
        Undeformed global positions of the previous substructure's tip nodes, m.
    tip_q, tip_v : ndarray (n_tip, 3) or (3 n_tip,)
        Their displacements (m) and velocities (m/s).
    root_values : callable () -> (root_q, root_v)
        The new root DOF the joint gives (J q_tip, J v_tip), (3 n_root,) each;
        computed on demand.
    """

    new_xyz: np.ndarray
    root_nodes: tuple
    tip_xyz: np.ndarray
    tip_q: np.ndarray
    tip_v: np.ndarray
    root_values: Callable[[], tuple]


@dataclass(frozen=True)
class JointRule:
    """The joint from the tip of a ``kinds[0]`` to the root of a ``kinds[1]``.

    Attributes
    ----------
    kinds : (str, str)
        Element kinds (previous, new).
    matrix : callable(prev_model, tip_xyz, new_model, root_xyz, scale) -> ndarray (3 n_root, 3 n_tip)
        J of ``q_root(new) = J q_tip(prev)`` from the frames' global node positions
        (m) and their scale (largest coordinate, at least 1 m); ValueError for
        frames that do not meet. See :mod:`lss_core.dynamics.joints`.
    merges_nodes : bool
        J is the identity (root node k coincides with tip node k): MDMA writes the
        rows ``q_tip - q_root = 0`` directly and TDMA merges the nodes; otherwise
        TDMA eliminates the root DOF through J.
    mismatch : callable(prev_name, prev Interface, new_name, new Interface) -> str or None
        Why two types placed one after the other cannot be joined (the seed's and
        the database's check of a sequence), None if they can.
    """

    kinds: tuple
    matrix: Callable
    merges_nodes: bool
    mismatch: Callable


class ElementKind:
    """One kind of substructure; a subclass per kind, one instance registered.

    Class attributes
    ----------------
    name : str
        ``SubstructureModel.kind`` of its models.
    noun : str
        What a message calls one ("truss", "panel").
    seed_forms : tuple of SeedForm
        The seed file's ``kind:`` values that build it.
    z_component : int
        The node DOF (0, 1, 2) that is the displacement along global z.
    database_version : int
        The first database schema version that can store it (version 1 has no plate elements).
    """

    name: ClassVar[str]
    noun: ClassVar[str]
    seed_forms: ClassVar[tuple] = ()
    z_component: ClassVar[int] = 2
    database_version: ClassVar[int] = 1

    # -- attachment during a run ----------------------------------------------
    def attachment_state(self, attach: Attachment):
        """(q, v), each (n_nodes, 3), of a substructure of this kind attached now."""
        raise NotImplementedError

    # -- TDMA: the elements from geometry and material --------------------------
    def batch_key(self, model):
        """Models with the same key (not None) may be assembled by one :meth:`element_matrices` call."""
        return None

    def element_matrices(self, node_xyz: np.ndarray, parts: list):
        """(K, M_consistent, M_lumped), CSR (3 n, 3 n), of ``parts`` [(model, node_map)] in a mesh of n nodes.

        ``node_map`` (n_nodes_s,) gives each local node's index in ``node_xyz`` (n, 3), m.
        Units N/m and kg. Damping is C = β K with the model's ``damping_beta``.
        """
        raise NotImplementedError

    # -- modal analysis -------------------------------------------------------------
    def has_strain_energy(self, model) -> bool:
        """Whether :meth:`strain_energy_x2` can sum this model's strain energy element by element."""
        return False

    def strain_energy_x2(self, model, node_xyz: np.ndarray, node_map, u: np.ndarray) -> np.ndarray:
        """Twice the strain energy per mode, (n_modes,), J, for node displacements u (3 n, n_modes).

        ``node_map`` as in :meth:`element_matrices`, or None when ``node_xyz`` is the model's own.
        """
        raise NotImplementedError

    # -- drawing (lss_core.visualization) ------------------------------------------
    #: Whether a node's 3 DOF are its (x, y, z) displacement as drawn; if not, :meth:`drawn_displacement`.
    dof_is_displacement: ClassVar[bool] = True

    def drawn_lines(self, model) -> np.ndarray:
        """Local node pairs drawn as lines, (n_lines, 2)."""
        raise NotImplementedError

    def drawn_triangles(self, model) -> np.ndarray:
        """Local node triples of its drawn surface, (n_tri, 3); none by default."""
        return np.zeros((0, 3), dtype=np.int64)

    def drawn_displacement(self, u: np.ndarray) -> np.ndarray:
        """The drawn (x, y, z) displacement (n, 3) of nodes with DOF values u (n, 3)."""
        return u

    def __repr__(self) -> str:
        return f"<element kind {self.name!r}>"
