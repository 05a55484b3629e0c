"""Load a run into one structure: an offline ``FILE.npz`` or a ``lss run`` directory.

Both give a :class:`RunData`: the sampled outputs ``t`` (steps+1,) and
``y``, ``ydot``, ``tip_z``, ``u`` (steps+1 x N; m, m/s, m, N; NaN before a
substructure is attached), the stage start times and settling times (s), the
substructure types (when the source records them) and the plan name.

- ``FILE.npz`` is what ``lss simulate`` writes (docs/offline.md).
- ``RUN_DIR`` is what ``lss run`` writes: ``RUN_DIR/bag/`` (rosbag2, MCAP)
  and ``RUN_DIR/summary.json``. The bag is read with rosbags' ``AnyReader``
  (the schemas come from the bag, no ROS install needed): y, ẏ and tip z
  from ``/lss/plant/step`` (or the per-substructure measurement topics), U
  from ``/lss/substructure_<i>/control`` (or, without those, from
  ``PlantStep.u_applied`` of the next step), the types and attach times from
  ``/lss/assembly_state``. ``summary.json``, when present, gives h, the
  stage start and settling times and the plan name.

A bag records every message on its topics, a peer's forged ones too. What is
drawn from a run's bag is verified (:class:`BagCheck`): with the run's key
``RUN_DIR/run.key`` and id ``RUN_DIR/run.id`` every plant step, command,
measurement and assembly state must carry the run's MAC for the topic it was
recorded on, and the rest is dropped and counted; without a key the loader
says that it could not verify. Either way a message is dropped that names a
step past the run's last (``summary.json``'s ``steps``) or a substructure past
its count, and arrays that would need more than :data:`MAX_ARRAY_BYTES` are
refused naming the step and topic (a forged step 2e9 asked for 74.5 GiB).
"""

from __future__ import annotations

import ast
import json
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lss_core.errors import InputError
from lss_ros import ros_graph

__all__ = ["BagCheck", "RunData", "load_bag", "load_npz", "load_run_dir", "load_source", "run_check"]

#: The largest y, ydot, tip_z and u a bag may make together, bytes (4 arrays of steps+1 x N float64).
MAX_ARRAY_BYTES = 2**31

PLANT_STEP_TOPIC = ros_graph.PLANT_STEP_TOPIC
ASSEMBLY_STATE_TOPIC = ros_graph.ASSEMBLY_STATE_TOPIC
_SUBSTRUCTURE_TOPIC = re.compile(r"^/lss/substructure_(\d+)/(measurement|control)$")


@dataclass
class RunData:
    """One run's sampled outputs, whatever it was recorded in.

    Arrays have ``steps + 1`` rows (t_k = k h) and one column per
    substructure, NaN where the substructure was not attached (or, for a
    bag, where no message was recorded).
    """

    name: str  #: plan name (e.g. ``c5``)
    source: Path  #: the file or directory loaded
    kind: str  #: ``npz`` or ``run``
    t: np.ndarray  #: (steps+1,) s
    y: np.ndarray  #: (steps+1, N) m, sensor-frame centroid z
    ydot: np.ndarray  #: (steps+1, N) m/s
    tip_z: np.ndarray  #: (steps+1, N) m, tip-frame centroid z
    u: np.ndarray  #: (steps+1, N) N, U of Eq. 23 (0 open loop)
    h: float  #: s, time step
    stage_start_times: np.ndarray  #: (N,) s, when each substructure was attached
    settling_times: np.ndarray  #: (N,) s from each stage's start, NaN: not settled / no rule
    types: list[str] | None = None  #: substructure types, None if the source does not record them
    method: str | None = None  #: mdma / tdma, None if unknown
    meta: dict[str, object] = field(default_factory=dict)

    @property
    def n_substructures(self) -> int:
        return int(self.y.shape[1])

    @property
    def t_end(self) -> float:
        return float(self.t[-1]) if self.t.size else 0.0

    @property
    def label(self) -> str:
        """Short run label for titles: ``c5 (MDMA, c5.npz)``."""
        what = [self.method.upper()] if self.method else []
        what.append(self.source.name if self.kind == "npz" else f"run {self.source.name}")
        return f"{self.name} ({', '.join(what)})"

    @property
    def has_control(self) -> bool:
        """True if some recorded U is non-zero (a closed loop)."""
        finite = self.u[np.isfinite(self.u)]
        return bool(finite.size) and bool(np.any(finite != 0.0))

    @property
    def is_open_loop(self) -> bool:
        """True if every recorded U is zero (and there is a U at all)."""
        finite = self.u[np.isfinite(self.u)]
        return bool(finite.size) and not np.any(finite != 0.0)

    @property
    def grows(self) -> bool:
        """True if some substructure was attached after t = 0 (an assembly run)."""
        s = self.stage_start_times
        return bool(s.size) and bool(np.nanmax(s) > 0.0)


def load_source(path, stream=None) -> RunData:
    """An ``.npz`` file of ``lss simulate``, a ``lss run`` directory, or a bare bag directory.

    For a bag, one line on ``stream`` (default stderr) says whether what is drawn was verified with
    the run's key and run id, and how many messages were dropped (:class:`BagCheck`).
    """
    p = Path(path)
    if p.is_file():
        if p.suffix != ".npz":
            raise InputError(
                p, "(file)", p.name, "expected an .npz file of `lss simulate` or a run directory of `lss run`"
            )
        return load_npz(p)
    if p.is_dir():
        if (p / "bag").is_dir() or (p / "summary.json").is_file():
            data = load_run_dir(p)
        elif (p / "metadata.yaml").is_file() or any(p.glob("*.mcap")):
            data = load_bag(p)
        else:
            raise InputError(p, "(directory)", str(p), "not a run directory of `lss run` (no bag/ and no summary.json)")
        print(f"{p}: {data.meta['verification']}", file=stream or sys.stderr, flush=True)
        return data
    raise InputError(p, "(file)", str(p), "no such file or directory")


# -- what of a bag is the run's own ------------------------------------------------


class BagCheck:
    """Which of a bag's messages are taken: those with the run's MAC (``signer`` given), or all of them.

    ``signer``: a :class:`lss_core.auth.Signer` of the run's key and id, None when there is no key
    (``why_not`` says why); ``key_path``, ``run_id``: where the key came from and the run it is bound
    to. :meth:`take` decodes one recorded message and returns it if it is the run's (None: dropped,
    counted per topic in :attr:`dropped`).
    """

    def __init__(self, signer=None, why_not: str = "", key_path=None) -> None:
        self.signer = signer
        self.why_not = why_not
        self.key_path = key_path
        self.dropped: dict[str, int] = {}
        #: Messages dropped for a step past the run's last or a substructure past its count.
        self.out_of_range: dict[str, int] = {}

    @property
    def verified(self) -> bool:
        return self.signer is not None

    def take(self, topic: str, raw: bytes, decode):
        """``decode(raw)`` if its MAC is the run's for ``topic`` (or nothing is verified), else None."""
        from lss_ros import message_auth, wire

        try:
            value = decode(raw)
        except Exception:  # a forged message that does not even decode
            value = None
        if value is not None and self.signer is not None:
            if isinstance(value, wire.PlantStep) and not wire.well_formed_step(value):
                value = None
            elif isinstance(value, tuple):
                value = value if message_auth.wire_authentic(self.signer, value, topic) else None
            else:
                value = value if message_auth.authentic(self.signer, value, topic) else None
        if value is None:
            self.dropped[topic] = self.dropped.get(topic, 0) + 1
        return value

    def beyond(self, topic: str) -> None:
        self.out_of_range[topic] = self.out_of_range.get(topic, 0) + 1

    def __str__(self) -> str:
        if self.signer is not None:
            run = f"run {self.signer.run_id}" if self.signer.run_id else "no run id (a run before run ids)"
            line = f"verified with {self.key_path} ({run})"
            if self.dropped:
                n = sum(self.dropped.values())
                by = ", ".join(f"{c} on {t}" for t, c in sorted(self.dropped.items()))
                line += f"; dropped {n} message{'s' * (n != 1)} without the run's MAC ({by})"
            else:
                line += "; every message drawn carries the run's MAC"
        else:
            line = f"NOT verified ({self.why_not}): a forged message recorded in the bag would be drawn"
        if self.out_of_range:
            n = sum(self.out_of_range.values())
            by = ", ".join(f"{c} on {t}" for t, c in sorted(self.out_of_range.items()))
            line += f"; dropped {n} past the run's last step or substructure ({by})"
        return line


def run_check(run_dir, environ=None) -> BagCheck:
    """The :class:`BagCheck` of a run directory: its ``run.key`` (else the file ``$LSS_RUN_KEY_FILE``
    names: a run made with ``lss run --key FILE``) and its ``run.id``."""
    import os

    from lss_core.auth import KEY_FILE_ENV, RUN_ID_FILE, RunKey, Signer, read_run_id

    run_dir = Path(run_dir)
    key_path = run_dir / "run.key"
    named = (os.environ if environ is None else environ).get(KEY_FILE_ENV, "")
    if not key_path.exists() and named:
        key_path = Path(named)
    if not key_path.exists():
        return BagCheck(
            why_not=f"no run key: {run_dir / 'run.key'} does not exist (a run of lss run --key FILE: "
            f"set {KEY_FILE_ENV}=FILE)"
        )
    try:
        key = RunKey.from_file(key_path)
    except ValueError as exc:
        return BagCheck(why_not=f"the run key cannot be used: {exc}")
    id_path = run_dir / RUN_ID_FILE
    try:
        run_id = read_run_id(id_path) if id_path.exists() else None
    except ValueError as exc:
        return BagCheck(why_not=f"the run id cannot be used: {exc}")
    return BagCheck(Signer(key, run_id), key_path=key_path)


# -- lss simulate: FILE.npz -----------------------------------------------------


def _meta_of(npz) -> dict:
    if "meta" not in npz.files:
        return {}
    text = str(npz["meta"])
    try:
        meta = json.loads(text)
    except ValueError:
        try:  # files written before the metadata was JSON held a Python repr
            meta = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            return {}
    return meta if isinstance(meta, dict) else {}


def load_npz(path) -> RunData:
    """Load the output of ``lss simulate`` (docs/offline.md)."""
    path = Path(path)
    try:
        npz = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise InputError(path, "(file)", path.name, f"not a readable .npz file ({exc})") from None
    with npz:
        missing = [k for k in ("t", "tip_z", "y", "ydot", "u") if k not in npz.files]
        if missing:
            raise InputError(path, missing[0], None, "not an output of `lss simulate` (arrays t, tip_z, y, ydot, u)")
        arrays = {k: np.asarray(npz[k], dtype=np.float64) for k in ("t", "tip_z", "y", "ydot", "u")}
        meta = _meta_of(npz)
        n = arrays["y"].shape[1] if arrays["y"].ndim == 2 else 0
        start_step = (
            np.asarray(npz["stage_start_step"], dtype=np.float64) if "stage_start_step" in npz.files else np.zeros(n)
        )
        settling = np.asarray(npz["settling_time"], dtype=np.float64) if "settling_time" in npz.files else np.zeros(0)
    t = arrays["t"]
    if t.ndim != 1 or any(arrays[k].shape != (t.size, n) for k in ("tip_z", "y", "ydot", "u")):
        raise InputError(path, "y", None, f"arrays of inconsistent shape (t {t.shape}, y {arrays['y'].shape})")
    h = float(meta.get("h") or (t[1] - t[0] if t.size > 1 else 0.01))
    settling_full = np.full(n, np.nan)
    settling_full[: min(n, settling.size)] = settling[:n]
    return RunData(
        name=str(meta.get("plan") or path.stem),
        source=path,
        kind="npz",
        t=t,
        y=arrays["y"],
        ydot=arrays["ydot"],
        tip_z=arrays["tip_z"],
        u=arrays["u"],
        h=h,
        stage_start_times=start_step[:n] * h,
        settling_times=settling_full,
        types=_npz_types(meta, n),
        method=str(meta["method"]) if meta.get("method") else None,
        meta=meta,
    )


def _npz_types(meta: dict, n: int) -> list[str] | None:
    """The substructure types ``lss simulate`` recorded in its metadata (newer files), None otherwise."""
    types = meta.get("types")
    if isinstance(types, list) and len(types) >= n and all(isinstance(t, str) for t in types):
        return list(types)
    return None


# -- lss run: RUN_DIR/{bag, summary.json} -------------------------------------


def _read_summary(run_dir: Path) -> dict:
    path = run_dir / "summary.json"
    if not path.is_file():
        return {}
    try:
        summary = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise InputError(path, "(file)", path.name, f"not valid JSON ({exc})") from None
    if not isinstance(summary, dict):
        raise InputError(path, "(top level)", type(summary).__name__, "must be a JSON object")
    return summary


def _read_method(run_dir: Path) -> str | None:
    """The plant's ``method`` parameter from ``RUN_DIR/params.yaml``, if there is one."""
    path = run_dir / "params.yaml"
    if not path.is_file():
        return None
    try:
        import yaml

        params = yaml.safe_load(path.read_text()) or {}
        return str(params[ros_graph.node_fqn(ros_graph.PLANT_NODE)]["ros__parameters"]["method"])
    except Exception:
        return None


def _floats(values, n: int) -> np.ndarray:
    out = np.full(n, np.nan)
    for i, v in enumerate(list(values or [])[:n]):
        out[i] = np.nan if v is None else float(v)
    return out


def load_run_dir(run_dir) -> RunData:
    """Load ``RUN_DIR/bag`` and ``RUN_DIR/summary.json`` written by ``lss run``."""
    run_dir = Path(run_dir)
    summary = _read_summary(run_dir)
    bag = run_dir / "bag"
    if not bag.is_dir():
        raise InputError(run_dir, "bag", None, "the run directory has no bag/ (was it run with --no-record?)")
    data = load_bag(bag, summary=summary, check=run_check(run_dir))
    data.source = run_dir
    data.method = _read_method(run_dir)
    return data


def _decoders():
    """topic kind -> decoder of a recorded message's CDR bytes (the lockstep ones as :mod:`lss_ros.wire` tuples)."""
    from lss_ros import message_auth, wire

    return {
        "step": wire.decode_plant_step,
        "control": wire.decode_command,
        "measurement": wire.decode_measurement,
        "state": message_auth.decode_assembly_state,
    }


def _stamp(msg) -> float:
    """A message's header stamp, s (a wire tuple's ``stamp_ns`` or a header's sec and nanosec)."""
    if hasattr(msg, "stamp_ns"):
        return 1e-9 * msg.stamp_ns
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def load_bag(bag_dir, summary: dict | None = None, check: BagCheck | None = None) -> RunData:
    """Load a bag recorded by ``lss run``; ``summary`` is its ``summary.json`` (optional).

    ``check``: which messages to take (default :func:`run_check` of the bag's parent directory, the
    run directory ``lss run`` writes it in); said in ``meta["verification"]``.
    """
    from rosbags.highlevel import AnyReader

    bag_dir = Path(bag_dir)
    summary = summary or {}
    check = check if check is not None else run_check(bag_dir.parent)
    decoders = _decoders() if check.verified else None
    last_step = summary.get("steps") if isinstance(summary.get("steps"), int) else None
    count = summary.get("stages") if isinstance(summary.get("stages"), int) and summary.get("stages") > 0 else None
    steps_rows: dict[int, tuple] = {}  # step -> (stamp s, y, ydot, tip_z, u_applied) from PlantStep
    meas: dict[tuple, tuple] = {}  # (step, i) -> (y, ydot, tip_z)
    cmds: dict[tuple, float] = {}  # (step, i) -> U
    stamps: dict[int, float] = {}  # step -> header stamp (s)
    states = []
    try:
        reader = AnyReader([bag_dir])
        reader.open()
    except Exception as exc:
        raise InputError(bag_dir, "(bag)", str(bag_dir), f"not a readable rosbag2 bag ({exc})") from None
    try:
        by_topic: dict[str, list] = {}
        for con in reader.connections:
            by_topic.setdefault(con.topic, []).append(con)
        have_plant_step = PLANT_STEP_TOPIC in by_topic
        wanted = by_topic.get(ASSEMBLY_STATE_TOPIC, []) + by_topic.get(PLANT_STEP_TOPIC, [])
        for topic, cons in by_topic.items():
            m = _SUBSTRUCTURE_TOPIC.match(topic)
            if m and (m.group(2) == "control" or not have_plant_step):
                wanted += cons
        for con, _, raw in reader.messages(connections=wanted):
            topic = con.topic
            kind = (
                "step"
                if topic == PLANT_STEP_TOPIC
                else "state"
                if topic == ASSEMBLY_STATE_TOPIC
                else "control"
                if topic.endswith("/control")
                else "measurement"
            )
            if decoders is not None:
                msg = check.take(topic, raw, decoders[kind])
                if msg is None:
                    continue
            else:
                try:
                    msg = reader.deserialize(raw, con.msgtype)
                except Exception:  # a forged message that does not decode
                    check.dropped[topic] = check.dropped.get(topic, 0) + 1
                    continue
            k = int(getattr(msg, "step", 0))
            if last_step is not None and kind != "state" and k > last_step + 1:
                check.beyond(topic)
                continue
            if kind == "step":
                if count is not None and len(msg.y) > count:
                    check.beyond(topic)
                    continue
                steps_rows[k] = (
                    np.asarray(msg.y, float),
                    np.asarray(msg.ydot, float),
                    np.asarray(msg.tip_z, float),
                    np.asarray(msg.u_applied, float),
                )
                stamps[k] = _stamp(msg)
            elif kind == "state":
                if count is not None and int(msg.stage) > count:
                    check.beyond(topic)
                    continue
                states.append(msg)
            else:
                i = int(msg.substructure)
                if not 1 <= i <= (count or 2**32):
                    check.beyond(topic)
                    continue
                if kind == "control":
                    cmds[(k, i)] = float(msg.u)
                else:
                    meas[(k, i)] = (float(msg.y), float(msg.ydot), float(msg.tip_z))
                    stamps.setdefault(k, _stamp(msg))
    finally:
        reader.close()

    if not steps_rows and not meas:
        raise InputError(
            bag_dir, "(bag)", str(bag_dir), f"no {PLANT_STEP_TOPIC} and no /lss/substructure_<i>/measurement messages"
        )
    last_state = max(states, key=lambda s: int(s.stage)) if states else None
    n = max(
        [len(r[0]) for r in steps_rows.values()]
        + [i for _, i in meas]
        + [i for _, i in cmds]
        + ([int(last_state.stage)] if last_state is not None else [])
    )
    rows = 1 + max(list(steps_rows) + [k for k, _ in meas])
    if 4 * 8 * rows * n > MAX_ARRAY_BYTES:
        k = rows - 1
        topic = PLANT_STEP_TOPIC if k in steps_rows else "a measurement topic"
        raise InputError(
            bag_dir,
            "step",
            k,
            f"step {k} on {topic} with {n} substructures would need {4 * 8 * rows * n / 2**30:.1f} GiB "
            f"(more than {MAX_ARRAY_BYTES / 2**30:g} GiB): a forged message? The bag was {check}",
        )
    y, ydot, tip_z, u = (np.full((rows, n), np.nan) for _ in range(4))
    for k, (yy, yd, tz, _) in steps_rows.items():
        y[k, : yy.size], ydot[k, : yd.size], tip_z[k, : tz.size] = yy, yd, tz
    for (k, i), (yy, yd, tz) in meas.items():
        y[k, i - 1], ydot[k, i - 1], tip_z[k, i - 1] = yy, yd, tz
    if cmds:
        for (k, i), value in cmds.items():
            if k < rows:
                u[k, i - 1] = value
    else:  # u_applied of step k is U of step k-1, for the substructures present at k-1
        for k, (_, _, _, ua) in steps_rows.items():
            if k >= 1 and ua.size:
                present = np.isfinite(y[k - 1])
                u[k - 1, : ua.size] = np.where(present[: ua.size], ua, np.nan)

    h = summary.get("h_s")
    if not h:
        pairs = [(k, s) for k, s in stamps.items() if k > 0]
        h = float(np.median([s / k for k, s in pairs])) if pairs else 0.01
    h = float(h)
    t = np.arange(rows) * h

    if summary.get("stage_start_times_s"):
        starts = _floats(summary["stage_start_times_s"], n)
    elif last_state is not None:
        starts = _floats([s.attached_at for s in last_state.substructures], n)
    else:
        starts = np.full(n, np.nan)
    missing = np.isnan(starts)
    if missing.any():  # the first step with a value
        present = np.isfinite(y)
        first = np.where(present.any(axis=0), present.argmax(axis=0), rows - 1) * h
        starts[missing] = first[missing]
    settling = _floats(summary.get("settling_times_s"), n)

    types = summary.get("types")
    if last_state is not None and last_state.substructures:
        recorded = [str(s.type_name) for s in sorted(last_state.substructures, key=lambda s: int(s.index))]
        types = types if types and len(types) >= len(recorded) else recorded
    name = summary.get("plan") or (str(last_state.plan) if last_state is not None and last_state.plan else bag_dir.name)
    return RunData(
        name=str(name),
        source=bag_dir,
        kind="run",
        t=t,
        y=y,
        ydot=ydot,
        tip_z=tip_z,
        u=u,
        h=h,
        stage_start_times=starts,
        settling_times=settling,
        types=[str(x) for x in types] if types else None,
        method=None,
        meta={
            "summary": summary,
            "messages": {"plant_step": len(steps_rows), "measurement": len(meas), "control": len(cmds)},
            "verification": str(check),
            "verified": check.verified,
            "dropped": dict(check.dropped),
        },
    )
