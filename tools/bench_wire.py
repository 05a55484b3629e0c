#!/usr/bin/env python3
"""Per-call times of the lockstep wire format and its MACs, this tree against a git revision, in one run.

Usage::

    .venv/bin/python tools/bench_wire.py [--against REV] [--number 30000] [--repeat 5] [--only WORD]

Times each call (``lss_ros.wire``'s decoders and encoders, ``lss_ros.message_auth``'s
``signed`` and ``wire_authentic``, and ``authentic`` of an assembly state object) as the
best of ``--repeat`` rounds of ``--number`` calls (fewer for the assembly state: the
``calls`` column), in µs per call. With ``--against REV`` the same calls run on that revision's
``wire.py``, ``message_auth.py`` and ``auth.py`` too (read with ``git show``, loaded
beside this tree's under other module names), the two alternating round by round so
that a drift of the machine's speed reaches both; the table then has both columns and
their ratio (new / old). Every decoder reads what Fast DDS delivers between processes:
the payload zero-padded to a multiple of 4 bytes (a 77-byte command arrives as 80).
The plant step's arrays are tuples of floats, as the plant and the decoders make them.

Nothing here starts ROS: no DDS traffic, one core.
"""

from __future__ import annotations

import argparse
import importlib
import math
import subprocess
import sys
import timeit
import types
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: module name -> path in the repository, in import order (a module imports only those before it).
MODULES = {
    "lss_core.auth": "lss_core/lss_core/auth.py",
    "lss_ros.message_layouts": "lss_ros/lss_ros/message_layouts.py",
    "lss_ros.wire": "lss_ros/lss_ros/wire.py",
    "lss_ros.message_auth": "lss_ros/lss_ros/message_auth.py",
}
KEY = bytes(range(32))


def _git_show(rev: str, path: str) -> str | None:
    out = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:{path}"], capture_output=True, text=True)
    return out.stdout if out.returncode == 0 else None


def load_revision(rev: str) -> dict[str, types.ModuleType]:
    """The modules of :data:`MODULES` as they are at ``rev`` (a module missing there is left out).

    Each is executed as a fresh module under its own name while the others of ``rev`` stand in
    for this tree's in ``sys.modules`` and as package attributes (``from lss_ros import wire``
    reads the attribute first); this tree's modules are put back afterwards.
    """
    packages = {name.rpartition(".")[0] for name in MODULES}
    for package in packages:
        importlib.import_module(package)
    saved = {name: sys.modules.get(name) for name in MODULES}
    saved_attrs = {
        name: getattr(sys.modules[name.rpartition(".")[0]], name.rpartition(".")[2], None) for name in MODULES
    }
    loaded = {}
    try:
        for name, path in MODULES.items():
            source = _git_show(rev, path)
            if source is None:
                continue
            module = types.ModuleType(name)
            module.__file__ = f"{rev}:{path}"
            parent, _, attr = name.rpartition(".")
            sys.modules[name] = module
            setattr(sys.modules[parent], attr, module)
            exec(compile(source, module.__file__, "exec"), module.__dict__)
            loaded[name] = module
    finally:
        for name, module in saved.items():
            parent, _, attr = name.rpartition(".")
            if module is None:
                sys.modules.pop(name, None)
            else:
                sys.modules[name] = module
            if saved_attrs[name] is None:
                if hasattr(sys.modules[parent], attr):
                    delattr(sys.modules[parent], attr)
            else:
                setattr(sys.modules[parent], attr, saved_attrs[name])
    return loaded


def this_tree() -> dict[str, types.ModuleType]:
    out = {}
    for name in MODULES:
        try:
            out[name] = importlib.import_module(name)
        except ModuleNotFoundError:
            pass
    return out


def _padded(data: bytes) -> bytes:
    """What another process receives from Fast DDS: the payload zero-padded to a multiple of 4 bytes."""
    return data + bytes(-len(data) % 4)


def cases(mods: dict[str, types.ModuleType]) -> dict[str, tuple]:
    """name -> (function, args[, slowness]) of every timed call, built with ``mods``' own encoders and
    signer; a call with a slowness s runs ``--number`` / s times a round (an assembly state's MAC at
    N = 1000 takes milliseconds)."""
    wire, auth, ma = mods["lss_ros.wire"], mods["lss_core.auth"], mods["lss_ros.message_auth"]
    signer = auth.Signer(auth.RunKey(KEY))
    mac = bytes(16)
    meas = wire.Measurement(12_000_000_345, 18, 7, 4_000, 1.5e-3, -2.0e-4, 3.25e-3, 1e-5, mac)
    cmd = wire.Command(7_500_000_000, 3, 4_000, -1.25e-3, "pd_consensus", mac)
    ack = wire.Ack(3_000_000_001, 4_000, False, mac)
    out = {
        "decode_measurement": (wire.decode_measurement, (_padded(wire.encode_measurement(meas)),)),
        "decode_command": (wire.decode_command, (_padded(wire.encode_command(cmd)),)),
        "decode_ack": (wire.decode_ack, (_padded(wire.encode_ack(ack)),)),
        "encode_measurement": (wire.encode_measurement, (meas,)),
        "encode_command": (wire.encode_command, (cmd,)),
        "encode_ack": (wire.encode_ack, (ack,)),
        "signed measurement": (ma.signed, (signer, meas)),
        "signed command": (ma.signed, (signer, cmd)),
        "wire_authentic command": (ma.wire_authentic, (signer, ma.signed(signer, cmd))),
        "signed ack": (ma.signed, (signer, ack)),
        "wire_authentic ack": (ma.wire_authentic, (signer, ma.signed(signer, ack))),
    }
    for n in (18, 1000):
        arrays = [tuple(math.sin(0.1 * k + a) * 1e-3 for k in range(n)) for a in range(4)]
        names = ["pd_consensus" if k % 3 else "off" for k in range(n)]
        laws, law_index = wire.law_table(names)
        step = wire.PlantStep(5_000_000_000, 4_000, n, *arrays, laws, law_index, mac)
        signed_step = ma.signed(signer, step)
        out[f"decode_plant_step N={n}"] = (wire.decode_plant_step, (_padded(wire.encode_plant_step(step)),))
        out[f"encode_plant_step N={n}"] = (wire.encode_plant_step, (step,))
        out[f"signed plant_step N={n}"] = (ma.signed, (signer, step))
        out[f"wire_authentic plant_step N={n}"] = (ma.wire_authentic, (signer, signed_step))
        out[f"well_formed_step N={n}"] = (wire.well_formed_step, (step,))
    batch = wire.CommandBatch(
        3_000_000_007,
        "/lss/controller_host_1",
        tuple(range(1, 10)),
        tuple(range(1, 10)),
        (4_000,) * 9,
        tuple(0.25 * k - 1e-3 for k in range(9)),
        ("pd_consensus",) * 9,
        mac,
    )
    for n in (18, 1000):
        state = _assembly_state(n)
        ma.sign(signer, state)
        out[f"authentic assembly_state N={n}"] = (ma.authentic, (signer, state), n)
    out["decode_command_batch 9"] = (wire.decode_command_batch, (_padded(wire.encode_command_batch(batch)),))
    out["signed command_batch 9"] = (ma.signed, (signer, batch))
    out["wire_authentic command_batch 9"] = (ma.wire_authentic, (signer, ma.signed(signer, batch)))
    return out


def _assembly_state(n: int):
    """An assembly state message object at stage n (a chain of n substructures)."""
    from lss_msgs.msg import AssemblyState, SubstructureInfo

    state = AssemblyState(stage=n, stage_started_at=0.5 * n, plan="assembly10", finished=False)
    state.substructures = [
        SubstructureInfo(
            index=i,
            type_name="truss_bay13",
            neighbours=[j for j in (i - 1, i + 1) if 1 <= j <= n],
            x_offset=19.5 * (i - 1),
            attached_at=0.5 * (i - 1),
        )
        for i in range(1, n + 1)
    ]
    return state


def _timer(fn, args) -> timeit.Timer:
    names = [f"a{i}" for i in range(len(args))]
    return timeit.Timer(f"fn({', '.join(names)})", globals={"fn": fn, **dict(zip(names, args))})


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--against", metavar="REV", help="also time this git revision's modules (e.g. HEAD)")
    ap.add_argument("--number", type=int, default=30_000, help="calls per round (default 30000)")
    ap.add_argument("--repeat", type=int, default=5, help="rounds; the best is kept (default 5)")
    ap.add_argument("--only", metavar="WORD", help="time only the calls whose name contains WORD")
    a = ap.parse_args(argv)
    versions = {"new": cases(this_tree())}
    if a.against:
        versions = {"old": cases(load_revision(a.against)), **versions}
    names = [n for n in versions["new"] if not a.only or a.only in n]
    timers = {(v, n): _timer(*versions[v][n][:2]) for v in versions for n in names if n in versions[v]}
    calls = {n: max(1, a.number // (versions["new"][n][2:] or (1,))[0]) for n in names}
    best = dict.fromkeys(timers, math.inf)
    for _ in range(a.repeat):
        for n in names:
            for v in versions:
                if (v, n) in timers:
                    best[v, n] = min(best[v, n], timers[v, n].timeit(calls[n]) / calls[n] * 1e6)
    title = f"µs per call, best of {a.repeat} rounds of the calls shown"
    if "old" in versions:
        print(f"{'call':34s} {'calls':>6s} {'old':>9s} {'new':>9s} {'new/old':>8s}   ({title}; old = {a.against})")
        for n in names:
            old, new = best.get(("old", n), math.nan), best["new", n]
            print(f"{n:34s} {calls[n]:6d} {old:9.2f} {new:9.2f} {new / old:8.2f}")
    else:
        print(f"{'call':34s} {'calls':>6s} {'new':>9s}   ({title})")
        for n in names:
            print(f"{n:34s} {calls[n]:6d} {best['new', n]:9.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
