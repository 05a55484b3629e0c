"""The plant says lost controllers that answer again in one status and line per 0.5 s, not one per controller.

A restarted host of 500 made 500 lines and 500 /diagnostics statuses (each carrying every substructure's
counters: ~20 ms apiece at N = 1000, seen 20 ms apart in a km1000 launch.log); one per step still made ~90. ``PlantNode._offer_batch``,
``_offer`` and ``_say_recovered`` are called on a stand-in with the plant's real gate; no rclpy node.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

from lss_core.lockstep.plant_gate import LockstepGate
from sim_node.plant_node import PlantNode


class Logger:
    def __init__(self):
        self.lines = []

    def info(self, text):
        self.lines.append(text)


def _plant(n=1000):
    gate = LockstepGate("hold_last", 1.0, 30.0)
    for _ in range(n):
        gate.add_substructure()
    gate.answered_once[:] = True
    logger = Logger()
    statuses = []
    plant = SimpleNamespace(gate=gate, _recovered={}, _recovered_said_at=0.0, get_logger=lambda: logger)
    plant._diagnose = lambda level, text: statuses.append(text)
    plant.k = 0
    return plant, logger, statuses


def test_a_restarted_hosts_controllers_that_answer_again_are_one_line_per_half_second(monkeypatch):
    import sim_node.plant_node as plant_node

    clock = [10.0]
    monkeypatch.setattr(plant_node.time, "monotonic", lambda: clock[0])
    plant, logger, statuses = _plant()
    plant._recovered_said_at = -math.inf
    gate = plant.gate
    gate.open_step(391, 0.0)
    gate.offer_batch(list(range(1, 501)), [391] * 500, [0.1] * 500, ["pd"] * 500, 0.0)
    gate.expire(1.5)  # 501-1000 lost (their host died)
    gate.open_step(392, 2.0)
    plant.k = 392
    PlantNode._offer_batch(plant, list(range(505, 569)), [392] * 64, [0.1] * 64, ["pd"] * 64, 2.0)
    PlantNode._offer(plant, 700, 700, 392, 0.2, True, 2.0, "pd")
    PlantNode._say_recovered(plant)
    assert logger.lines == statuses == ["controllers 505-568,700 answer again at step 392"]
    for k, i in ((393, 801), (394, 802), (397, 640)):  # within the next 0.5 s: said together
        clock[0] += 0.1
        gate.open_step(k, clock[0])
        plant.k = k
        PlantNode._offer(plant, i, i, k, 0.2, True, clock[0], "pd")
        PlantNode._say_recovered(plant)
    assert len(logger.lines) == 1
    clock[0] += 0.25
    PlantNode._say_recovered(plant)
    PlantNode._say_recovered(plant)  # nothing new: nothing said
    assert logger.lines[1:] == statuses[1:] == ["controllers 640,801-802 answer again at steps 393-397"]
    gate.open_step(398, clock[0])
    plant.k = 398
    PlantNode._offer(plant, 900, 900, 398, 0.2, True, clock[0], "pd")
    PlantNode._say_recovered(plant, force=True)  # the end of the run says what is left at once
    assert logger.lines[2:] == ["controller 900 answers again at step 398"]


def _timer_plant(monkeypatch, t):
    """A stand-in with what PlantNode._on_timer reads: 1000 substructures at step 388, 1-500 not in yet."""
    import sim_node.plant_node as plant_node

    clock = [t]
    monkeypatch.setattr(plant_node.time, "monotonic", lambda: clock[0])
    plant, _logger, _statuses = _plant()
    gate = plant.gate
    gate.open_step(388, t)
    gate.offer_batch(list(range(501, 1001)), [388] * 500, [0.1] * 500, ["pd"] * 500, t)
    timeouts = []
    plant.__dict__.update(
        _unopened=[], last_status=t, p={"status_period": 1e9}, running=True, sim=object(), free_running=False,
        _foreign_checked=t, _foreign_period=1e9, foreign=[], _timer_at=t, _expire_skipped=False, finished=False,
        _on_timeouts=timeouts.extend, _try_advance=lambda: None,
    )  # fmt: skip
    return plant, clock, timeouts


def test_a_tick_after_the_plant_stood_still_takes_its_queue_before_deciding_a_timeout(monkeypatch):
    """Host 1's batch for step 388 came while the plant was busy for 1.1 s: the first tick after does not
    take 1-500 for lost (their batch is next in the queue); a tick 5 ms later would."""
    plant, clock, timeouts = _timer_plant(monkeypatch, 100.0)
    clock[0] = 101.115  # the timer's first call since 100.0: the plant stood still
    PlantNode._on_timer(plant)
    assert timeouts == [] and plant._expire_skipped
    plant.gate.offer_batch(list(range(1, 501)), [388] * 500, [0.1] * 500, ["pd"] * 500, 101.116)  # the queue
    clock[0] = 101.121
    PlantNode._on_timer(plant)
    assert timeouts == [] and plant.gate.have.all()  # every command of step 388 in, none substituted


def test_only_one_tick_after_a_stall_skips_the_timeouts(monkeypatch):
    """A plant slow at every tick still substitutes a dead host's commands: a skip is never repeated."""
    plant, clock, timeouts = _timer_plant(monkeypatch, 100.0)
    clock[0] = 101.115
    PlantNode._on_timer(plant)
    clock[0] = 101.3  # stalled again: this tick decides
    PlantNode._on_timer(plant)
    assert [e.substructure for e in timeouts] == list(range(1, 501))
