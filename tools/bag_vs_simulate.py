#!/usr/bin/env python3
"""An ``lss run`` directory's bag against ``lss simulate`` of the run's own resolved plan.

Usage::

    .venv/bin/python tools/bag_vs_simulate.py RUN_DIR [--tolerance 1e-9]

Reads every ``/lss/plant/step`` record of ``RUN_DIR/bag`` (the default bag records the plant's whole
step: y, ydot, tip_z of each substructure and the U applied over the step before), simulates
``RUN_DIR/plan.resolved.yaml`` offline (the closed loop, :func:`lss_core.offline.simulate_plan`) and
prints the largest difference of each quantity relative to its offline peak. Only the steps with the
run's MAC are taken (``RUN_DIR/run.key`` and ``run.id``, as ``lss plot`` verifies them): a bag of a run
under attack also records the forged steps. Exit status 0 when every
step is in the bag, holds the substructures the offline run has at that step, and every difference is
within the tolerance; 1 otherwise. A structure that grows during the run is compared step by step on
the substructures present (the offline arrays hold NaN for those not yet attached).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

from lss_core.database import default_database_path, open_database
from lss_core.offline import simulate_plan
from lss_core.plan import load_plan
from lss_plots.sources import run_check
from lss_ros import wire


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="an lss run --out directory with bag/ and plan.resolved.yaml")
    parser.add_argument("--tolerance", type=float, default=1e-9, help="largest difference / offline peak")
    args = parser.parse_args()
    run = args.run
    db = open_database(default_database_path())
    t = time.time()
    off = simulate_plan(load_plan(str(run / "plan.resolved.yaml"), sequences=db.sequence), db.load_model)
    print("lss simulate", round(time.time() - t, 1), "s; steps x substructures", off.y.shape)
    check = run_check(run)
    steps = {}
    for p in sorted((run / "bag").glob("*.mcap")):
        with open(p, "rb") as f:
            for _, channel, message in make_reader(f).iter_messages(topics=["/lss/plant/step"]):
                step = check.take(channel.topic, message.data, wire.decode_plant_step)
                if step is not None:
                    steps[step.step] = step
    print(check)
    K = off.y.shape[0]
    if sorted(steps) != list(range(K)):
        print(f"the bag holds {len(steps)} plant steps, lss simulate {K}")
        return 1
    worst = {}

    def padded(rows, width):
        """Rows of differing length (a growing structure) as (len(rows), width), NaN where a row ends."""
        out = np.full((len(rows), width), np.nan)
        for k, row in enumerate(rows):
            out[k, : len(row)] = row
        return out

    for name, ref in (("y", off.y), ("ydot", off.ydot), ("tip_z", off.tip_z)):
        got = padded([np.asarray(getattr(steps[k], name)) for k in range(K)], ref.shape[1])
        if not np.array_equal(np.isnan(got), np.isnan(ref)):
            bad = int(np.argmax(np.any(np.isnan(got) != np.isnan(ref), axis=1)))
            print(f"{name}: step {bad} holds other substructures than lss simulate's")
            return 1
        worst[name] = np.nanmax(np.abs(got - ref)) / np.nanmax(np.abs(ref))
    ua = padded([np.asarray(steps[k].u_applied) for k in range(1, K)], off.u.shape[1])
    ref_u = off.u[: K - 1]
    shared = ~np.isnan(ua) & ~np.isnan(ref_u)
    if not shared.any() or np.any(np.isnan(ua) & ~np.isnan(ref_u) & (ref_u != 0)):
        print("U: the bag lacks applied forces lss simulate has")
        return 1
    worst["U"] = np.max(np.abs(ua[shared] - ref_u[shared])) / np.nanmax(np.abs(off.u))
    print("max |bag - lss simulate| / peak:", {k: float(v) for k, v in worst.items()})
    if any(not v <= args.tolerance for v in worst.values()):
        print(f"NOT equal within {args.tolerance:g} of the peak")
        return 1
    print(f"equal within {args.tolerance:g} of the peak")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
