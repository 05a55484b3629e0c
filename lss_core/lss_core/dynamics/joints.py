"""The joint between consecutive substructures as one linear map J.

docs/model.md sections 3 and 8. Every joint says that the new substructure's
root-frame DOF are a linear function of the previous substructure's
tip-frame DOF::

    q_root(new) = J q_tip(prev),     i.e. the rows  J q_tip - q_root = 0

with one row per root DOF (in the order of ``frame_dofs("root")``), so each
row's last term is its root DOF. The joints:

* truss -> truss (Eq. 2): J = I, corner by corner;
* plate -> plate (Eq. 1): per node pair (same y) a rigid massless link of
  length l_c along x: w_k = w_j - l_c θy_j, θx_k = θx_j, θy_k = θy_j;
* truss -> plate (beyond the paper): each root-edge node's (w, θx, θy) is
  the rigid motion of the truss's tip frame, its z translation and two
  small rotations fitted by least squares to the frame's nodes (the fit of
  :mod:`lss_core.dynamics.rigid_attach`): w_k = t_z + θx (y_k - y_c) -
  θy (x_k - x_c), θx_k = θx, θy_k = θy.

A plate followed by a truss has no joint (refused). Which function joins
which two kinds is the joint-rule table of :mod:`lss_core.elements`.
"""

from __future__ import annotations

import numpy as np

from lss_core.dynamics.rigid_attach import rigid_fit_matrix
from lss_core.elements.registry import joint_rule, no_joint_reason

#: Relative tolerance (of the largest coordinate, at least 1 m) on joint geometry.
GEOMETRY_TOL = 1e-9


def joint_matrix(prev_model, prev_xyz, new_model, new_xyz) -> np.ndarray:
    """J of the joint from ``prev_model``'s tip to ``new_model``'s root.

    The joint is the rule of :func:`lss_core.elements.registry.joint_rule` for the
    two kinds (the functions below).

    Parameters
    ----------
    prev_model, new_model : SubstructureModel
    prev_xyz, new_xyz : ndarray (n_nodes, 3)
        The two substructures' undeformed node positions in the global frame, m.

    Returns
    -------
    ndarray, shape (3 n_root, 3 n_tip)
        Raises ValueError for frames that do not meet or an unsupported pair.
    """
    rule = joint_rule_of(prev_model, new_model)
    tip = np.asarray(prev_xyz)[list(prev_model.frames["tip"])]
    root = np.asarray(new_xyz)[list(new_model.frames["root"])]
    scale = max(1.0, float(np.abs(tip).max()), float(np.abs(root).max()))
    return rule.matrix(prev_model, tip, new_model, root, scale)


def joint_rule_of(prev_model, new_model):
    """The registered JointRule for the two models' kinds; ValueError if a new one cannot follow a prev one."""
    rule = joint_rule(prev_model.kind, new_model.kind)
    if rule is None:
        raise ValueError(
            f"no joint from a {prev_model.kind} ({prev_model.type_name!r}) to a {new_model.kind} "
            f"({new_model.type_name!r}): {no_joint_reason(prev_model.kind, new_model.kind)}"
        )
    return rule


def merged_joint(prev_model, tip, new_model, root, scale) -> np.ndarray:
    """Truss -> truss (Eq. 2): J = I, corner by corner; ``tip``, ``root`` (n, 3) global positions, m."""
    if root.shape != tip.shape:
        raise ValueError(
            f"cannot connect {new_model.type_name!r} (root frame of {len(root)} nodes) "
            f"to {prev_model.type_name!r} (tip frame of {len(tip)} nodes)"
        )
    return np.eye(3 * len(root))


def panel_link_joint(prev_model, tip, new_model, root, scale) -> np.ndarray:
    """Plate -> plate (Eq. 1): a rigid link of length l_c along x per node pair of the same y."""
    if root.shape != tip.shape or np.abs(root[:, 1:] - tip[:, 1:]).max() > GEOMETRY_TOL * scale:
        raise ValueError(
            f"cannot connect {new_model.type_name!r} to {prev_model.type_name!r}: the root edge's nodes "
            "must face the tip edge's nodes one by one (same y and z)"
        )
    gap = root[:, 0] - tip[:, 0]
    j = np.zeros((len(root), 3, len(tip), 3))
    n = np.arange(len(root))
    j[n, 0, n, 0] = 1.0
    j[n, 0, n, 2] = -gap  # w_k = w_j + l_c ∂w/∂x|_j = w_j - l_c θy_j
    j[n, 1, n, 1] = 1.0
    j[n, 2, n, 2] = 1.0
    return j.reshape(3 * len(root), 3 * len(tip))


def rigid_fit_joint(prev_model, tip, new_model, root, scale) -> np.ndarray:
    """Truss -> plate: each root-edge node's (w, θx, θy) from the rigid motion fitted to the truss's tip frame."""
    centre, fit = rigid_fit_matrix(tip)  # [t; θ] = fit @ u_tip, (6, 3 n_tip)
    r = root - centre
    j = np.zeros((len(root), 3, fit.shape[1]))
    j[:, 0] = fit[2] + r[:, 1:2] * fit[3] - r[:, 0:1] * fit[4]  # u_z = t_z + θx r_y - θy r_x
    j[:, 1] = fit[3]
    j[:, 2] = fit[4]
    return j.reshape(3 * len(root), fit.shape[1])


def joint_rows(j: np.ndarray, tip_dofs: np.ndarray, root_dofs: np.ndarray, tol: float = 0.0):
    """The constraint rows ``J q_tip - q_root = 0`` as ``(dofs, coeffs)``, each (n_root_dofs, n_terms).

    Row r holds the nonzero entries of J's row r (tip DOF, ascending), padded
    with zero-coefficient repeats of its first tip term, and ends on root DOF r
    with coefficient -1 (the slave of the null-space basis).
    """
    nz = np.abs(j) > tol
    width = int(nz.sum(axis=1).max()) + 1
    n = j.shape[0]
    dofs = np.empty((n, width), dtype=np.int64)
    coeffs = np.zeros((n, width))
    for r in range(n):
        cols = np.flatnonzero(nz[r])
        dofs[r, : cols.size] = tip_dofs[cols]
        dofs[r, cols.size : -1] = tip_dofs[cols[0]]
        coeffs[r, : cols.size] = j[r, cols]
    dofs[:, -1] = root_dofs
    coeffs[:, -1] = -1.0
    return dofs, coeffs
