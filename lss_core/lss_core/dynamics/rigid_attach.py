"""Initial state of a substructure attached during a run (docs/model.md section 5).

The new substructure is attached in its undeformed shape, moved rigidly
with the interface frame it attaches to: a translation t and a small
rotation θ are fitted (least squares) to the interface nodes' displacements,
``u(X) ≈ t + θ × (X - X_c)``, and likewise to their velocities. Its root
nodes then take the interface nodes' displacements and velocities exactly,
so Φ q = 0 and Φ q̇ = 0 hold at the moment of attachment.
"""

from __future__ import annotations

import numpy as np


def _skew(r: np.ndarray) -> np.ndarray:
    """Matrices [r]x with [r]x θ = r × θ, shape (n, 3, 3) for r (n, 3)."""
    z = np.zeros(r.shape[0])
    return np.stack(
        [
            np.stack([z, -r[:, 2], r[:, 1]], axis=1),
            np.stack([r[:, 2], z, -r[:, 0]], axis=1),
            np.stack([-r[:, 1], r[:, 0], z], axis=1),
        ],
        axis=1,
    )


def fit_rigid_motion(xyz: np.ndarray, u: np.ndarray):
    """Least-squares translation and small rotation of points.

    Parameters
    ----------
    xyz : ndarray, shape (n, 3)
        Undeformed point positions, m (n >= 3, not collinear).
    u : ndarray, shape (n, 3) or (3 n,)
        Their displacements (m) or velocities (m/s).

    Returns
    -------
    centre : ndarray (3,), t : ndarray (3,), theta : ndarray (3,)
        ``u_i ≈ t + θ × (xyz_i - centre)``.
    """
    xyz = np.asarray(xyz, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64).reshape(-1, 3)
    centre = xyz.mean(axis=0)
    r = xyz - centre
    # θ × r = -r × θ = -[r]x θ
    a = np.concatenate([np.tile(np.eye(3), (r.shape[0], 1, 1)), -_skew(r)], axis=2).reshape(-1, 6)
    sol, *_ = np.linalg.lstsq(a, u.reshape(-1), rcond=None)
    return centre, sol[:3], sol[3:]


def rigid_fit_matrix(xyz: np.ndarray):
    """The least-squares fit of :func:`fit_rigid_motion` as a matrix.

    Returns ``(centre (3,), P (6, 3 n))`` with ``[t; θ] = P u`` for the
    displacements ``u`` (3 n,) of the points ``xyz`` (n, 3), node-major
    (x, y, z per point). Used by the truss-to-plate joint (docs/model.md section 8).
    """
    xyz = np.asarray(xyz, dtype=np.float64)
    centre = xyz.mean(axis=0)
    r = xyz - centre
    a = np.concatenate([np.tile(np.eye(3), (r.shape[0], 1, 1)), -_skew(r)], axis=2).reshape(-1, 6)
    return centre, np.linalg.pinv(a)


def rigid_field(xyz: np.ndarray, centre, t, theta) -> np.ndarray:
    """``t + θ × (xyz - centre)`` for points xyz (n, 3); returns (n, 3)."""
    return np.asarray(t)[None, :] + np.cross(np.asarray(theta)[None, :], np.asarray(xyz) - np.asarray(centre)[None, :])


def rigid_attachment_state(interface_xyz, interface_q, interface_v, new_xyz, new_root_nodes):
    """Displacements and velocities of a newly attached substructure.

    Parameters
    ----------
    interface_xyz : (n_i, 3) undeformed global positions of the interface nodes, m.
    interface_q, interface_v : (n_i, 3) their displacements (m) and velocities (m/s).
    new_xyz : (n_nodes, 3) undeformed global positions of the new substructure's nodes, m.
    new_root_nodes : sequence of n_i local node indices of the new root frame,
        matched to the interface nodes in order.

    Returns
    -------
    q, v : ndarray, shape (n_nodes, 3)
    """
    interface_q = np.asarray(interface_q, dtype=np.float64).reshape(-1, 3)
    interface_v = np.asarray(interface_v, dtype=np.float64).reshape(-1, 3)
    c, t, th = fit_rigid_motion(interface_xyz, interface_q)
    q = rigid_field(new_xyz, c, t, th)
    c, t, th = fit_rigid_motion(interface_xyz, interface_v)
    v = rigid_field(new_xyz, c, t, th)
    root = list(new_root_nodes)
    q[root] = interface_q
    v[root] = interface_v
    return q, v


def plate_attachment_state(new_xyz, root_nodes, root_q, root_v):
    """Displacements and velocities of a newly attached plate (docs/model.md section 8).

    The plate's root-edge DOF ``root_q``, ``root_v`` (n_root, 3), as (w, θx, θy)
    per node, come from its joint (J times the previous tip); the plate's
    rigid motion (w translation and the two rotations) is fitted to them by
    least squares and applied to every node, and the root nodes then take
    their values exactly. Returns ``q, v`` of shape (n_nodes, 3).
    """
    from lss_core.dynamics.plate import plate_rigid_modes

    xyz = np.asarray(new_xyz, dtype=np.float64)
    modes = plate_rigid_modes(xyz - xyz[list(root_nodes)].mean(axis=0)).reshape(xyz.shape[0], 3, 3)
    basis = modes[list(root_nodes)].reshape(-1, 3)
    out = []
    for values in (root_q, root_v):
        values = np.asarray(values, dtype=np.float64).reshape(-1, 3)
        coef, *_ = np.linalg.lstsq(basis, values.reshape(-1), rcond=None)
        field = modes @ coef
        field[list(root_nodes)] = values
        out.append(field)
    return out[0], out[1]
