"""The substructure database: substructure types and assembly sequences in SQLite.

One module per responsibility, every name importable from here:
:mod:`~lss_core.database.schema` (the SQLite schema, versions, connections,
errors), :mod:`~lss_core.database.paths` (where the files are),
:mod:`~lss_core.database.encoding` (arrays and matrices as BLOBs, their
hashes), :mod:`~lss_core.database.preflight` (memory and writability checks
before any work), :mod:`~lss_core.database.writing` (creation from the seed,
imports), :mod:`~lss_core.database.store` (the open database and its
queries), :mod:`~lss_core.database.integrity` (``lss db check``).

docs/model.md section 1: each substructure's model comes from a database and is
never changed after it is added. A type's assembled matrices are stored (not
recomputed) and verified against their SHA-256 whenever they are loaded.

Paths
-----
- database: ``$LSS_DATABASE`` if set, else
  ``${XDG_DATA_HOME:-~/.local/share}/lss/substructures.sqlite``
  (:func:`default_database_path`);
- seed: ``$LSS_SEED`` if set, else the repository's
  ``msgs_config/config/substructures.yaml`` (editable install), else
  ``<sys.prefix>/share/lss_msgs/config/substructures.yaml``
  (:func:`default_seed_path`).

:func:`open_database` creates a missing database from the seed, atomically
(built in a temporary file next to it, then renamed into place). Readers use
read-only connections (SQLite URI ``mode=ro``); every write is one
``BEGIN IMMEDIATE`` ... ``COMMIT`` transaction, rolled back on any error.

Schema (version :data:`DATABASE_SCHEMA_VERSION`, in ``PRAGMA user_version``
and ``meta.schema_version``; ``PRAGMA application_id`` = :data:`APPLICATION_ID`):

- ``meta(key, value)``: schema_version, created (ISO 8601 UTC), created_by,
  seed (path) and seed_sha256;
- ``substructure_types``: name, kind, description, spec_json (the validated
  definition, :attr:`~lss_core.elements.base.TypeDefinition.spec`),
  parameters_json (E Pa, ρ kg/m³, A m², β s, ν; a plate's h m, D N·m, size,
  mesh and gap), n_nodes, n_rods (0 for a plate),
  node_xyz (BLOB float64 ``<f8``, shape (n_nodes, 3), m), rods (BLOB int64
  ``<i8``, shape (n_rods, 2)), n_elements and elements (a plate's four-node
  elements, BLOB int64 ``<i8``, shape (n_elements, 4); schema version 2),
  frames_json ({name: [node, ...]}),
  length (m), mass_kg, content_hash (:func:`~lss_core.dynamics.substructure.model_hash`),
  source (file imported from), created;
- ``type_matrices``: one row per type and matrix ``mass_consistent``,
  ``mass_lumped`` (kg), ``stiffness`` (N/m), ``damping`` (N·s/m): CSR arrays
  indptr / indices (``<i8``) and data (``<f8``) as BLOBs, n_rows, n_cols,
  nnz, dtype, index_dtype and sha256 (:func:`matrix_sha256`);
- ``assembly_sequences(name, description, source, created)`` and
  ``sequence_entries(sequence_name, position, type_name)``, position 0-based.
"""

import os  # noqa: F401 - lss_core.database.os: tests replace os.access through it

from lss_core.database.encoding import encode_matrix, matrix_sha256
from lss_core.database.integrity import REBUILD_RTOL, CheckReport
from lss_core.database.paths import default_database_path, default_seed_path
from lss_core.database.preflight import (
    BYTES_PER_SEQUENCE_ENTRY,
    DENSE_MATRICES_PER_TYPE,
    check_seed_size,
    estimate_seed_memory,
)
from lss_core.database.schema import (
    APPLICATION_ID,
    DATABASE_SCHEMA_VERSION,
    MATRIX_NAMES,
    READABLE_SCHEMA_VERSIONS,
    DatabaseError,
    DatabaseIntegrityError,
)
from lss_core.database.store import SequenceSummary, SubstructureDatabase, TypeSummary, open_database
from lss_core.database.writing import ImportReport, create_database

__all__ = [
    "APPLICATION_ID",
    "BYTES_PER_SEQUENCE_ENTRY",
    "DATABASE_SCHEMA_VERSION",
    "DENSE_MATRICES_PER_TYPE",
    "MATRIX_NAMES",
    "READABLE_SCHEMA_VERSIONS",
    "REBUILD_RTOL",
    "CheckReport",
    "DatabaseError",
    "DatabaseIntegrityError",
    "ImportReport",
    "SequenceSummary",
    "SubstructureDatabase",
    "TypeSummary",
    "check_seed_size",
    "create_database",
    "default_database_path",
    "default_seed_path",
    "encode_matrix",
    "estimate_seed_memory",
    "matrix_sha256",
    "open_database",
]
