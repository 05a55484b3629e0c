"""The assembly manager's run, as a state machine (ROS-free).

States (:class:`RunState`), in the order a run goes through them::

    CONNECTING ──services_ready──▶ APPENDING ──(initial types attached)──▶ WAITING_CONTROLLERS
        ──plant_reads_acks──▶ STARTING ──(swaps of step 0 done)──▶ (start the plant) ──plant_started──▶ RUNNING
        ──(last stage ends, or t_end, or stop)──▶ FINISHED

Every event method returns the :data:`Action` list the node carries out, in
order (append a type through the plant's service, publish the assembly
state, start controllers, send scripted law swaps, start the plant, ack a
step, end the run). Asynchronous answers come back as events
(:meth:`RunStateMachine.append_done`, :meth:`~RunStateMachine.swaps_done`,
:meth:`~RunStateMachine.plant_started`). Any event in a state that does not
expect it changes nothing and returns no action.

The stage decisions are those of :class:`~lss_core.assembly_schedule.AssemblySchedule`,
shared with the offline loop: a run and ``lss simulate`` grow the structure at the same steps.
While an append (and the swaps that follow it) is in flight, steps that
arrive are kept and decided in order afterwards.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lss_core.assembly_schedule import AssemblySchedule
from lss_core.plan import Plan, SwapSpec


class RunState(enum.Enum):
    CONNECTING = "connecting"
    APPENDING = "appending"
    WAITING_CONTROLLERS = "waiting_controllers"
    STARTING = "starting"
    RUNNING = "running"
    FINISHED = "finished"


@dataclass(frozen=True)
class AppendType:
    """Ask the plant to attach ``type_name``; answer with :meth:`RunStateMachine.append_done`."""

    type_name: str


@dataclass(frozen=True)
class PublishState:
    """Publish the assembly state (``finished``: the run is over)."""

    finished: bool = False


@dataclass(frozen=True)
class StartControllers:
    """Start (or load) the controllers of these 1-based substructures."""

    substructures: tuple[int, ...]


@dataclass(frozen=True)
class SendSwaps:
    """Ask the controllers to switch laws from ``step`` on; answer with :meth:`RunStateMachine.swaps_done`."""

    step: int
    swaps: tuple[SwapSpec, ...]


@dataclass(frozen=True)
class StartPlant:
    """Ask the plant to start; answer with :meth:`RunStateMachine.plant_started`."""


@dataclass(frozen=True)
class Ack:
    """Acknowledge step ``step`` (``finish``: the plant ends after it); ``stamp`` is the step's."""

    step: int
    finish: bool
    stamp: Any = None


@dataclass(frozen=True)
class EndRun:
    """The run is over with ``code`` (0: clean); ``last_step`` is the last step acked (None: none)."""

    code: int
    last_step: int | None
    reason: str


@dataclass(frozen=True)
class Log:
    level: str  # "info", "warning", "error"
    text: str


Action = AppendType | PublishState | StartControllers | SendSwaps | StartPlant | Ack | EndRun | Log


@dataclass
class RunStateMachine:
    """One run of ``plan``; the node feeds it events and carries out the actions it returns."""

    plan: Plan
    state: RunState = RunState.CONNECTING
    #: Types attached so far, in order, and the simulated time (s) each was attached at.
    types: list[str] = field(default_factory=list)
    attached_at: list[float] = field(default_factory=list)
    last_step: int = -1
    exit_code: int | None = None

    def __post_init__(self) -> None:
        self.schedule = AssemblySchedule(self.plan)
        self._peak_u = np.zeros(0)  # per 0-based substructure: :attr:`peak_u`, :attr:`peak_y`
        self._peak_y = np.zeros(0)
        self._started: set[int] = set()
        self._append_queue: list[str] = []
        self._append_t = 0.0
        self._after_append: Callable[[], list] | None = None
        self._after_swaps: Callable[[], list] | None = None
        self._pending_steps: dict[int, tuple] = {}
        self._busy = False

    # -- events ----------------------------------------------------------------------
    def services_ready(self) -> list:
        """The plant's append and control services are available."""
        if self.state is not RunState.CONNECTING:
            return []
        self.state = RunState.APPENDING
        initial = self.schedule.attach_initial()
        # The initial stages' controllers start with the first append, not after the last: creating a
        # thousand controller nodes and appending a thousand substructures then overlap (each controller
        # waits for the assembly state, published once the appends are done, and for step 0).
        new = tuple(range(1, len(initial) + 1))
        self._started.update(new)
        return ([StartControllers(new)] if new else []) + self._begin_append(initial, 0.0, self._initial_attached)

    def startup_expired(self, what: str) -> list:
        """The start-up timeout passed while waiting for ``what``."""
        if self.state in (RunState.RUNNING, RunState.FINISHED):
            return []
        return self._end(1, f"{what} did not appear")

    def startup_failed(self, reason: str) -> list:
        """The run cannot start (e.g. no controller host serves a substructure): it ends with code 1."""
        if self.state in (RunState.RUNNING, RunState.FINISHED):
            return []
        return self._end(1, reason)

    def append_done(self, ok: bool, message: str = "") -> list:
        """The plant answered the last :class:`AppendType`."""
        if not self._append_queue or self.state is RunState.FINISHED:
            return []
        name = self._append_queue.pop(0)
        if not ok:
            return self._end(1, f"plant refused {name}: {message}")
        self.types.append(name)
        self.attached_at.append(self._append_t)
        if self._append_queue:
            # The state goes out once, with all of them: N states of 1..N substructures cost O(N^2).
            return [AppendType(self._append_queue[0])]
        return [PublishState(), *self._all_attached()]

    def plant_reads_acks(self) -> list:
        """The plant subscribes to the acks: the controllers and the plant are ready to start."""
        if self.state is not RunState.WAITING_CONTROLLERS:
            return []
        self.state = RunState.STARTING
        return self._swaps(0, lambda: [StartPlant()])

    def swaps_done(self) -> list:
        """Every swap of the last :class:`SendSwaps` was answered."""
        then, self._after_swaps = self._after_swaps, None
        return then() if then is not None else []

    def plant_started(self, ok: bool, message: str = "") -> list:
        if self.state is not RunState.STARTING:
            return []
        if not ok:
            return self._end(1, f"plant did not start: {message}")
        self.state = RunState.RUNNING
        return [Log("info", f"run started: {message}")]

    def step(self, k: int, y, u_applied, stamp=None) -> list:
        """The plant's outputs of step ``k``: y (m) and the U applied over step k-1 (N), per substructure."""
        if self.state not in (RunState.STARTING, RunState.RUNNING) or k <= self.last_step or k in self._pending_steps:
            return []  # before the run, history of a transient-local topic, or a duplicate
        y = np.asarray(y, dtype=float)
        self._peaks(y, np.asarray(u_applied, dtype=float))
        self._pending_steps[k] = (y, stamp)
        if not self._busy and k == self.last_step + 1:
            return self._decide(k)
        return []

    def plant_gone(self) -> list:
        """The plant stopped stepping (or its process exited)."""
        if self.state is not RunState.RUNNING:
            return []
        return self._end(1, "the plant is gone")

    def stop_requested(self) -> list:
        return self._end(0, "stopped by request")

    # -- internals -----------------------------------------------------------------------
    def _peaks(self, y: np.ndarray, u: np.ndarray) -> None:
        """Fold one step's |y| (m) and |U| (N), shape (n,), into the peaks (O(n) NumPy, not a loop per
        substructure: at N = 1000 the loop was a millisecond of every step)."""
        for arr, name in ((y, "_peak_y"), (u, "_peak_u")):
            peak = getattr(self, name)
            n = arr.shape[0]
            if peak.shape[0] < n:
                peak = np.concatenate([peak, np.zeros(n - peak.shape[0])])
                setattr(self, name, peak)
            np.fmax(peak[:n], np.abs(arr), out=peak[:n])  # a NaN never wins, as max(peak, nan) keeps peak

    @property
    def peak_u(self) -> dict[int, float]:
        """Largest |U| (N) applied per 1-based substructure so far."""
        return {i: float(v) for i, v in enumerate(self._peak_u.tolist(), start=1)}

    @property
    def peak_y(self) -> dict[int, float]:
        """Largest |y| (m) seen per 1-based substructure so far."""
        return {i: float(v) for i, v in enumerate(self._peak_y.tolist(), start=1)}

    def _begin_append(self, names, t: float, then: Callable[[], list]) -> list:
        self._append_queue = list(names)
        self._append_t = t
        self._after_append = then
        if not self._append_queue:
            return self._all_attached()
        # One at a time: the plant creates the new substructure's topics in its service callback, and with
        # many requests queued behind one doing that its EventsExecutor was seen to hang (N = 100).
        return [AppendType(self._append_queue[0])]

    def _all_attached(self) -> list:
        new = tuple(i for i in range(1, len(self.types) + 1) if i not in self._started)
        self._started.update(new)
        then, self._after_append = self._after_append, None
        actions: list = [StartControllers(new)] if new else []
        return actions + (then() if then is not None else [])

    def _initial_attached(self) -> list:
        self.state = RunState.WAITING_CONTROLLERS
        return []

    def _swaps(self, step: int, then: Callable[[], list]) -> list:
        """The plan's swaps due at ``step`` are sent before ``step`` is computed: exact switches."""
        plan = self.plan
        due = tuple(sw for sw in plan.swaps if sw.step(plan.h) == step) if plan.controller.enabled else ()
        if not due:
            return then()
        self._after_swaps = then
        return [SendSwaps(step, due)]

    def _decide(self, k: int) -> list:
        y, stamp = self._pending_steps.pop(k)
        decision = self.schedule.after_step(k, y)
        self._busy = True
        actions: list = []
        if decision.append:
            actions.append(
                Log(
                    "info",
                    f"stage {len(self.types)} ended at t = {k * self.plan.h:g} s: appending {', '.join(decision.append)}",
                )
            )

        def ack() -> list:
            out: list = [Ack(k, decision.finish, stamp)]
            self.last_step = k
            self._busy = False
            if decision.finish:
                out.append(PublishState(finished=True))
                out += self._end(0, "end of plan")
            elif k + 1 in self._pending_steps:
                out += self._decide(k + 1)
            return out

        return actions + self._begin_append(decision.append, (k + 1) * self.plan.h, lambda: self._swaps(k + 1, ack))

    def _end(self, code: int, reason: str) -> list:
        if self.state is RunState.FINISHED:
            return []
        self.state = RunState.FINISHED
        self.exit_code = code
        last = self.last_step if self.last_step >= 0 else None
        return [EndRun(code, last, reason)]

    # -- the summary -------------------------------------------------------------------
    def summary(self) -> dict:
        """The run's figures (JSON-ready); wall time and deployment are the node's to add."""
        h = self.plan.h
        last = self.last_step if self.last_step >= 0 else None
        return {
            "plan": self.plan.name,
            "stages": len(self.types),
            "types": list(self.types),
            "stage_start_times_s": list(self.attached_at),
            "settling_times_s": [None if math.isnan(s) else s for s in self.schedule.settling_time],
            "peak_control_force_n": max(self.peak_u.values(), default=0.0),
            "peak_control_force_per_substructure_n": {str(k): v for k, v in sorted(self.peak_u.items())},
            "peak_y_m": max(self.peak_y.values(), default=0.0),
            # Integration steps taken, t_end / h, as `lss simulate` counts them (samples: steps + 1).
            "steps": None if last is None else last,
            "t_end_s": None if last is None else last * h,
            "h_s": h,
        }
