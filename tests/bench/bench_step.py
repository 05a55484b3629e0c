"""Time per generalized-α step, side by side in one run (``make bench``).

Compares the block MDMA integrator (the one runs use) with the same scheme
on a direct sparse factorisation of the MDMA saddle-point matrix and on the
TDMA merged model, at N = 6 and 18 substructures, h = 0.01 s, one BLAS
thread. Prints microseconds per step, the ratios, and the ratio to the goal
of 0.1 ms per step at N = 18.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import time

import numpy as np
import scipy.sparse as sp

from lss_core.dynamics.assembly import build_structure
from lss_core.dynamics.mdma_integrator import MDMAIntegrator
from lss_core.dynamics.sparse_integrator import SparseIntegrator
from lss_core.dynamics.tdma import TDMAIntegrator
from lss_core.dynamics.truss import build_truss_model, truss_bay13_spec

GOAL_US_N18 = 100.0


def _time_steps(integ, forces, steps: int, repeats: int) -> float:
    integ.initialize(forces)
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(steps):
            integ.step(forces)
        best = min(best, (time.perf_counter() - t0) / steps)
    return best * 1e6


def integrators(model, n, h=0.01, rho_inf=0.9):
    st = build_structure([model] * n)
    b = sp.hstack([st.frame_force_matrix("actuator"), st.frame_force_matrix("tip")]).tocsr()
    order = np.arange(2 * n).reshape(2, n).T.ravel()
    yield "mdma block (used)", MDMAIntegrator(st, h, rho_inf)
    yield (
        "mdma sparse LU",
        SparseIntegrator(
            st.mass_matrix(),
            st.damping_matrix(),
            st.stiffness_matrix(),
            b[:, order],
            st.constraint_matrix(),
            h,
            rho_inf,
        ),
    )
    yield "tdma sparse LU", TDMAIntegrator([model] * n, h, rho_inf)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    model = build_truss_model("truss_bay13", truss_bay13_spec())
    print(f"generalized-alpha step time, h = 0.01 s, best of {args.repeats} x {args.steps} steps, 1 BLAS thread")
    print(f"{'N':>3}  {'integrator':<20} {'us/step':>9}  {'vs mdma block':>13}")
    block_n18 = None
    for n in (6, 18):
        forces = np.zeros((n, 2))
        forces[:, 1] = 0.05
        forces[:, 0] = -0.01
        base = None
        for name, integ in integrators(model, n):
            us = _time_steps(integ, forces, args.steps, args.repeats)
            base = base or us
            if n == 18 and base == us:
                block_n18 = us
            print(f"{n:>3}  {name:<20} {us:9.1f}  {us / base:13.2f}x")
    print(f"goal at N = 18: {GOAL_US_N18:.0f} us/step; mdma block is {block_n18 / GOAL_US_N18:.2f} x the goal")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
