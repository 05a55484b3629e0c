"""OpenSeesPy beside MDMA in ``lss bench``: the same merged truss, its generalized-α, the same loads.

OpenSeesPy is a benchmark-only dependency (requirements-bench.txt): :func:`opensees_available` says
whether it imports, and the rows say "not installed" without it.
"""

from __future__ import annotations

import subprocess
import sys


def opensees_available() -> str | None:
    """None when openseespy imports, else why not (one line)."""
    try:
        code = "import openseespy.opensees as o; print(o.version())"
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"not installed ({exc})"
    if out.returncode != 0:
        last = (out.stderr.strip().splitlines() or ["import failed"])[-1]
        return f"not installed ({last}); pip install -r requirements-bench.txt"
    return None


class OpenSeesTruss:
    """The merged-node truss of :func:`lss_core.dynamics.tdma.build_tdma` in OpenSeesPy.

    Same nodes, rods (interface rods twice, as in TDMA), consistent mass
    (``-cMass 1``), C = β K (``rayleigh`` with ``-doRayleigh 1``), root frame
    fixed, the same frame loads held constant. Generalized-α with OpenSees'
    convention alphaM = (2 - ρ∞)/(1 + ρ∞), alphaF = 1/(1 + ρ∞), the Linear
    algorithm factored once, BandSPD on an RCM numbering.
    """

    def __init__(self, models, forces, h: float, rho_inf: float) -> None:
        import numpy as np
        import openseespy.opensees as ops

        from lss_core.dynamics.tdma import build_tdma

        self.ops = ops
        self.h = h
        tm = build_tdma(models)
        ops.wipe()
        ops.model("basic", "-ndm", 3, "-ndf", 3)
        for i, xyz in enumerate(tm.node_xyz):
            ops.node(i + 1, *map(float, xyz))
        for node in tm.node_map[0][list(models[0].frames["root"])]:
            ops.fix(int(node) + 1, 1, 1, 1)
        tag = 0
        mats = {}
        for model, local in zip(models, tm.node_map):
            p = model.parameters
            if p["youngs_modulus"] not in mats:
                mats[p["youngs_modulus"]] = len(mats) + 1
                ops.uniaxialMaterial("Elastic", mats[p["youngs_modulus"]], p["youngs_modulus"])
            rho_l = p["density"] * p["area"]  # mass per unit length, kg/m
            for a, b in local[np.asarray(model.rods)]:
                tag += 1
                ops.element(
                    "Truss",
                    tag,
                    int(a) + 1,
                    int(b) + 1,
                    p["area"],
                    mats[p["youngs_modulus"]],
                    "-rho",
                    rho_l,
                    "-cMass",
                    1,
                    "-doRayleigh",
                    1,
                )
        ops.rayleigh(0.0, models[0].parameters["damping_beta"], 0.0, 0.0)
        ops.timeSeries("Constant", 1)
        ops.pattern("Plain", 1, 1)
        for s, (model, local) in enumerate(zip(models, tm.node_map)):
            for col, frame in enumerate(("actuator", "tip")):
                nodes = local[list(model.frames[frame])]
                for node in nodes:
                    ops.load(int(node) + 1, 0.0, 0.0, float(forces[s, col]) / len(nodes))
        self.tip_nodes = [local[list(m.frames["tip"])] + 1 for m, local in zip(models, tm.node_map)]
        ops.constraints("Plain")
        ops.numberer("RCM")
        ops.system("BandSPD")
        ops.algorithm("Linear", "-factorOnce")
        ops.integrator("GeneralizedAlpha", (2.0 - rho_inf) / (1.0 + rho_inf), 1.0 / (1.0 + rho_inf))
        ops.analysis("Transient")

    def step(self, _forces=None, steps: int = 1) -> None:
        """``steps`` steps in one ``analyze`` call (no Python loop on the OpenSees side)."""
        if self.ops.analyze(steps, self.h) != 0:
            raise RuntimeError("OpenSees analyze failed")

    def tip_z(self):
        import numpy as np

        return np.array([np.mean([self.ops.nodeDisp(int(n), 3) for n in nodes]) for nodes in self.tip_nodes])


def opensees_agreement(n: int, h: float, rho_inf: float, steps: int = 100) -> float:
    """max |tip z (OpenSees) - tip z (MDMA)| / peak over ``steps`` steps, both from a = 0.

    OpenSees starts from zero acceleration; the MDMA run here does too (no
    consistent initialisation), so both integrate the same discrete scheme.
    """
    import numpy as np

    from lss_cli.bench_core import _forces, _model
    from lss_core.dynamics.assembly import build_structure
    from lss_core.dynamics.mdma_integrator import MDMAIntegrator

    model = _model()
    f = _forces(n)
    ost = OpenSeesTruss([model] * n, f, h, rho_inf)
    mdma = MDMAIntegrator(build_structure([model] * n), h, rho_inf)
    tip = mdma.frame_z_dofs("tip")
    err = peak = 0.0
    for _ in range(steps):
        ost.step()
        mdma.step(f)
        z = mdma.q[tip].mean(axis=1)
        peak = max(peak, float(np.abs(z).max()))
        err = max(err, float(np.abs(ost.tip_z() - z).max()))
    return err / peak
