"""Checks before any work starts: will an import fit in memory, can the database be written."""

from __future__ import annotations

import os
from pathlib import Path

from lss_core.database.schema import DatabaseError
from lss_core.elements.registry import seed_form
from lss_core.errors import InputError
from lss_core.resources import available_memory, format_bytes

#: Dense DOF x DOF float64 matrices built per substructure type while it is parsed and stored
#: (mass consistent and lumped, stiffness, damping and their encoded copies).
DENSE_MATRICES_PER_TYPE = 6
#: Bytes per entry of an assembly sequence while it is expanded and stored (name, row, index).
BYTES_PER_SEQUENCE_ENTRY = 200


def _type_dof(entry) -> tuple[int, str, object] | None:
    """(DOF, field path, value) a raw type entry would have, from its size field; None if not yet checkable."""
    if not isinstance(entry, dict) or not isinstance(entry.get("geometry"), dict):
        return None
    form = seed_form(entry.get("kind"))
    return None if form is None else form.estimate_dof(entry)


def estimate_seed_memory(data) -> list:
    """(bytes, field path, value, what) of each type and sequence of a raw seed document, largest first."""
    items = []
    types = data.get("substructure_types") if isinstance(data, dict) else None
    for name, entry in (types or {}).items() if isinstance(types, dict) else ():
        dof = _type_dof(entry)
        if dof is not None:
            n, field_name, value = dof
            need = DENSE_MATRICES_PER_TYPE * 8 * n * n
            what = f"{n:,} DOF: {DENSE_MATRICES_PER_TYPE} dense {n:,} x {n:,} float64 matrices"
            items.append((need, f"substructure_types.{name}.{field_name}", value, what))
    sequences = data.get("assembly_sequences") if isinstance(data, dict) else None
    for name, entry in (sequences or {}).items() if isinstance(sequences, dict) else ():
        repeat = entry.get("repeat") if isinstance(entry, dict) else None
        count = repeat.get("count") if isinstance(repeat, dict) else None
        if isinstance(count, int) and not isinstance(count, bool) and count > 0:
            items.append(
                (
                    count * BYTES_PER_SEQUENCE_ENTRY,
                    f"assembly_sequences.{name}.repeat.count",
                    count,
                    f"{count:,} entries",
                )
            )
    return sorted(items, key=lambda item: -item[0])


def check_seed_size(data, source: str, available: int | None = None) -> int:
    """Refuse (InputError) a seed/import document whose models would not fit in memory; returns the estimate.

    Estimated from the raw document before anything is built: each type's DOF come from its seed
    form (:attr:`SeedForm.estimate_dof <lss_core.elements.base.SeedForm.estimate_dof>`; a
    ``bay_truss`` with B bays has 4(B+1) nodes and 12(B+1) DOF, a ``truss`` 3 DOF per node), and
    each type's :data:`DENSE_MATRICES_PER_TYPE` dense matrices take 8 DOF² bytes each.
    """
    items = estimate_seed_memory(data)
    total = sum(item[0] for item in items)
    available = available_memory() if available is None else available
    if items and available is not None and total > available:
        need, field_path, value, what = items[0]
        raise InputError(
            source,
            field_path,
            value,
            f"the import would need about {format_bytes(total)} of memory ({what}, {format_bytes(need)}) "
            f"but {format_bytes(available)} is available",
        )
    return total


def check_writable(path: Path) -> None:
    """Refuse (DatabaseError) a database file, or its directory (journal), that cannot be written."""
    for where, what in ((path, "the database file"), (path.parent, "its directory (for the journal)")):
        if not os.access(where, os.W_OK):
            reason = "is on a read-only file system" if _read_only_fs(where) else "is not writable"
            raise DatabaseError(path, "(file)", str(path), f"{what} {reason}; nothing was imported")


def _read_only_fs(path: Path) -> bool:
    try:
        return bool(os.statvfs(path).f_flag & os.ST_RDONLY)
    except OSError:
        return False
