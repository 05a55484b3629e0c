"""The element kinds and joint rules a run knows: built-ins plus registered ones.

A kind's module defines its :class:`~lss_core.elements.base.ElementKind`
instance as ``KIND`` and the joints it takes as ``JOINTS`` (a tuple of
:class:`~lss_core.elements.base.JointRule`, keyed by the two kinds). The
built-in modules of :data:`BUILTIN_KIND_MODULES` are loaded on the first
look-up, so the dynamics modules can import this one at no cost and without
an import cycle. Adding a kind is one module plus its line there (or a
:func:`register_kind` and :func:`register_joint` call from outside).
"""

from __future__ import annotations

from importlib import import_module

from lss_core.elements.base import ElementKind, JointRule, SeedForm

#: Modules of the built-in kinds, in registration order (the seed schema's union lists their forms in it).
BUILTIN_KIND_MODULES = ("lss_core.elements.truss", "lss_core.elements.plate")

_KINDS: dict[str, ElementKind] = {}
_FORMS: dict[str, tuple[SeedForm, ElementKind]] = {}
_JOINTS: dict[tuple[str, str], JointRule] = {}
_loaded = False


def _load_builtins() -> None:
    global _loaded
    if _loaded:
        return
    for name in BUILTIN_KIND_MODULES:
        module = import_module(name)
        _add_kind(module.KIND)
        for rule in module.JOINTS:
            _add_joint(rule)
    _loaded = True


def register_kind(kind: ElementKind) -> ElementKind:
    """Add ``kind`` and its seed forms; ValueError if one of their names is taken."""
    _load_builtins()
    return _add_kind(kind)


def register_joint(rule: JointRule) -> JointRule:
    """Add the joint rule for its (previous kind, new kind); ValueError if there is one."""
    _load_builtins()
    return _add_joint(rule)


def _add_kind(kind: ElementKind) -> ElementKind:
    if not isinstance(kind, ElementKind):
        raise ValueError(f"{kind!r} is not an ElementKind")
    # A name means one kind, whether it is read as a kind or as a seed form (kind_of takes both).
    taken = {**{n: k for n, (_, k) in _FORMS.items()}, **_KINDS}
    for name in dict.fromkeys([kind.name, *(f.name for f in kind.seed_forms)]):
        if name in taken:
            raise ValueError(f"{name!r} of element kind {kind.name!r} is taken by {taken[name]!r}")
    _KINDS[kind.name] = kind
    for form in kind.seed_forms:
        _FORMS[form.name] = (form, kind)
    return kind


def _add_joint(rule: JointRule) -> JointRule:
    kinds = tuple(rule.kinds)
    if kinds in _JOINTS:
        raise ValueError(f"a joint from {kinds[0]!r} to {kinds[1]!r} is registered already")
    _JOINTS[kinds] = rule
    return rule


def registered_kinds() -> dict[str, ElementKind]:
    """Name -> kind, in registration order."""
    _load_builtins()
    return dict(_KINDS)


def element_kind(name: str) -> ElementKind:
    """The kind of models with ``SubstructureModel.kind == name``; KeyError naming the known ones."""
    _load_builtins()
    kind = _KINDS.get(name)
    if kind is None:
        raise KeyError(f"unknown element kind {name!r} (known: {', '.join(_KINDS)})")
    return kind


def seed_forms() -> tuple[SeedForm, ...]:
    """Every registered seed form (``kind:`` value of the seed file), in registration order."""
    _load_builtins()
    return tuple(form for form, _ in _FORMS.values())


def seed_form(name) -> SeedForm | None:
    """The seed form ``kind: name``, or None (also for a value that is no string)."""
    _load_builtins()
    entry = _FORMS.get(name) if isinstance(name, str) else None
    return None if entry is None else entry[0]


def kind_of(name: str) -> ElementKind:
    """The element kind named ``name`` or built by the seed form ``name``; KeyError if neither."""
    _load_builtins()
    if name in _KINDS:
        return _KINDS[name]
    entry = _FORMS.get(name) if isinstance(name, str) else None
    if entry is None:
        raise KeyError(f"unknown substructure kind {name!r} (known: {', '.join(dict.fromkeys([*_FORMS, *_KINDS]))})")
    return entry[1]


def joint_rule(prev_kind: str, new_kind: str) -> JointRule | None:
    """The rule joining a ``prev_kind`` tip to a ``new_kind`` root, or None if they cannot be joined."""
    _load_builtins()
    return _JOINTS.get((prev_kind, new_kind))


def no_joint_reason(prev_kind: str, new_kind: str) -> str:
    """Why a ``new_kind`` cannot follow a ``prev_kind`` ("a truss cannot be attached to a panel's tip")."""
    return f"a {element_kind(new_kind).noun} cannot be attached to a {element_kind(prev_kind).noun}'s tip"
