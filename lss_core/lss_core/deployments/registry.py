"""The deployments a run may name: the modules of this package plus the entry-point group.

Each module of :mod:`lss_core.deployments` (but :mod:`.base` and this one)
defines one :class:`~lss_core.deployments.base.Deployment` subclass, found
here by its ``name``; other packages register theirs under the Python
entry-point group ``lss.deployments`` (name -> Deployment subclass). Only
registered names can be made: no code is imported from a name a user gives.
"""

from __future__ import annotations

import importlib
import pkgutil
from functools import cache
from importlib.metadata import entry_points

import lss_core.deployments as _package
from lss_core.deployments.base import Deployment

ENTRY_POINT_GROUP = "lss.deployments"


@cache
def builtin_deployments() -> dict[str, type[Deployment]]:
    """Name -> class of every deployment module of this package, in the modules' alphabetical order."""
    found: dict[str, type[Deployment]] = {}
    for info in sorted(pkgutil.iter_modules(_package.__path__), key=lambda m: m.name):
        if info.name in ("base", "registry") or info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{_package.__name__}.{info.name}")
        for value in vars(module).values():
            if (
                isinstance(value, type)
                and issubclass(value, Deployment)
                and value.name
                and value.__module__ == module.__name__
            ):
                found[value.name] = value
    return found


def registered_deployments() -> dict[str, object]:
    """Name -> Deployment class (built-ins) or entry point (others, loaded on use)."""
    out: dict[str, object] = dict(builtin_deployments())
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        out.setdefault(ep.name, ep)
    return out


def deployment_class(name: str) -> type[Deployment]:
    """The class registered as ``name``; ValueError naming the known ones otherwise."""
    known = registered_deployments()
    if name not in known:
        raise ValueError(f"deployment {name!r} is not registered (known: {', '.join(sorted(known))})")
    cls = known[name]
    if not isinstance(cls, type):
        cls = cls.load()
    if not (isinstance(cls, type) and issubclass(cls, Deployment)):
        raise ValueError(f"deployment {name!r}: its entry point is not a Deployment subclass")
    return cls


def offered_deployments() -> list[type[Deployment]]:
    """The deployments ``lss run --deploy`` offers, the default first, then by name."""
    from lss_core import defaults

    offered = [deployment_class(name) for name in registered_deployments()]
    offered = [cls for cls in offered if cls.offered]
    return sorted(offered, key=lambda cls: (cls.name != defaults.DEPLOYMENT, cls.order, cls.name))


def parse_deployment(text: str) -> Deployment:
    """``process``, ``composed``, ``hosts``, ``hosts:K``, ``external`` ... -> the Deployment; ValueError if not one."""
    name, sep, count = str(text).partition(":")
    cls = deployment_class(name)
    return cls.from_text(count if sep else None)


def deployment(name: str, hosts: int = 0) -> Deployment:
    """The deployment ``name`` with ``hosts`` (the manager's ``deploy`` and ``hosts`` parameters)."""
    cls = deployment_class(name)
    return cls(int(hosts)) if cls.takes_hosts else cls()
