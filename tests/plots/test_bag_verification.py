"""Issue 21 item 10: what lss plot draws from a run's bag is verified with DIR/run.key and DIR/run.id.

The bag of a 3-substructure run, 60 steps, signed as the run's nodes sign (lss_ros.message_auth),
with a peer's forged messages recorded among them: plant steps with y = 1 m for steps 10-19, an
assembly state of 7 substructures, commands of 5 N, and one plant step numbered 2e9. With the run's
key the loader draws the run's own messages only and says how many it dropped; without it, it says
it could not verify, and the step 2e9 is refused by name (it once asked for 74.5 GiB) or, with the
run's summary.json, dropped as past the run's last step.
"""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

serialization = pytest.importorskip("rclpy.serialization")
msgs = pytest.importorskip("lss_msgs.msg")

from lss_core.auth import KEY_FILE_ENV, RunKey, Signer, new_run_id, write_run_id  # noqa: E402
from lss_core.errors import InputError  # noqa: E402
from lss_ros import message_auth, wire  # noqa: E402

STEPS, N, H = 60, 3, 0.01
FORGED_STEPS = range(10, 20)


def _y(k, i):
    return 1e-3 * np.sin(0.1 * k + i)


def _write_run(run_dir, with_key=True, with_summary=False, key_elsewhere=None):
    from lss_bag import Rosbag2McapWriter, qos_profile_dict, qos_profiles_yaml
    from lss_bag import message_definitions as md

    run_dir.mkdir()
    key, run_id = RunKey.generate(), new_run_id()
    run = Signer(key, run_id)
    if with_key:
        key.write(key_elsewhere or run_dir / "run.key")
        write_run_id(run_dir / "run.id", run_id)
    ser = serialization.serialize_message
    qos = qos_profiles_yaml(
        [qos_profile_dict(history="keep_last", depth=1000, reliability="reliable", durability="transient_local")]
    )
    forged = 0
    with Rosbag2McapWriter(run_dir / "bag", compression="none") as w:
        for name, type_name in (
            ("/lss/plant/step", "lss_msgs/msg/PlantStep"),
            ("/lss/assembly_state", "lss_msgs/msg/AssemblyState"),
            ("/lss/substructure_1/control", "lss_msgs/msg/ControlCommand"),
        ):
            w.add_topic(name, type_name, qos, md.type_description_hash(type_name))
        state = msgs.AssemblyState(stage=N, plan="verify3", stage_started_at=0.0)
        state.substructures = [
            msgs.SubstructureInfo(index=i + 1, type_name="truss_bay13", attached_at=0.0) for i in range(N)
        ]
        w.write("/lss/assembly_state", ser(message_auth.sign(run, state)), 1)
        fake = msgs.AssemblyState(stage=7, plan="verify3")
        fake.substructures = [msgs.SubstructureInfo(index=i + 1, type_name="truss_bay13") for i in range(7)]
        fake.mac = np.frombuffer(bytes(range(16)), dtype=np.uint8)
        w.write("/lss/assembly_state", ser(fake), 2)
        forged += 1
        for k in range(STEPS):
            y = tuple(float(_y(k, i)) for i in range(N))
            p = wire.PlantStep(
                round(k * H * 1e9), k, N, y, (0.0,) * N, y, (0.0,) * N, ("pd_consensus",), (0,) * N, bytes(16)
            )
            w.write("/lss/plant/step", wire.encode_plant_step(message_auth.signed(run, p)), 10 + 10 * k)
            c = wire.Command(round(k * H * 1e9), 1, k, 0.01 * k, "pd_consensus", bytes(16))
            w.write("/lss/substructure_1/control", wire.encode_command(message_auth.signed(run, c)), 11 + 10 * k)
            if k in FORGED_STEPS:  # a peer's step and command, after the real ones (a dict keeps the last)
                bad = p._replace(y=(1.0,) * N, mac=bytes(16))
                w.write("/lss/plant/step", wire.encode_plant_step(bad), 12 + 10 * k)
                w.write(
                    "/lss/substructure_1/control", wire.encode_command(c._replace(u=5.0, mac=bytes(16))), 13 + 10 * k
                )
                forged += 2
        huge = p._replace(step=2_000_000_000, mac=bytes(range(16)))
        w.write("/lss/plant/step", wire.encode_plant_step(huge), 10 + 10 * STEPS)
        forged += 1
    if with_summary:
        (run_dir / "summary.json").write_text(
            json.dumps({"plan": "verify3", "stages": N, "steps": STEPS - 1, "h_s": H})
        )
    return forged


def _expected_y():
    return np.array([[_y(k, i) for i in range(N)] for k in range(STEPS)])


def test_with_the_runs_key_only_the_runs_own_messages_are_drawn(tmp_path):
    from lss_plots.sources import load_source

    forged = _write_run(tmp_path / "run")
    said = io.StringIO()
    d = load_source(tmp_path / "run", stream=said)
    assert d.y.shape == (STEPS, N) and d.n_substructures == N  # not 7 substructures, not 2e9 steps
    assert np.array_equal(d.y, _expected_y())  # no 1 m
    assert np.allclose(d.u[:, 0], 0.01 * np.arange(STEPS))  # no 5 N
    assert d.meta["verified"] and sum(d.meta["dropped"].values()) == forged
    line = said.getvalue()
    assert (
        "verified with" in line and str(tmp_path / "run" / "run.key") in line and f"dropped {forged} messages" in line
    )


def test_without_the_key_the_loader_says_it_could_not_verify_and_refuses_the_huge_step_by_name(tmp_path, monkeypatch):
    from lss_plots.sources import load_source

    monkeypatch.delenv(KEY_FILE_ENV, raising=False)

    _write_run(tmp_path / "run", with_key=False)
    with pytest.raises(InputError) as err:
        load_source(tmp_path / "run", stream=io.StringIO())
    text = str(err.value)
    assert "2000000000" in text and "GiB" in text and "NOT verified" in text and "run.key" in text


def test_without_the_key_the_summary_bounds_what_is_drawn_and_the_line_says_unverified(tmp_path, monkeypatch):
    from lss_plots.sources import load_source

    monkeypatch.delenv(KEY_FILE_ENV, raising=False)

    _write_run(tmp_path / "run", with_key=False, with_summary=True)
    said = io.StringIO()
    d = load_source(tmp_path / "run", stream=said)
    assert d.y.shape == (STEPS, N)  # the step 2e9 is past the summary's last step
    assert "NOT verified" in said.getvalue() and "past the run's last step" in said.getvalue()
    assert np.all(d.y[list(FORGED_STEPS)] == 1.0)  # what an unverified bag holds is drawn, as the line says


def test_a_run_made_with_key_file_elsewhere_is_verified_with_the_file_the_environment_names(tmp_path, monkeypatch):
    from lss_plots.sources import load_source

    forged = _write_run(tmp_path / "run", key_elsewhere=tmp_path / "shared.key")  # lss run --key shared.key
    monkeypatch.setenv(KEY_FILE_ENV, str(tmp_path / "shared.key"))
    said = io.StringIO()
    d = load_source(tmp_path / "run", stream=said)
    assert np.array_equal(d.y, _expected_y()) and sum(d.meta["dropped"].values()) == forged
    assert f"verified with {tmp_path / 'shared.key'}" in said.getvalue()
