"""How the database stores arrays and matrices: BLOBs with their dtypes, and their SHA-256.

A type's four matrices (:data:`~lss_core.database.schema.MATRIX_NAMES`) are
stored as CSR arrays (``indptr``, ``indices`` little-endian int64, ``data``
little-endian float64) and verified against :func:`matrix_sha256` whenever
they are loaded.
"""

from __future__ import annotations

import hashlib
import sqlite3

import numpy as np
import scipy.sparse as sp

from lss_core.dynamics.substructure import DOF_PER_NODE, SubstructureModel

DATA_DTYPE = "<f8"
INDEX_DTYPE = "<i8"


def matrix_sha256(
    n_rows: int, n_cols: int, dtype: str, index_dtype: str, indptr: bytes, indices: bytes, data: bytes
) -> str:
    """SHA-256 (hex) of a stored CSR matrix: ``"rows,cols;dtype;index_dtype;"`` then the three BLOBs."""
    h = hashlib.sha256(f"{n_rows},{n_cols};{dtype};{index_dtype};".encode())
    for blob in (indptr, indices, data):
        h.update(bytes(blob))
    return h.hexdigest()


def encode_matrix(mat) -> dict:
    """CSR columns of ``type_matrices`` (without type_name / matrix) for a sparse matrix."""
    csr = sp.csr_matrix(mat, copy=True)
    csr.sum_duplicates()
    csr.sort_indices()
    cols = {
        "n_rows": int(csr.shape[0]),
        "n_cols": int(csr.shape[1]),
        "nnz": int(csr.nnz),
        "dtype": DATA_DTYPE,
        "index_dtype": INDEX_DTYPE,
        "indptr": np.ascontiguousarray(csr.indptr, dtype=INDEX_DTYPE).tobytes(),
        "indices": np.ascontiguousarray(csr.indices, dtype=INDEX_DTYPE).tobytes(),
        "data": np.ascontiguousarray(csr.data, dtype=DATA_DTYPE).tobytes(),
    }
    cols["sha256"] = matrix_sha256(
        *(cols[k] for k in ("n_rows", "n_cols", "dtype", "index_dtype", "indptr", "indices", "data"))
    )
    return cols


def decode_matrix(row: sqlite3.Row) -> tuple:
    """Stored matrix row -> (csr_matrix, computed sha256); ValueError if malformed."""
    if row["dtype"] != DATA_DTYPE or row["index_dtype"] != INDEX_DTYPE:
        raise ValueError(f"unsupported dtypes {row['dtype']!r} / {row['index_dtype']!r}")
    digest = matrix_sha256(
        row["n_rows"], row["n_cols"], row["dtype"], row["index_dtype"], row["indptr"], row["indices"], row["data"]
    )
    indptr = blob_array(row["indptr"], INDEX_DTYPE, (row["n_rows"] + 1,))
    indices = blob_array(row["indices"], INDEX_DTYPE, (row["nnz"],))
    data = blob_array(row["data"], DATA_DTYPE, (row["nnz"],))
    mat = sp.csr_matrix((data, indices, indptr), shape=(row["n_rows"], row["n_cols"]))
    mat.check_format(full_check=True)
    return mat, digest


def blob_array(blob: bytes, dtype: str, shape: tuple) -> np.ndarray:
    """A writable copy of a stored BLOB, reshaped; ValueError on a size mismatch."""
    dt = np.dtype(dtype)
    if blob is None or len(blob) != dt.itemsize * int(np.prod(shape)):
        size = None if blob is None else len(blob)
        raise ValueError(f"BLOB of {size} bytes does not hold {dtype} of shape {shape}")
    return np.frombuffer(blob, dtype=dt).reshape(shape).astype(dt.newbyteorder("="), copy=True)


def mass_kg(model: SubstructureModel) -> float:
    """Total mass, kg: the kinetic-energy mass of a unit translation along z (rᵀ M r, consistent M)."""
    r = np.zeros(model.n_dof)
    r[model.z_component :: DOF_PER_NODE] = 1.0
    return float(r @ (model.mass["consistent"] @ r))


def model_matrices(model: SubstructureModel) -> dict:
    return {
        "mass_consistent": model.mass["consistent"],
        "mass_lumped": model.mass["lumped"],
        "stiffness": model.stiffness,
        "damping": model.damping,
    }
