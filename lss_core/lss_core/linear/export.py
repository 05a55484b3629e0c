"""A stage's state-space model written for other tools: ``.npz``, MATLAB ``.mat``, python-control.

Both files hold A, B, C, D, E (sparse matrices as sparse in ``.mat``, dense in
``.npz`` unless ``mass`` is present, then as CSR parts), the descriptor matrix
``M`` when the model is in descriptor form, and the signal names:
``state_names``, ``input_names`` (U_i), ``output_names`` (y_i then ydot_i),
``disturbance_names`` (w_j) with ``disturbance_descriptions``. In MATLAB,
``ss(A, [B E], C, [D zeros(size(C,1), size(E,2))])`` (or ``dss(A, B, C, D, M)``
for the descriptor form) is the model.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import scipy.io
import scipy.sparse as sp

from lss_core.linear.state_space import StateSpaceModel

FORMATS = (".npz", ".mat")
MATRICES = ("a", "b", "c", "d", "e")


def model_metadata(model: StateSpaceModel) -> dict:
    """What a file records about the model besides its matrices."""
    return {
        "plan": model.plan,
        "stage": model.stage,
        "loop": model.loop,
        "coordinates": model.coordinates,
        "form": "descriptor" if model.mass is not None else "standard",
        "frequencies_hz": [float(f) for f in model.frequencies_hz],
        "disturbance_descriptions": list(model.disturbance_descriptions),
    }


NAME_FIELDS = ("state_names", "input_names", "output_names", "disturbance_names", "disturbance_descriptions")


def _names(model: StateSpaceModel) -> dict:
    return {k: list(getattr(model, k)) for k in NAME_FIELDS}


def save_model(model: StateSpaceModel, path) -> Path:
    """Write ``model`` to ``path`` (``.npz`` or ``.mat``, chosen by the suffix); returns the path."""
    path = Path(path)
    if path.suffix not in FORMATS:
        raise ValueError(f"{path}: the model file must end in {' or '.join(FORMATS)}")
    matrices = {k.upper(): getattr(model, k) for k in MATRICES}
    if model.mass is not None:
        matrices["M"] = model.mass
    meta = model_metadata(model)
    if model.gain is not None:
        matrices["G"] = model.gain
    if path.suffix == ".mat":
        content = {k: (sp.csc_matrix(v) if sp.issparse(v) else np.asarray(v, dtype=float)) for k, v in matrices.items()}
        for k, v in _names(model).items():
            content[k] = np.array(v, dtype=object).reshape(-1, 1)  # a cell array of char in MATLAB
        content["metadata"] = json.dumps(meta)
        scipy.io.savemat(path, content, do_compression=True, oned_as="column")
        return path
    content = {}
    for k, v in matrices.items():
        if sp.issparse(v):
            v = sp.csr_matrix(v)
            content[f"{k}_data"], content[f"{k}_indices"], content[f"{k}_indptr"] = v.data, v.indices, v.indptr
            content[f"{k}_shape"] = np.array(v.shape)
        else:
            content[k] = np.asarray(v, dtype=float)
    for k, v in _names(model).items():
        content[k] = np.array(v, dtype=str)
    content["metadata"] = np.array(json.dumps(meta, sort_keys=True))
    np.savez_compressed(path, **content)
    return path


def load_npz_matrix(data, name: str):
    """Matrix ``name`` of a file written by :func:`save_model` (``.npz``): dense or CSR."""
    if name in data:
        return data[name]
    return sp.csr_matrix(
        (data[f"{name}_data"], data[f"{name}_indices"], data[f"{name}_indptr"]), shape=data[f"{name}_shape"]
    )


def to_control(model: StateSpaceModel, disturbances: bool = True):
    """A ``control.StateSpace`` with named signals (python-control, the optional extra ``control``).

    Inputs are U_1..U_N then, with ``disturbances``, w_1..; outputs y_i then ydot_i. The model
    is converted to dense standard form.
    """
    try:
        import control
    except ImportError:
        raise ImportError(
            "python-control is not installed: pip install control (or the lss_core extra [control])"
        ) from None
    dense = model.dense()
    b, d = np.asarray(dense.b), np.asarray(dense.d)
    inputs = list(model.input_names)
    if disturbances and dense.e.shape[1]:
        b = np.hstack([b, np.asarray(dense.e)])
        d = np.hstack([d, np.zeros((d.shape[0], dense.e.shape[1]))])
        inputs += list(model.disturbance_names)
    return control.ss(
        np.asarray(dense.a),
        b,
        np.asarray(dense.c),
        d,
        inputs=inputs,
        outputs=list(model.output_names),
        states=list(model.state_names),
        name=f"{model.plan or 'stage'}_stage{model.stage}_{model.loop}",
    )
