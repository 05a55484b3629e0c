"""Element kinds: everything that differs between a truss and a panel, one module per kind.

A substructure's ``kind`` (:attr:`SubstructureModel.kind
<lss_core.dynamics.substructure.SubstructureModel.kind>`) names an
:class:`~lss_core.elements.base.ElementKind`: its seed forms (the seed
file's ``kind:`` values with their schema and build), how a substructure of
the kind attached during a run takes its initial state, how TDMA assembles
its elements, its strain energy for the modal refinement and how it is
drawn. Joints are a table of :class:`~lss_core.elements.base.JointRule`
keyed by (previous kind, new kind): the joint matrix J, whether the nodes
merge, and the seed's check that two types meet.

- :mod:`lss_core.elements.truss`: ``truss`` (seed forms ``bay_truss`` and ``truss``), joint truss -> truss;
- :mod:`lss_core.elements.plate`: ``plate`` (seed form ``plate``), joints plate -> plate and truss -> plate;
- :mod:`lss_core.elements.registry`: the look-ups (:func:`element_kind`, :func:`joint_rule`, ...);
- :mod:`lss_core.elements.schema`: the seed schema parts the kinds share.

A new kind is a module defining ``KIND`` and ``JOINTS`` plus its name in
:data:`~lss_core.elements.registry.BUILTIN_KIND_MODULES`, or a
:func:`register_kind` / :func:`register_joint` call. The seed schema,
the database, MDMA, TDMA, modal analysis and the view then take it.
"""

from lss_core.elements.base import Attachment, ElementKind, Interface, JointRule, SeedForm, TypeDefinition
from lss_core.elements.registry import (
    element_kind,
    joint_rule,
    kind_of,
    register_joint,
    register_kind,
    registered_kinds,
    seed_form,
    seed_forms,
)

__all__ = [
    "Attachment",
    "ElementKind",
    "Interface",
    "JointRule",
    "SeedForm",
    "TypeDefinition",
    "element_kind",
    "joint_rule",
    "kind_of",
    "register_joint",
    "register_kind",
    "registered_kinds",
    "seed_form",
    "seed_forms",
]
