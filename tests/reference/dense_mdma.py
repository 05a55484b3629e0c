"""Independent dense reference implementation (test oracle) of docs/model.md.

Written from docs/model.md only, without looking at the simulator under test.
Plain numpy/scipy, dense matrices, clarity over speed.

Conventions (docs/model.md sections 2-4):
  * substructure ``truss_bay13``: 14 frames f = 0..13 at x = 1.5 f, 4 corners
    c = 0..3 per frame, local node n = 4 f + c, local DOF 3 n + {0:x,1:y,2:z};
  * MDMA: substructure s (1-based) occupies global DOF 168 (s-1) ... 168 s - 1;
    constraint matrix Phi has 12 n rows: first the boundary u(1,0,c) = 0, then
    for s = 1..n-1 the 12 rows u(s,13,c) - u(s+1,0,c) = 0 (x,y,z per corner);
  * TDMA: merged nodes, global frame g = 13 (s-1) + f (g = 0..13 n), global
    node 4 g + c, root frame g = 0 removed, so TDMA DOF = 3 (4 g + c) - 12.

Public API: truss_bay13, mdma_model, tdma_model, frequencies, simulate
(plus helpers such as simulate_general, expansion_matrix, static_tip_deflection).
"""

from __future__ import annotations

import math
import re

import numpy as np
import scipy.linalg as sla

# --------------------------------------------------------------------------
# Table 1 parameters
# --------------------------------------------------------------------------
E_YOUNG = 70e9  # Pa
RHO = 2700.0  # kg/m^3
AREA = 1e-4  # m^2
BAY = 1.5  # m
N_BAYS = 13
N_FRAMES = N_BAYS + 1  # 14
N_CORNERS = 4
N_NODES = N_FRAMES * N_CORNERS  # 56
NDOF_SUB = 3 * N_NODES  # 168
SUB_LENGTH = N_BAYS * BAY  # 19.5 m
BETA_DAMP = 0.002  # C = beta K
ROOT_FRAME = 0
TIP_FRAME = 13
SENSOR_FRAME = 7

CORNER_YZ = [(-0.75, -0.75), (+0.75, -0.75), (+0.75, +0.75), (-0.75, +0.75)]

# Paper gains (Eq. 24)
KP = 100.0
KD = 5.0
KD_LAST = 50.0
KC = 10.0
KCD = 1.0
W_AMPL = 2.0
W_DURATION = 2.0


# --------------------------------------------------------------------------
# Geometry and rods
# --------------------------------------------------------------------------
def local_node(f, c):
    return N_CORNERS * f + c


def local_coords():
    """(56, 3) local node coordinates of one substructure."""
    X = np.zeros((N_NODES, 3))
    for f in range(N_FRAMES):
        for c in range(N_CORNERS):
            y, z = CORNER_YZ[c]
            X[local_node(f, c)] = (BAY * f, y, z)
    return X


def rod_list():
    """List of (frame_a, corner_a, frame_b, corner_b) for the 174 rods."""
    rods = []
    for f in range(N_FRAMES - 1):  # longerons: 52
        for c in range(4):
            rods.append((f, c, f + 1, c))
    for f in range(N_FRAMES):  # battens: 56
        for c in range(4):
            rods.append((f, c, f, (c + 1) % 4))
    for f in range(N_FRAMES - 1):  # side diagonals: 52
        for c in range(4):
            rods.append((f, c, f + 1, (c + 1) % 4))
    for f in range(N_FRAMES):  # frame diagonals: 14
        rods.append((f, 0, f, 2))
    assert len(rods) == 174
    return rods


def rod_element(xa, xb, lumped=False):
    """6x6 stiffness and mass of a pin-jointed rod (docs/model.md section 2)."""
    d = np.asarray(xb, float) - np.asarray(xa, float)
    L = float(np.linalg.norm(d))
    e = d / L
    ee = np.outer(e, e)
    k = (E_YOUNG * AREA / L) * np.block([[ee, -ee], [-ee, ee]])
    I3 = np.eye(3)
    if lumped:
        m = (RHO * AREA * L / 2.0) * np.eye(6)
    else:
        m = (RHO * AREA * L / 6.0) * np.block([[2 * I3, I3], [I3, 2 * I3]])
    return k, m, L


def truss_bay13():
    """Free substructure matrices.

    Returns dict with K, M_consistent, M_lumped, C (= 0.002 K), coords.
    """
    X = local_coords()
    K = np.zeros((NDOF_SUB, NDOF_SUB))
    Mc = np.zeros((NDOF_SUB, NDOF_SUB))
    Ml = np.zeros((NDOF_SUB, NDOF_SUB))
    for fa, ca, fb, cb in rod_list():
        a, b = local_node(fa, ca), local_node(fb, cb)
        k, mc, _ = rod_element(X[a], X[b], lumped=False)
        _, ml, _ = rod_element(X[a], X[b], lumped=True)
        idx = [3 * a, 3 * a + 1, 3 * a + 2, 3 * b, 3 * b + 1, 3 * b + 2]
        for i in range(6):
            for j in range(6):
                K[idx[i], idx[j]] += k[i, j]
                Mc[idx[i], idx[j]] += mc[i, j]
                Ml[idx[i], idx[j]] += ml[i, j]
    return {"K": K, "M_consistent": Mc, "M_lumped": Ml, "C": BETA_DAMP * K, "coords": X}


def total_mass(M):
    """Sum of M over the x-DOF (rows and columns) = total translational mass."""
    ix = np.arange(0, M.shape[0], 3)
    return float(M[np.ix_(ix, ix)].sum())


# --------------------------------------------------------------------------
# MDMA model
# --------------------------------------------------------------------------
def mdma_dof(s, f, c, comp):
    """Global MDMA DOF of substructure s (1-based), frame f, corner c, comp."""
    return NDOF_SUB * (s - 1) + 3 * local_node(f, c) + comp


def mdma_model(n, mass="consistent"):
    """Block-diagonal M, C, K (168 n) and constraint matrix Phi (12 n x 168 n)."""
    sub = truss_bay13()
    Ms = sub["M_consistent"] if mass == "consistent" else sub["M_lumped"]
    if mass not in ("consistent", "lumped"):
        raise ValueError(mass)
    M = sla.block_diag(*([Ms] * n))
    K = sla.block_diag(*([sub["K"]] * n))
    C = sla.block_diag(*([sub["C"]] * n))
    N = NDOF_SUB * n
    Phi = np.zeros((12 * n, N))
    row = 0
    for c in range(4):  # boundary u(1, frame 0, c) = 0
        for comp in range(3):
            Phi[row, mdma_dof(1, ROOT_FRAME, c, comp)] = 1.0
            row += 1
    for s in range(1, n):  # u(s,13,c) - u(s+1,0,c) = 0
        for c in range(4):
            for comp in range(3):
                Phi[row, mdma_dof(s, TIP_FRAME, c, comp)] = 1.0
                Phi[row, mdma_dof(s + 1, ROOT_FRAME, c, comp)] = -1.0
                row += 1
    assert row == 12 * n
    return {"M": M, "C": C, "K": K, "Phi": Phi, "n": n, "ndof": N}


# --------------------------------------------------------------------------
# TDMA model (merged nodes), assembled independently in global numbering
# --------------------------------------------------------------------------
def tdma_global_node(s, f, c):
    return N_CORNERS * (N_BAYS * (s - 1) + f) + c


def tdma_dof(s, f, c, comp):
    """TDMA DOF index (root frame removed) or -1 for a root-frame DOF."""
    g = 3 * tdma_global_node(s, f, c) + comp
    return g - 12


def tdma_model(n, mass="consistent"):
    """Merged-node model: all 174 n rods in global numbering, root removed."""
    if mass not in ("consistent", "lumped"):
        raise ValueError(mass)
    lumped = mass == "lumped"
    n_gnodes = N_CORNERS * (N_BAYS * n + 1)
    Xg = np.zeros((n_gnodes, 3))
    for s in range(1, n + 1):
        for f in range(N_FRAMES):
            for c in range(4):
                y, z = CORNER_YZ[c]
                Xg[tdma_global_node(s, f, c)] = ((s - 1) * SUB_LENGTH + BAY * f, y, z)
    nfull = 3 * n_gnodes
    Kf = np.zeros((nfull, nfull))
    Mf = np.zeros((nfull, nfull))
    for s in range(1, n + 1):
        for fa, ca, fb, cb in rod_list():
            a = tdma_global_node(s, fa, ca)
            b = tdma_global_node(s, fb, cb)
            k, m, _ = rod_element(Xg[a], Xg[b], lumped=lumped)
            idx = np.r_[3 * a : 3 * a + 3, 3 * b : 3 * b + 3]
            Kf[np.ix_(idx, idx)] += k
            Mf[np.ix_(idx, idx)] += m
    keep = np.arange(12, nfull)  # delete root frame (nodes 0..3)
    K = Kf[np.ix_(keep, keep)]
    M = Mf[np.ix_(keep, keep)]
    return {"M": M, "C": BETA_DAMP * K, "K": K, "n": n, "ndof": nfull - 12}


def expansion_matrix(n):
    """E (168 n x 156 n) with q_mdma = E q_tdma (copies merged-node DOF)."""
    Emat = np.zeros((NDOF_SUB * n, 156 * n))
    for s in range(1, n + 1):
        for f in range(N_FRAMES):
            for c in range(4):
                for comp in range(3):
                    j = tdma_dof(s, f, c, comp)
                    if j >= 0:
                        Emat[mdma_dof(s, f, c, comp), j] = 1.0
    return Emat


# --------------------------------------------------------------------------
# Frequencies
# --------------------------------------------------------------------------
def rod_strain_energy_x2(u_nodes, pairs, coords):
    """2 x strain energy = sum over rods of (E A / L) (e . (u_b - u_a))^2.

    Written as a sum of non-negative element terms, so (unlike q^T K q with the
    assembled K) it has no cancellation against the rigid-body content of a
    low mode; used for the Rayleigh quotient of the eigenvectors.
    """
    a, b = pairs[:, 0], pairs[:, 1]
    d = coords[b] - coords[a]
    L = np.linalg.norm(d, axis=1)
    e = d / L[:, None]
    du = u_nodes[b] - u_nodes[a]
    return float(np.sum((E_YOUNG * AREA / L) * np.sum(e * du, axis=1) ** 2))


def _mdma_pairs_coords(n):
    X = local_coords()
    pairs, coords = [], []
    for s in range(1, n + 1):
        off = N_NODES * (s - 1)
        for fa, ca, fb, cb in rod_list():
            pairs.append((off + local_node(fa, ca), off + local_node(fb, cb)))
        coords.append(X + np.array([(s - 1) * SUB_LENGTH, 0.0, 0.0]))
    return np.array(pairs), np.vstack(coords)


def _tdma_pairs_coords(n):
    n_gnodes = N_CORNERS * (N_BAYS * n + 1)
    coords = np.zeros((n_gnodes, 3))
    pairs = []
    for s in range(1, n + 1):
        for f in range(N_FRAMES):
            for c in range(4):
                y, z = CORNER_YZ[c]
                coords[tdma_global_node(s, f, c)] = ((s - 1) * SUB_LENGTH + BAY * f, y, z)
        for fa, ca, fb, cb in rod_list():
            pairs.append((tdma_global_node(s, fa, ca), tdma_global_node(s, fb, cb)))
    return np.array(pairs), coords


def frequencies(n, count, method="mdma", mass="consistent", refine=True):
    """Lowest `count` natural frequencies (Hz) of the stage-n cantilever.

    MDMA: null-space basis Z of Phi, eigenproblem of (Z^T K Z, Z^T M Z).
    TDMA: eigenproblem of the merged (K, M).  Both with scipy.linalg.eigh.

    The dense eigensolver's absolute eigenvalue error is ~eps*lambda_max,
    i.e. a relative error ~1e-9..1e-8 on the lowest modes of a 4..6-stage
    truss. With refine=True (default) each eigenvalue is replaced by the
    Rayleigh quotient of its eigenvector, with the stiffness term evaluated as
    the element strain-energy sum (no cancellation) and the mass term as
    q^T M q; this is accurate to ~1e-14 relative (second order in the
    eigenvector error). refine=False returns the raw eigh values.
    """
    if method == "mdma":
        mod = mdma_model(n, mass=mass)
        Z = sla.null_space(mod["Phi"])
        Kr = Z.T @ mod["K"] @ Z
        Mr = Z.T @ mod["M"] @ Z
    elif method == "tdma":
        mod = tdma_model(n, mass=mass)
        Kr, Mr = mod["K"], mod["M"]
    else:
        raise ValueError(method)
    Kr = 0.5 * (Kr + Kr.T)
    Mr = 0.5 * (Mr + Mr.T)
    w2, V = sla.eigh(Kr, Mr, subset_by_index=[0, count - 1])
    if refine:
        w2 = np.array(w2, dtype=float)
        for j in range(count):
            if method == "mdma":
                q = Z @ V[:, j]
                pairs, coords = _mdma_pairs_coords(n)
                u_nodes = q.reshape(-1, 3)
            else:
                q = V[:, j]
                pairs, coords = _tdma_pairs_coords(n)
                u_nodes = np.vstack([np.zeros((4, 3)), q.reshape(-1, 3)])
            w2[j] = rod_strain_energy_x2(u_nodes, pairs, coords) / (q @ (mod["M"] @ q))
    return np.sqrt(np.abs(w2)) / (2.0 * math.pi)


# --------------------------------------------------------------------------
# Load / output selection matrices
# --------------------------------------------------------------------------
def _frame_vector(n, s, f, dof_fn, ndof, comp=2):
    """Vector with 1/4 at the z-DOF of the 4 corners of frame f of sub s."""
    v = np.zeros(ndof)
    for c in range(4):
        j = dof_fn(s, f, c, comp)
        if j >= 0:
            v[j] += 0.25
    return v


def selection(n, method):
    """Matrices (ndof x n) whose columns are the 1/4-corner frame vectors.

    Column s-1 of Ssens/Stip: mean z of the sensor/tip frame of sub s as
    Ssens.T @ q; a total frame force P on frame f gives nodal force P * column.
    """
    if method == "mdma":
        ndof, fn = NDOF_SUB * n, mdma_dof
    else:
        ndof, fn = 156 * n, tdma_dof
    Ssens = np.column_stack([_frame_vector(n, s, SENSOR_FRAME, fn, ndof) for s in range(1, n + 1)])
    Stip = np.column_stack([_frame_vector(n, s, TIP_FRAME, fn, ndof) for s in range(1, n + 1)])
    return Ssens, Stip


def consensus_gains(n, kp=KP, kd=KD, kd_last=KD_LAST, kc=KC, kcd=KCD):
    """Matrices G_y, G_v (n x n) with U = G_y y + G_v ydot (Eq. 23, Laplacian)."""
    Gy = np.zeros((n, n))
    Gv = np.zeros((n, n))
    for i in range(n):
        Gy[i, i] += kp
        Gv[i, i] += kd_last if i == n - 1 else kd
        for j in (i - 1, i + 1):
            if 0 <= j < n:
                Gy[i, i] += kc
                Gy[i, j] -= kc
                Gv[i, i] += kcd
                Gv[i, j] -= kcd
    return Gy, Gv


# --------------------------------------------------------------------------
# Generalized-alpha
# --------------------------------------------------------------------------
def chung_hulbert(rho_inf):
    am = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0)
    af = rho_inf / (rho_inf + 1.0)
    gamma = 0.5 - am + af
    beta = (1.0 - am + af) ** 2 / 4.0
    return am, af, gamma, beta


def simulate_general(
    n,
    t_end,
    h=0.01,
    rho_inf=0.9,
    method="mdma",
    tip_load=0.0,
    closed_loop=False,
    w_ampl=W_AMPL,
    w_duration=W_DURATION,
    mass="consistent",
    gains=None,
):
    """Integrate the stage-n structure from rest.

    Open loop: constant `tip_load` (N, total, z) on every substructure's tip
    frame from t = 0. Closed loop: consensus PD (section 6) with W = w_ampl on
    the last substructure's tip frame for k h <= w_duration; zero-order hold:
    F_k = -B U_k + D W(t_k) is the force of step k -> k+1.
    """
    am, af, gamma, beta = chung_hulbert(rho_inf)
    if method == "mdma":
        mod = mdma_model(n, mass=mass)
        Phi = mod["Phi"]
    elif method == "tdma":
        mod = tdma_model(n, mass=mass)
        Phi = None
    else:
        raise ValueError(method)
    M, C, K = mod["M"], mod["C"], mod["K"]
    N = M.shape[0]
    m = 0 if Phi is None else Phi.shape[0]
    Ssens, Stip = selection(n, method)
    Gy, Gv = consensus_gains(n, **(gains or {}))

    steps = round(t_end / h)
    # constant part of the load and the actuator / disturbance distribution
    F_open = Stip @ np.full(n, tip_load) if tip_load else np.zeros(N)
    B = Ssens  # nodal force = -B U
    D = Stip[:, n - 1]  # nodal force = D W

    def force(k, U):
        F = F_open.copy()
        if closed_loop:
            F -= B @ U
            if k * h <= w_duration:
                F += D * w_ampl
        return F

    def control(q, v):
        if not closed_loop:
            return np.zeros(n)
        return Gy @ (Ssens.T @ q) + Gv @ (Ssens.T @ v)

    # --- effective matrix for the unknown a_{k+1} --------------------------
    S = (1.0 - am) * M + (1.0 - af) * gamma * h * C + (1.0 - af) * beta * h * h * K
    # right-hand side top = F - K q0 - Gvv v0 - Gaa a0
    Gvv = C + (1.0 - af) * h * K
    Gaa = am * M + (1.0 - af) * (1.0 - gamma) * h * C + (1.0 - af) * h * h * (0.5 - beta) * K
    Gtop = np.hstack([K, Gvv, Gaa])  # N x 3N
    if m:
        sc = float(np.max(np.abs(np.diag(S))))  # constraint row scale
        A = np.block([[S, sc * Phi.T], [sc * Phi, np.zeros((m, m))]])
        # Phi q1 = 0 -> beta h^2 Phi a1 = -Phi (q0 + h v0 + h^2 (1/2-beta) a0)
        Gcon = (sc / (beta * h * h)) * np.hstack([Phi, h * Phi, h * h * (0.5 - beta) * Phi])  # m x 3N
        G = np.vstack([Gtop, Gcon])
    else:
        A = S
        G = Gtop
    lu = sla.lu_factor(A)

    # --- storage -------------------------------------------------------------
    t = np.arange(steps + 1) * h
    y = np.zeros((steps + 1, n))
    yd = np.zeros((steps + 1, n))
    tip = np.zeros((steps + 1, n))
    uu = np.zeros((steps + 1, n))
    res = np.zeros(steps + 1)

    q = np.zeros(N)
    v = np.zeros(N)

    # consistent initial acceleration at t = 0
    U = control(q, v)
    F = force(0, U)
    if m:
        A0 = np.block([[M, Phi.T], [Phi, np.zeros((m, m))]])
        sol = np.linalg.solve(A0, np.r_[F - C @ v - K @ q, np.zeros(m)])
        a = sol[:N]
    else:
        a = np.linalg.solve(M, F - C @ v - K @ q)

    def record(k, q, v, U):
        y[k] = Ssens.T @ q
        yd[k] = Ssens.T @ v
        tip[k] = Stip.T @ q
        uu[k] = U
        res[k] = np.linalg.norm(Phi @ q) if m else 0.0

    record(0, q, v, U)
    x = np.concatenate([q, v, a])
    c_q2 = h * h * (0.5 - beta)
    c_v = h * (1.0 - gamma)
    for k in range(steps):
        rhs = -(G @ x)
        rhs[:N] += F
        sol = sla.lu_solve(lu, rhs)
        a1 = sol[:N]
        q1 = q + h * v + c_q2 * a + beta * h * h * a1
        v1 = v + c_v * a + gamma * h * a1
        q, v, a = q1, v1, a1
        x = np.concatenate([q, v, a])
        U = control(q, v)
        F = force(k + 1, U)
        record(k + 1, q, v, U)
    return {
        "t": t,
        "tip_z": tip,
        "y": y,
        "ydot": yd,
        "u": uu,
        "constraint_residual": res,
        "q_final": q,
        "v_final": v,
        "n": n,
        "h": h,
        "rho_inf": rho_inf,
        "method": method,
    }


CASES = {
    "v6": dict(n=6, tip_load=0.5, closed_loop=False, t_end=30.0),
    "v18": dict(n=18, tip_load=0.05, closed_loop=False, t_end=30.0),
    "c5": dict(n=5, tip_load=0.0, closed_loop=True, t_end=30.0),
    "c10": dict(n=10, tip_load=0.0, closed_loop=True, t_end=40.0),
}


def simulate(case, h=0.01, rho_inf=0.9, t_end=None, method="mdma", **kw):
    """Reference case of docs/model.md section 7 ('v6', 'v18', 'c5', 'c10').

    Also accepts 'vN' (open loop, 0.5 N per tip frame) and 'cN' (closed loop).
    Returns dict with t (steps+1), tip_z, y, ydot, u (steps+1 x n),
    constraint_residual (steps+1).
    """
    if case in CASES:
        spec = dict(CASES[case])
    else:
        mt = re.fullmatch(r"([vc])(\d+)", case)
        if not mt:
            raise ValueError(case)
        spec = dict(
            n=int(mt.group(2)), tip_load=0.5 if mt.group(1) == "v" else 0.0, closed_loop=mt.group(1) == "c", t_end=30.0
        )
    if t_end is not None:
        spec["t_end"] = t_end
    spec.update(kw)
    n = spec.pop("n")
    te = spec.pop("t_end")
    return simulate_general(n, te, h=h, rho_inf=rho_inf, method=method, **spec)


def static_tip_deflection(n, tip_load):
    """Static mean tip z of each substructure under tip_load on every tip frame."""
    mod = tdma_model(n)
    _Ssens, Stip = selection(n, "tdma")
    F = Stip @ np.full(n, tip_load)
    q = np.linalg.solve(mod["K"], F)
    return Stip.T @ q
