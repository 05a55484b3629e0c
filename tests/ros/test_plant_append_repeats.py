"""The plant takes a repeated append as the append it repeats (sim_node.plant_node.PlantNode._on_append).

The manager asks again when no answer came (sim_node.resent_request): the request may have been lost,
or only its answer. Each append names the stage it makes; the plant attaches the next stage only,
answers a repeat of an earlier stage as it did then, and refuses a stage beyond the next.
``PlantNode._on_append`` is called on a stand-in (no rclpy node, an unauthenticated run).
"""

from __future__ import annotations

from types import SimpleNamespace

import pytest

srv = pytest.importorskip("lss_msgs.srv")

from lss_core.auth import Signer  # noqa: E402
from sim_node.plant_node import PlantNode  # noqa: E402


def _plant(running: bool):
    plant = SimpleNamespace(signer=Signer(None), finished=False, appends=[], pending=[], running=running)
    plant.attached = []
    plant.sim, plant.n, plant.k = None, 0, 40
    plant._models = lambda name: f"model of {name}"

    def attach(model):
        plant.attached.append(model)
        plant.sim, plant.n = "sim", plant.n + 1

    plant._attach = attach
    return plant


def _append(plant, name: str, stage: int):
    return PlantNode._on_append(
        plant, srv.AppendSubstructure.Request(type_name=name, stage=stage), srv.AppendSubstructure.Response()
    )


def test_a_repeated_append_attaches_nothing_and_is_answered_as_the_first():
    plant = _plant(running=False)
    first = _append(plant, "truss_bay13", 1)
    again = _append(plant, "truss_bay13", 1)
    assert plant.attached == ["model of truss_bay13"]
    assert (first.ok, first.stage, first.step) == (again.ok, again.stage, again.step) == (True, 1, 40)
    assert again.message == first.message == "truss_bay13 attached as substructure 1 at step 40"


def test_while_running_a_repeat_of_a_pending_append_is_not_appended_twice():
    plant = _plant(running=False)
    _append(plant, "truss_bay13", 1)
    plant.running = True
    second = _append(plant, "truss_bay13", 2)
    repeat = _append(plant, "truss_bay13", 2)
    assert len(plant.pending) == 1 and (second.stage, second.step) == (repeat.stage, repeat.step) == (2, 41)
    third = _append(plant, "truss_bay13", 3)
    assert len(plant.pending) == 2 and third.ok and third.stage == 3


def test_a_stage_beyond_the_next_or_of_another_type_is_refused_and_stage_0_is_the_next():
    plant = _plant(running=False)
    skipped = _append(plant, "truss_bay13", 2)
    assert not skipped.ok and skipped.message == "stage 2 asked; the next stage is 1" and plant.attached == []
    _append(plant, "truss_bay13", 1)
    other = _append(plant, "solar_panel", 1)
    assert not other.ok and other.message == "stage 1 is truss_bay13, not solar_panel"
    by_hand = _append(plant, "truss_bay13", 0)  # ros2 service call without a stage: the next
    assert by_hand.ok and by_hand.stage == 2 and len(plant.attached) == 2
