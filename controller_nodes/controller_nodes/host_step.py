"""A controller host's vectorized lockstep step: a plant step's commands in one NumPy call per law.

:class:`VectorizedStep` is what :class:`controller_nodes.host.ControllerHost` runs for each plant step
(``host.vectorized``): every hosted controller that is plainly ready for the step is computed with its
law's ``compute_batch`` (bit for bit each node's own ``compute``, tests/ros/test_host_vectorized_step.py)
and its command handed on; the others are left to the per-node path, which the host runs.

Which controllers are ready, how they group by law, and where their commands go depend on each node's
:class:`~lss_core.lockstep.controller_sync.StepSynchroniser`, law schedule and sinks, and looking at them is
Python per controller (two-thirds of a host's step at N = 1000 before this module: 500 readiness checks,
500 cache checks, 500 sink checks). So after a step in which every hosted controller was ready, the
grouping is kept as a *steady* step, and the next plant step reuses it when nothing changed: the same
stage, a newer step, no law switch requested (:attr:`LawSchedule.requested` unchanged), the same unread
control topics, and no :meth:`VectorizedStep.changed` since. The host calls :meth:`~VectorizedStep.changed`
whenever it does anything else that changes a hosted node's step state: an assembly state handed to the
nodes, a measurement handed to a node on the per-node path, a node loaded or unloaded. A steady step's
only Python per controller is setting its synchroniser's answered step (two attributes).
"""

from __future__ import annotations

import operator

import numpy as np

from lss_core.auth import NO_MAC
from lss_core.control.base import POSITIONS, NeighbourBatch, position_of
from lss_core.lockstep.controller_sync import LawSchedule
from lss_ros import wire
from lss_ros.authentic_reader import plant_step_check
from lss_ros.command_paths import LocalSink

#: Index of each position name in lss_core.control.base.POSITIONS (the codes compute_batch takes).
POSITION_CODE = {name: c for c, name in enumerate(POSITIONS)}
_PENDING = operator.attrgetter("pending")


def plant_step_array_check(signer):
    """The host's ``check`` for ``/lss/plant/step`` (:class:`lss_ros.authentic_reader.AuthenticReader`): as
    :func:`lss_ros.authentic_reader.plant_step_check`, the step decoded with its arrays as NumPy arrays over the
    received bytes (:func:`lss_ros.wire.decode_plant_step_arrays`: 22 instead of 118 us at N = 1000), which the
    vectorized step computes on without a copy."""
    return plant_step_check(signer, decode=wire.decode_plant_step_arrays)


def _law_key(law):
    """Laws that compute alike: the same class with the same parameters (lss_core.control.batch's grouping)."""
    return type(law), tuple(sorted(law.parameters.items()))


def law_batch(law, y, ydot, neighbours, codes):
    """U (N, (n,)) of n rows of one law: ``law.compute_batch`` (bit for bit its ``compute`` row by row)."""
    return law.compute_batch(y, ydot, neighbours, codes)


class _Group:
    """The controllers one law computes: their nodes and synchronisers, 0-based rows into a plant step's
    arrays ``rows`` (n,), neighbour rows ``index`` (n, 2) (-1: none), position codes ``codes`` (n,), the
    1-based substructures, and whether their commands go as columns (``columns``: only the host's batch,
    or only the plant of this process, reads them)."""

    __slots__ = ("codes", "columns", "index", "law", "nodes", "rows", "substructures", "syncs")

    def __init__(self, law, nodes, rows, index, codes) -> None:
        self.law, self.nodes, self.rows, self.index, self.codes = law, nodes, rows, index, codes
        self.syncs = [n.sync for n in nodes]
        self.substructures = tuple((rows + 1).tolist())
        self.columns = False


class _Steady:
    """A step in which every hosted controller was ready and no switch pending: its groups, reused while
    nothing changes (``requested``: :attr:`LawSchedule.requested` then)."""

    __slots__ = ("groups", "quiet", "requested", "stage", "step")

    def __init__(self, stage, step, quiet, requested, groups) -> None:
        self.stage, self.step, self.quiet, self.requested, self.groups = stage, step, quiet, requested, groups


class VectorizedStep:
    """The vectorized step of ``host`` (its ``hosted``, ``batcher``, ``local`` and ``_unread_topics()``)."""

    def __init__(self, host) -> None:
        self.host = host
        #: Bumped by :meth:`changed` (which also drops the steady step).
        self.generation = 0
        self._steady: _Steady | None = None
        self._groups = None  # (nodes, their laws, groups, stage) of the last full look
        self.steady_steps = 0  # plant steps that reused a steady step (tests read it)

    def changed(self, nodes: bool = False) -> None:
        """A hosted node's step state may have changed by another path than this step: look at every node
        again at the next plant step. ``nodes``: the nodes, their neighbours or stage may have changed (a load,
        an unload, an assembly state): group them again too."""
        self.generation += 1
        self._steady = None
        if nodes:
            self._groups = None

    def __call__(self, p: wire.PlantStep) -> set[int]:
        """Compute step ``p.step`` of every hosted controller that is plainly ready for it in one
        ``compute_batch`` call per law, and hand each its command. Returns the substructures left to the
        per-node path: a controller that holds buffered measurements, that does not know the step's stage
        yet, has answered the step already, or whose plan was refused.

        Ready means what the per-node path would reach with this step's measurements: the node's
        synchroniser knows the step's stage, buffers nothing and has answered an older step; its
        neighbours are then in the step."""
        host = self.host
        if not host.hosted:
            return set()
        k, stage = p.step, p.stage
        quiet = host._unread_topics()
        steady = self._steady
        if (
            steady is not None
            and steady.stage == stage
            and k > steady.step
            and (steady.quiet is quiet or steady.quiet == quiet)
            and steady.requested == LawSchedule.requested  # no law switch requested since
        ):
            rest: set[int] = set()
            groups = steady.groups
            steady.step = k
            self.steady_steps += 1
        else:
            ready_nodes, rest = self._ready(k, stage)
            if not ready_nodes:
                self._steady = None
                return rest
            groups = self._law_groups(ready_nodes, k, stage)
            for group in groups:
                group.columns = self._columns(group, quiet)
            # Not steady while a switch is pending: each step then takes the full look, which applies it.
            pending = any(_PENDING(n.laws) for g in groups for n in g.nodes)
            self._steady = None if rest or pending else _Steady(stage, k, quiet, LawSchedule.requested, groups)
        self._compute(p, groups, quiet)
        return rest

    def _ready(self, k: int, stage: int) -> tuple[list, set[int]]:
        ready_nodes, rest = [], set()
        for i, (_, node) in self.host.hosted.items():
            sync = node.sync
            if (
                sync.stage == stage
                and sync.n_present == stage
                and sync.answered < k
                and sync.newest_own <= k
                and not sync._buffer
                and not node.plan_check.refused
                and i <= stage
            ):
                ready_nodes.append(node)
            else:
                rest.add(i)
        return ready_nodes, rest

    def _columns(self, group: _Group, quiet: set[int]) -> bool:
        """Whether nobody reads the group's control topics and its commands go only into the host's batch (or
        only to the plant of this process): then they go as columns, no command per controller."""
        batcher, local = self.host.batcher, self.host.local
        if not quiet.issuperset(group.substructures):
            return False
        if batcher is not None:
            return all(len(n.sinks) == 2 and n.sinks[0] is batcher for n in group.nodes)
        return local is not None and all(len(n.sinks) == 2 and type(n.sinks[1]) is LocalSink for n in group.nodes)

    def _compute(self, p: wire.PlantStep, groups: list, quiet: set[int]) -> None:
        k = p.step
        y_all = np.asarray(p.y, dtype=np.float64)
        ydot_all = np.asarray(p.ydot, dtype=np.float64)
        stamp = p.stamp_ns
        batcher, local = self.host.batcher, self.host.local
        for g in groups:
            law = g.law
            u = law_batch(
                law, y_all[g.rows], ydot_all[g.rows], NeighbourBatch.gather(y_all, ydot_all, g.index), g.codes
            )
            for sync in g.syncs:
                sync.answered = k
                sync.newest_own = k
            name = law.name
            if g.columns:
                # The usual step: nobody reads the group's control topics, so every command goes only into
                # the host's batch (or to the plant of this process), as columns: no command tuple and no
                # sink call per controller (lss_ros.command_paths.CommandBatcher.send_many,
                # lss_ros.intra_process.LocalDelivery.command_batch).
                n = len(g.substructures)
                if batcher is not None:
                    batcher.send_many(stamp, g.substructures, k, u.tolist(), name)
                else:
                    local.command_batch(g.substructures, (k,) * n, u.tolist(), (name,) * n)
                continue
            for node, ui in zip(g.nodes, u.tolist()):
                cmd = wire.Command(stamp, node.index, k, ui, name, NO_MAC)
                for sink in node.sinks:
                    if not (sink is node.topic_sink and node.index in quiet):
                        sink.send(cmd)

    def _law_groups(self, nodes: list, k: int, stage: int) -> list[_Group]:
        """``nodes`` grouped by the law that computes step k (the same vectorized law with the same
        parameters); the grouping of the last look is reused when the nodes and their laws are the same."""
        cached = self._groups
        if (
            cached is not None
            and cached[3] == stage
            and cached[0] == nodes
            and all(n.laws.pending is None and n.laws.law is law for n, law in zip(nodes, cached[1]))
        ):
            return cached[2]
        groups: dict = {}
        for node in nodes:
            law, switched = node.laws.law_for(k)
            if switched:
                node.get_logger().info(f"law {law.name} in effect from step {k}")
            key = _law_key(law) if type(law).vectorized() else ("own", node.index)
            entry = groups.get(key)
            if entry is None:
                groups[key] = entry = (law, [])
            entry[1].append(node)
        out = []
        for law, members in groups.values():
            rows = np.fromiter((m.index - 1 for m in members), dtype=np.int64, count=len(members))
            index = np.full((len(members), 2), -1, dtype=np.int64)
            codes = np.empty(len(members), dtype=np.int64)
            for r, m in enumerate(members):
                sync = m.sync
                for c, j in enumerate(sync.neighbours):
                    index[r, c] = j - 1
                codes[r] = POSITION_CODE[position_of(m.index, sync.n_present)]
            out.append(_Group(law, members, rows, index, codes))
        self._groups = (list(nodes), [n.laws.law for n in nodes], out, stage)
        return out
