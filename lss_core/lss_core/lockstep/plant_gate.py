"""The plant's lockstep gate: which commands step k is made of.

After the plant publishes the measurements of step k it opens the gate for
k (:meth:`LockstepGate.open_step`). Commands are offered as they arrive
(:meth:`LockstepGate.offer_command`); the verdict says whether one is part
of step k, or why not (and rejections are counted). The manager's ack is
offered the same way. When every attached substructure has a command and
the ack is in (:attr:`LockstepGate.ready`), :meth:`LockstepGate.commit`
returns U_k, the forces held over the step (docs/model.md §6).

A command that does not come within its timeout (``command_timeout``, or
``startup_timeout`` before a controller's first answer) is replaced by the
policy (:meth:`LockstepGate.expire`): ``hold_last`` (U of the previous step),
``zero``, or ``abort``. A controller that timed out is *lost*: later steps do
not wait for it (its substitute is applied at once) until it answers a step
again (*recovered*).

A flood of rejected messages (a peer on the domain, a broken node) can
hold a real command up in the plant's queue, and a flood of forged plant
steps or states (refused by the controllers) a controller's answer. A timeout
therefore counts *quiet* time only: the wait restarts after every rejected
message and while a foreign writer is on a run channel
(:meth:`LockstepGate.note_foreign_writer`), so
substitutes are applied only once the plant has had ``command_timeout`` of
quiet without the command, or after :data:`FLOOD_WAIT_FACTOR` times the
timeout in all. A flood can slow a run down; it cannot change what is
integrated.

Between control steps (``control_every`` > 1) the last command is held and
nobody is waited for. In free-running mode nothing is waited for: the newest
command of each substructure is applied, and ``stale_command_steps`` counts
the steps that applied a command computed for an earlier control step (or
none yet) for at least one substructure.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from lss_core import defaults
from lss_core.control.applied import saturate
from lss_core.lockstep import step_trace


class Verdict(enum.Enum):
    """What became of an offered command."""

    ACCEPTED = "accepted"
    #: Between control steps, or a step not (or no longer) waited for: dropped without counting.
    IGNORED = "ignored"
    #: Its MAC is not the run's (lss_core.auth): from a peer that is not the run's controller.
    REJECTED_UNAUTHENTICATED = "rejected_unauthenticated"
    REJECTED_SUBSTRUCTURE = "rejected_substructure"
    REJECTED_NONFINITE = "rejected_nonfinite"
    REJECTED_STALE = "rejected_stale"
    REJECTED_FUTURE = "rejected_future"


#: Under a flood of rejected messages a wait lasts at most this many timeouts.
FLOOD_WAIT_FACTOR = 10.0

#: Counter names, as reported on /diagnostics.
COUNTERS = (
    "saturated",
    "rejected_unauthenticated",
    "rejected_nonfinite",
    "rejected_substructure",
    "rejected_stale",
    "rejected_future",
    "timeouts",
    "steps",
    "stale_command_steps",
)


@dataclass(frozen=True)
class Timeout:
    """A missing command replaced by the policy.

    ``substructure`` is 1-based; ``waited`` in wall s; ``newly_lost`` is true
    the first time (the controller was answering until now).
    """

    substructure: int
    step: int
    waited: float
    policy: str
    newly_lost: bool


class LockstepGate:
    """Command acceptance of the plant, one instance per run.

    Parameters
    ----------
    policy : {"hold_last", "zero", "abort"}
        What a missing command becomes.
    command_timeout, startup_timeout : float
        Wall s to wait for a step's command from a controller that has
        answered before / that has not answered yet.
    control_every : int
        Controller sample period in steps (1: every step).
    expect_controllers : bool
        False: nobody is waited for (open loop); U stays 0.
    gate_on_manager : bool
        Wait for the manager's ack of each step.
    free_running : bool
        Free-running plant: nothing is waited for, the newest command applies.
    u_max : float
        Saturation of |U|, N: an accepted command beyond it is clipped and counted.
    """

    def __init__(
        self,
        policy: str = defaults.TIMEOUT_POLICY,
        command_timeout: float = defaults.COMMAND_TIMEOUT,
        startup_timeout: float = defaults.CONTROLLER_STARTUP_TIMEOUT,
        control_every: int = 1,
        expect_controllers: bool = True,
        gate_on_manager: bool = True,
        free_running: bool = False,
        u_max: float = defaults.U_MAX,
    ) -> None:
        if policy not in defaults.TIMEOUT_POLICIES:
            raise ValueError(f"timeout policy {policy!r}: must be one of {list(defaults.TIMEOUT_POLICIES)}")
        if control_every < 1:
            raise ValueError(f"control_every = {control_every}: must be >= 1")
        self.policy = policy
        self.command_timeout = float(command_timeout)
        self.startup_timeout = float(startup_timeout)
        self.control_every = int(control_every)
        self.expect_controllers = bool(expect_controllers)
        self.gate_on_manager = bool(gate_on_manager)
        self.free_running = bool(free_running)
        self.u_max = float(u_max)
        self.k = 0
        self.opened_at = 0.0
        #: U of the step being assembled, N, shape (n,).
        self.u = np.zeros(0)
        #: U applied over the previous step, N, shape (n,).
        self.u_last = np.zeros(0)
        #: Per substructure, what gave ``u`` / ``u_last``: the command's law name, ``""`` (no command
        #: yet) or ``timeout:<policy>`` (the timeout policy stood in).
        self.law: list[str] = []
        self.law_last: list[str] = []
        self.have = np.zeros(0, dtype=bool)
        self.answered_once = np.zeros(0, dtype=bool)
        self.lost = np.zeros(0, dtype=bool)
        self.gone = np.zeros(0, dtype=bool)  # its controller was seen and has left before its first answer
        self.rejoining = np.zeros(0, dtype=bool)  # lost, but it answered a step late: wait for it again
        #: Free-running: the step each substructure's applied command was computed for (-1: none yet).
        self.command_step = np.zeros(0, dtype=np.int64)
        self.ack_step = -1
        self.finish_requested = False
        self.last_rejected = -math.inf  # wall s of the newest rejected message
        self.counters = dict.fromkeys(COUNTERS, 0)
        #: Per 1-based substructure: {substructure: {counter: count}} of timeouts, rejections and clips.
        self.per_substructure: dict[int, dict[str, int]] = {}

    @property
    def n(self) -> int:
        """Substructures attached."""
        return self.u.size

    def add_substructure(self) -> None:
        """A substructure was attached (it takes part from the next step opened)."""
        self.u = np.append(self.u, 0.0)
        self.u_last = np.append(self.u_last, 0.0)
        self.law.append("")
        self.law_last.append("")
        self.have = np.append(self.have, False)
        self.answered_once = np.append(self.answered_once, False)
        self.lost = np.append(self.lost, False)
        self.gone = np.append(self.gone, False)
        self.rejoining = np.append(self.rejoining, False)
        self.command_step = np.append(self.command_step, -1)

    def controller_gone(self, substructure: int) -> None:
        """The controller of 1-based ``substructure`` left before it ever answered (its process exited).

        It gets ``command_timeout``, not the start-up timeout: nothing is
        starting any more.
        """
        self.gone[substructure - 1] = True

    def is_control_step(self, k: int) -> bool:
        return k % self.control_every == 0

    def open_step(self, k: int, now: float) -> None:
        """Step ``k``'s measurements are out: wait for its commands from wall time ``now`` (s)."""
        if step_trace.ENABLED:
            step_trace.mark("open", k)
        self.k = k
        self.opened_at = now
        self.have[:] = False
        if not self.expect_controllers or not self.is_control_step(k):
            self.have[:] = True
            if not self.is_control_step(k):
                self.u[:] = self.u_last
                self.law[:] = self.law_last

    def offer_command(
        self,
        topic_index: int,
        substructure: int,
        step: int,
        u: float,
        authentic: bool = True,
        now: float | None = None,
        law: str = "",
    ) -> tuple[Verdict, bool]:
        """A command from the control topic of 1-based ``topic_index`` claiming ``substructure``, ``step``, ``u`` (N),
        computed by the control law named ``law``.

        ``authentic``: its MAC is the run's; ``now``: wall s of its arrival
        (a rejection restarts the timeout clock). Returns the verdict and whether a
        lost controller answered again. Nothing but an accepted command
        changes the step.
        """
        if not authentic:
            return self._count(Verdict.REJECTED_UNAUTHENTICATED, now, topic_index), False
        idx = topic_index - 1
        if substructure != topic_index or not 0 <= idx < self.n:
            return self._count(Verdict.REJECTED_SUBSTRUCTURE, now, topic_index), False
        if not math.isfinite(u):
            return self._count(Verdict.REJECTED_NONFINITE, now, topic_index), False
        u, clipped = saturate(u, self.u_max)
        if clipped:
            self._note(topic_index, "saturated")
        if self.free_running:
            if step + 1 < self.k - self.control_every:
                return self._count(Verdict.REJECTED_STALE, now, topic_index), False
            self.u[idx] = self.u_last[idx] = u
            self.law[idx] = self.law_last[idx] = law
            self.answered_once[idx] = True
            self.command_step[idx] = max(int(self.command_step[idx]), int(step))
            return Verdict.ACCEPTED, False
        if step == self.k and not self.is_control_step(self.k):
            return Verdict.IGNORED, False  # between control steps the last command is held
        if step < self.k or (step == self.k and self.have[idx]):
            if self.lost[idx] and step < self.k:
                # A lost controller that answers, if late, is alive (a respawned process catching up):
                # the next steps wait for it again instead of substituting at once, so it can rejoin.
                self.rejoining[idx] = True
            return self._count(Verdict.REJECTED_STALE, now, topic_index), False
        if step > self.k:
            return self._count(Verdict.REJECTED_FUTURE, now, topic_index), False
        self.u[idx] = u
        self.law[idx] = law
        self.have[idx] = True
        self.answered_once[idx] = True
        self.gone[idx] = False
        self.rejoining[idx] = False
        recovered = bool(self.lost[idx])
        self.lost[idx] = False
        return Verdict.ACCEPTED, recovered

    def offer_batch(self, substructures, steps, u, laws, now: float | None = None) -> tuple[list[Verdict], list[int]]:
        """Authentic commands of one batch (a controller host's), each as :meth:`offer_command` ``(i, i, step,
        u, True, now, law)`` takes it, in order: the verdicts and the 1-based substructures that answered
        again after being lost.

        ``substructures``, ``steps``, ``u`` (N), ``laws``: sequences of equal length. The commands that plainly
        complete this step (a substructure attached and not yet in, each once, the step k, a finite U, a
        lockstep control step) are taken with a few NumPy operations (offering N = 1000 commands one by one
        cost 4 ms a step); any other goes through :meth:`offer_command`, which says why.
        """
        if step_trace.ENABLED:
            step_trace.mark("batch", self.k)
        n_cmd = len(substructures)
        verdicts: list = [None] * n_cmd
        recovered: list[int] = []
        if n_cmd == 0:
            return verdicts, recovered
        idx = np.asarray(substructures, dtype=np.int64) - 1
        st = np.asarray(steps, dtype=np.int64)
        uu = np.asarray(u, dtype=np.float64)
        fast = np.zeros(n_cmd, dtype=bool)
        if not self.free_running and self.is_control_step(self.k):
            inside = (idx >= 0) & (idx < self.n)
            safe = np.where(inside, idx, 0)
            fast = inside & (st == self.k) & np.isfinite(uu) & ~self.have[safe]
            if fast.any():
                first = np.zeros(n_cmd, dtype=bool)  # each substructure once: a repeat takes the slow path
                _, where = np.unique(idx[fast], return_index=True)
                first[np.flatnonzero(fast)[where]] = True
                fast &= first
        rows = np.flatnonzero(fast)
        if rows.size:
            at = idx[rows]
            v = uu[rows]
            clipped = np.abs(v) > self.u_max
            if clipped.any():
                v = np.where(clipped, np.copysign(self.u_max, v), v)
                for i in (at[clipped] + 1).tolist():
                    self._note(i, "saturated")
            self.u[at] = v
            law = self.law
            if rows.size == n_cmd:
                verdicts = [Verdict.ACCEPTED] * n_cmd
                first = int(at[0])
                if n_cmd == 1 or (at[-1] - first == n_cmd - 1 and bool((np.diff(at) == 1).all())):
                    law[first : first + n_cmd] = laws  # a host's contiguous range: one slice, no loop
                else:
                    for i, name in zip(at.tolist(), laws):
                        law[i] = name
            else:
                for r, i in zip(rows.tolist(), at.tolist()):
                    law[i] = laws[r]
                    verdicts[r] = Verdict.ACCEPTED
            self.have[at] = True
            self.answered_once[at] = True
            self.gone[at] = False
            self.rejoining[at] = False
            was_lost = self.lost[at]
            if was_lost.any():
                recovered = (at[was_lost] + 1).tolist()
            self.lost[at] = False
        if rows.size < n_cmd:
            for r in np.flatnonzero(~fast).tolist():
                i = int(substructures[r])
                verdicts[r], again = self.offer_command(i, i, int(steps[r]), float(u[r]), True, now, laws[r])
                if again:
                    recovered.append(i)
        return verdicts, recovered

    def note_foreign_writer(self, now: float) -> None:
        """A writer that is not the run's is on one of the run's channels at wall time ``now`` (s).

        A peer flooding the plant step or the assembly state is refused by the controllers, not
        here, yet it can hold their answers up as a flood of commands holds the plant up. So it
        counts as a rejected message: the timeouts wait for quiet time, up to
        :data:`FLOOD_WAIT_FACTOR` timeouts in all (the plant calls this while such a writer is on
        the graph: :func:`lss_ros.ros_graph.foreign_writers`).
        """
        self.last_rejected = max(self.last_rejected, now)

    def offer_ack(self, step: int, finish: bool, authentic: bool = True, now: float | None = None) -> bool:
        """The manager's ack of ``step`` (``finish``: end the run after it); True when it is the current step's."""
        if not authentic:
            self._count(Verdict.REJECTED_UNAUTHENTICATED, now)
            return False
        if self.free_running:
            self.finish_requested = self.finish_requested or finish  # not paced by acks
            return False
        if step != self.k:
            return False
        if step_trace.ENABLED:
            step_trace.mark("ack", step)
        self.ack_step = step
        self.finish_requested = self.finish_requested or finish
        return True

    @property
    def ready(self) -> bool:
        """Every command of step k is in (or substituted) and, when gated, the manager acked it."""
        if self.free_running:
            return False
        return bool(self.have.all()) and (not self.gate_on_manager or self.ack_step == self.k)

    def expire(self, now: float) -> list[Timeout]:
        """Substitute the commands whose timeout has passed at wall time ``now`` (s).

        With the ``abort`` policy the first timeout is returned and nothing
        is substituted: the caller ends the run.
        """
        if self.free_running:
            return []
        waited = now - self.opened_at
        quiet = now - max(self.opened_at, self.last_rejected)
        out = []
        missing = np.flatnonzero(~self.have)
        if not missing.size:
            return out
        # Each missing command's limit at once (the plant looks every few ms while it waits: a loop over
        # N = 1000 missing commands was 0.4 ms a look); only those past it are gone through one by one.
        limits = np.where(
            self.lost[missing] & ~self.rejoining[missing],
            0.0,
            np.where(self.answered_once[missing] | self.gone[missing], self.command_timeout, self.startup_timeout),
        )
        due = ~((quiet < limits) & (waited < FLOOD_WAIT_FACTOR * limits))
        for idx in missing[due].tolist():
            self.counters["timeouts"] += 1
            self._note(int(idx) + 1, "timeouts", count=False)
            event = Timeout(int(idx) + 1, self.k, waited, self.policy, not bool(self.lost[idx]))
            out.append(event)
            if self.policy == "abort":
                return out
            self.lost[idx] = True
            self.rejoining[idx] = False
            self.u[idx] = self.u_last[idx] if self.policy == "hold_last" else 0.0
            self.law[idx] = f"timeout:{self.policy}"
            self.have[idx] = True
        return out

    def commit(self) -> np.ndarray:
        """U_k (N, shape (n,)), to be held over the step k -> k+1; it becomes the previous step's U."""
        if step_trace.ENABLED:
            step_trace.mark("commit", self.k)
        self.u_last[:] = self.u
        self.law_last[:] = self.law
        self.counters["steps"] += 1
        if self.free_running and self.expect_controllers and self.n:
            newest_control_step = self.k - self.k % self.control_every
            behind = np.flatnonzero(self.command_step < newest_control_step)
            if behind.size:
                self.counters["stale_command_steps"] += 1
                for idx in behind:
                    self._note(int(idx) + 1, "stale_command_steps", count=False)
        return self.u.copy()

    def lost_substructures(self) -> list[int]:
        """1-based indices of the controllers currently substituted."""
        return [int(i) + 1 for i in np.flatnonzero(self.lost)]

    def _note(self, substructure: int, counter: str, count: bool = True) -> None:
        """Count ``counter`` for ``substructure`` (and in the totals, unless ``count`` is False)."""
        if count:
            self.counters[counter] += 1
        per = self.per_substructure.setdefault(int(substructure), {})
        per[counter] = per.get(counter, 0) + 1

    def _count(self, verdict: Verdict, now: float | None = None, substructure: int | None = None) -> Verdict:
        self.counters[verdict.value] += 1
        if substructure is not None:
            per = self.per_substructure.setdefault(int(substructure), {})
            per[verdict.value] = per.get(verdict.value, 0) + 1
        if now is not None:
            self.last_rejected = max(self.last_rejected, now)
        return verdict
