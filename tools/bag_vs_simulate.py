#!/usr/bin/env python3
"""An ``lss run`` directory's bag against ``lss simulate`` of the run's own resolved plan.

Usage::

    .venv/bin/python tools/bag_vs_simulate.py RUN_DIR [--tolerance 1e-9]

Reads every ``/lss/plant/step`` record of ``RUN_DIR/bag`` (the default bag records the plant's whole
step: y, ydot, tip_z of each substructure and the U applied over the step before), simulates
``RUN_DIR/plan.resolved.yaml`` offline (the closed loop, :func:`lss_core.offline.simulate_plan`) and
prints the largest difference of each quantity relative to its offline peak. Exit status 0 when every
step is in the bag and every difference is within the tolerance, 1 otherwise. For plans whose
structure does not grow (every stage at t = 0), as the ``km`` plans.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from mcap_ros2.reader import read_ros2_messages

from lss_core.database import default_database_path, open_database
from lss_core.offline import simulate_plan
from lss_core.plan import load_plan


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
    steps = {}
    for p in sorted((run / "bag").glob("*.mcap")):
        for m in read_ros2_messages(str(p)):
            if m.channel.topic == "/lss/plant/step":
                steps[m.ros_msg.step] = m.ros_msg
    K = off.y.shape[0]
    if sorted(steps) != list(range(K)):
        print(f"the bag holds {len(steps)} plant steps, lss simulate {K}")
        return 1
    worst = {}
    for name, ref in (("y", off.y), ("ydot", off.ydot), ("tip_z", off.tip_z)):
        got = np.array([np.asarray(getattr(steps[k], name)) for k in range(K)])
        worst[name] = np.nanmax(np.abs(got - ref)) / np.nanmax(np.abs(ref))
    ua = np.array([np.asarray(steps[k].u_applied) for k in range(1, K)])
    worst["U"] = np.nanmax(np.abs(ua - off.u[: K - 1])) / np.nanmax(np.abs(off.u))
    print("max |bag - lss simulate| / peak:", {k: float(v) for k, v in worst.items()})
    if any(not v <= args.tolerance for v in worst.values()):
        print(f"NOT equal within {args.tolerance:g} of the peak")
        return 1
    print(f"equal within {args.tolerance:g} of the peak")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
