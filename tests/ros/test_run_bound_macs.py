"""Issue 21 items 6-9, at the level of the MACs themselves (lss_core.auth, lss_ros.message_auth).

6. A MAC is bound to the run: with the same key file, what one run signed (commands, acks, plant
   steps, states, append requests) is refused by a later run.
7. A MAC is bound to the channel and the direction: a pause signed for /lss/plant/control is
   refused at /lss/assembly_manager/control; a command signed for one substructure's topic is
   refused on another's; an answer is never taken for a request.
8. A server's answer is bound to the service and the request's nonce: an unsigned or forged answer,
   or one to another request, is refused.
9. /diagnostics statuses carry a MAC and a sequence number: forged counters, zeroed counters,
   unsigned statuses, replays and another run's statuses are dropped.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from lss_core.auth import RUN_ID_ENV, RunKey, Signer, check_run_id, new_run_id, read_run_id, write_run_id

message_auth = pytest.importorskip("lss_ros.message_auth")
srv = pytest.importorskip("lss_msgs.srv")
msgs = pytest.importorskip("lss_msgs.msg")
diag = pytest.importorskip("diagnostic_msgs.msg")

from lss_ros import ros_graph, wire  # noqa: E402

KEY = RunKey.generate()


def _runs():
    """Two runs that use the same key file (lss run --key FILE, twice)."""
    return Signer(KEY, new_run_id()), Signer(KEY, new_run_id())


def _lockstep_messages():
    return [
        wire.Command(5, 3, 600, 0.62, "pd_consensus", bytes(16)),
        wire.Ack(6, 600, True, bytes(16)),
        wire.Measurement(7, 5, 2, 600, 1e-3, 2e-3, 3e-3, 0.0, bytes(16)),
        wire.PlantStep(8, 600, 2, (1e-3, 2e-3), (0.0, 0.0), (0.1, 0.2), (0.5, 0.6), ("pd",), (0, 0), bytes(16)),
    ]


# -- 6: bound to the run ------------------------------------------------------------------------------------


@pytest.mark.parametrize("index", range(4), ids=["command", "finishing ack", "measurement", "plant step"])
def test_what_an_earlier_run_signed_is_refused_by_a_later_one_with_the_same_key(index):
    earlier, later = _runs()
    fields = message_auth.signed(earlier, _lockstep_messages()[index])
    assert message_auth.wire_authentic(earlier, fields)
    assert not message_auth.wire_authentic(later, fields)


def test_an_earlier_runs_append_request_and_state_are_refused_by_a_later_one():
    earlier, later = _runs()
    append = message_auth.sign(earlier, srv.AppendSubstructure.Request(type_name="truss_bay13"))
    assert message_auth.request_refusal(earlier, copy.deepcopy(append)) is None
    assert "not signed" in message_auth.request_refusal(later, append)
    state = message_auth.sign(earlier, msgs.AssemblyState(stage=6, plan="c5", plan_hash="ab" * 32))
    assert message_auth.authentic(earlier, state) and not message_auth.authentic(later, state)


def test_the_run_key_is_the_key_files_hmac_over_the_run_id():
    import hashlib
    import hmac

    run_id = new_run_id()
    raw = bytes(range(32))
    expected = hmac.new(raw, b"lss run " + run_id.encode(), hashlib.sha256).digest()
    assert RunKey(raw).for_run(run_id).mac_of(b"x") == RunKey(expected).mac_of(b"x")
    assert Signer(RunKey(raw), run_id).key.mac_of(b"x") == RunKey(expected).mac_of(b"x")


def test_run_ids_are_checked_and_their_file_read_back(tmp_path):
    run_id = new_run_id()
    assert len(run_id) == 32 and check_run_id(run_id) == run_id and new_run_id() != run_id
    for bad in ("", "xyz", run_id.upper(), run_id + "0", None):
        with pytest.raises(ValueError, match="run id"):
            check_run_id(bad)
    assert read_run_id(write_run_id(tmp_path / "run.id", run_id)) == run_id
    (tmp_path / "bad.id").write_text("not a run id\n")
    with pytest.raises(ValueError, match=r"bad\.id"):
        read_run_id(tmp_path / "bad.id")
    (tmp_path / "link").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(ValueError, match="symbolic link"):
        write_run_id(tmp_path / "link", run_id)


def test_a_node_process_signs_for_the_run_in_its_environment_and_its_nodes_share_one_signer(tmp_path, monkeypatch):
    from lss_core.auth import KEY_FILE_ENV

    run_id = new_run_id()
    monkeypatch.setenv(KEY_FILE_ENV, str(KEY.write(tmp_path / "run.key")))
    monkeypatch.setenv(RUN_ID_ENV, run_id)
    signer = message_auth.node_signer()
    assert signer.run_id == run_id and message_auth.node_signer() is signer
    fields = message_auth.signed(Signer(KEY, run_id), _lockstep_messages()[0])
    assert message_auth.wire_authentic(signer, fields)
    monkeypatch.setenv(RUN_ID_ENV, "not-a-run-id")
    with pytest.raises(ValueError, match=RUN_ID_ENV):
        message_auth.node_signer()


# -- 7: bound to the channel and the direction ---------------------------------------------------------------


def test_a_pause_signed_for_the_plant_is_refused_at_the_manager():
    run, _ = _runs()
    pause = message_auth.sign(run, srv.ManagerControl.Request(command="pause"), ros_graph.PLANT_CONTROL_SERVICE)
    at_manager = message_auth.request_refusal(run, copy.deepcopy(pause), service=ros_graph.MANAGER_CONTROL_SERVICE)
    assert at_manager is not None and "not signed" in at_manager
    assert message_auth.request_refusal(run, pause, service=ros_graph.PLANT_CONTROL_SERVICE) is None


def test_a_switch_signed_for_one_controller_is_refused_at_another():
    run, _ = _runs()
    req = message_auth.sign(run, srv.SwitchControlLaw.Request(substructure=3, law="pd_local"))
    assert "not signed" in message_auth.request_refusal(run, copy.deepcopy(req), service="/lss/controller_4/switch_law")
    assert message_auth.request_refusal(run, req) is None  # its own service: /lss/controller_3/switch_law


def test_a_command_signed_for_one_topic_is_refused_on_another_of_the_same_type():
    run, _ = _runs()
    cmd = message_auth.signed(run, _lockstep_messages()[0])  # substructure 3
    assert message_auth.wire_authentic(run, cmd, ros_graph.control_topic(3))
    assert not message_auth.wire_authentic(run, cmd, ros_graph.control_topic(4))
    moved = cmd._replace(substructure=4)  # and renamed to fit the other topic: the MAC covers the field
    assert not message_auth.wire_authentic(run, moved, ros_graph.control_topic(4))
    state = message_auth.sign(run, msgs.AssemblyState(stage=2, plan="c5"))
    assert not message_auth.authentic(run, state, "/lss/another_state")


def test_a_bound_mac_is_not_the_unbound_one_and_costs_no_more_hashing():
    run, _ = _runs()
    cmd = _lockstep_messages()[0]
    unbound = run.key.mac_of(wire.signed_bytes(cmd))
    assert message_auth.signed(run, cmd).mac != unbound
    from lss_core.auth import TOPIC, channel_tag

    tag = channel_tag(TOPIC, ros_graph.control_topic(3))
    assert message_auth.signed(run, cmd).mac == run.key.mac_of(tag + wire.signed_bytes(cmd))


# -- 8: signed answers --------------------------------------------------------------------------------------


def test_an_answer_is_taken_only_signed_by_the_run_for_this_request_and_service():
    run, other_run = _runs()
    service = ros_graph.PLANT_CONTROL_SERVICE
    req = message_auth.sign(run, srv.ManagerControl.Request(command="pause"), service)
    good = message_auth.sign_answer(run, srv.ManagerControl.Response(ok=True, message="paused at step 7"), req, service)
    assert message_auth.answer_refusal(run, good, req, service) is None
    rogue = srv.ManagerControl.Response(ok=False, message="refused: not today")  # unsigned
    assert "unsigned" in message_auth.answer_refusal(run, rogue, req, service)
    forged = copy.deepcopy(good)
    forged.message = "paused at step 8"
    assert message_auth.answer_refusal(run, forged, req, service) is not None
    assert message_auth.answer_refusal(run, good, req, ros_graph.MANAGER_CONTROL_SERVICE) is not None
    another = message_auth.sign(run, srv.ManagerControl.Request(command="pause"), service)
    assert message_auth.answer_refusal(run, good, another, service) is not None  # another nonce
    replayed = message_auth.sign_answer(other_run, copy.deepcopy(good), req, service)
    assert message_auth.answer_refusal(run, replayed, req, service) is not None  # another run's key
    append = message_auth.sign(run, srv.AppendSubstructure.Request(type_name="truss_bay13"))
    no = srv.AppendSubstructure.Response(ok=False, message="rogue")
    assert message_auth.answer_refusal(run, no, append) is not None


def test_the_answering_wrapper_signs_every_answer_its_handler_gives():
    run, _ = _runs()
    service = ros_graph.MANAGER_CONTROL_SERVICE

    def handler(request, response):
        response.ok, response.message = True, f"{request.command}d"
        return response

    serve = message_auth.answering(run, handler, service)
    req = message_auth.sign(run, srv.ManagerControl.Request(command="pause"), service)
    res = serve(req, srv.ManagerControl.Response())
    assert res.message == "paused" and message_auth.answer_refusal(run, res, req, service) is None


# -- 6 for external hosts: a load names the run and the host's incarnation ----------------------------------


def _load(manager, incarnation):
    req = srv.LoadController.Request(node_name="controller_3", node_namespace="/lss", incarnation=incarnation)
    return message_auth.sign(manager, req, "/lss/controller_host_b/load_controller")


def test_an_external_host_joins_the_run_of_the_first_load_naming_its_incarnation():
    manager, later_manager = _runs()
    host = Signer(KEY)  # lss host: the key file, no run id
    service = "/lss/controller_host_b/load_controller"
    stale = _load(manager, incarnation=111)  # an earlier host's load, replayed to this one
    assert "incarnation" in message_auth.request_refusal(host, stale, service=service, incarnation=222)
    assert host.run_id is None
    fresh = _load(later_manager, incarnation=222)
    assert fresh.run_id == later_manager.run_id
    assert message_auth.request_refusal(host, fresh, service=service, incarnation=222) is None
    assert host.run_id == later_manager.run_id  # it signs and checks for that run from now on
    cmd = message_auth.signed(host, _lockstep_messages()[0])
    assert message_auth.wire_authentic(later_manager, cmd) and not message_auth.wire_authentic(manager, cmd)
    another = _load(manager, incarnation=222)
    assert "serves run" in message_auth.request_refusal(host, another, service=service, incarnation=222)


def test_an_announcement_verifies_whatever_run_its_reader_is_in():
    run, later = _runs()
    host = Signer(KEY)
    msg = message_auth.sign(
        host, msgs.ControllerHostAnnouncement(node="/lss/controller_host_b", substructures="1-5", incarnation=7)
    )
    assert message_auth.authentic(run, msg) and message_auth.authentic(later, msg)
    assert not message_auth.authentic(Signer(RunKey.generate()), msg)


# -- 9: signed diagnostics ------------------------------------------------------------------------------------


def _diagnostics(signer, **values):
    arr = diag.DiagnosticArray()
    arr.header.stamp.sec = 12
    st = diag.DiagnosticStatus(name="/lss/plant", message="running", hardware_id="lss_plant")
    st.values = [diag.KeyValue(key=k, value=str(v)) for k, v in values.items()]
    arr.status = [st]
    return message_auth.signed_diagnostics(signer, arr)


def test_signed_diagnostics_are_taken_with_their_values_and_forged_ones_dropped():
    run, other_run = _runs()
    reader = message_auth.DiagnosticsReader(run)
    good = _diagnostics(run, step=100, rejected_unauthenticated=3592)
    replay = copy.deepcopy(good)
    taken = reader.statuses(good)
    assert [(kv.key, kv.value) for kv in taken[0].values] == [("step", "100"), ("rejected_unauthenticated", "3592")]
    zeroed = _diagnostics(run, step=101, rejected_unauthenticated=3592)
    zeroed.status[0].values[1].value = "0"  # a peer zeroes the counter of a signed status
    forged = _diagnostics(Signer(None), step=102, lost_controllers="1,2,3", steps_per_s=99999)  # unsigned
    another_run = _diagnostics(other_run, step=103, rejected_unauthenticated=0)
    for bad in (zeroed, forged, another_run, replay):
        assert reader.statuses(bad) == []
    assert reader.refused == 4
    assert len(reader.statuses(_diagnostics(run, step=104))) == 1


def test_an_unauthenticated_run_takes_every_status():
    reader = message_auth.DiagnosticsReader(Signer(None))
    arr = _diagnostics(Signer(None), step=1)
    assert reader.statuses(arr) == list(arr.status) and reader.refused == 0


def test_a_macs_field_is_a_numpy_uint8_array_as_rclpy_keeps_it():
    run, _ = _runs()
    msg = message_auth.sign(run, msgs.AssemblyState(stage=1))
    assert isinstance(msg.mac, np.ndarray) and msg.mac.dtype == np.uint8 and msg.mac.size == 16


def test_a_switch_for_substructure_0_is_taken_only_at_the_service_it_was_signed_for():
    run, _ = _runs()
    mine = "/lss/controller_3/switch_law"
    req = message_auth.sign(run, srv.SwitchControlLaw.Request(substructure=0, law="pd_local"), mine)
    assert "not signed" in message_auth.request_refusal(run, copy.deepcopy(req), service="/lss/controller_4/switch_law")
    assert message_auth.request_refusal(run, req, service=mine) is None
    unbound = message_auth.sign(run, srv.SwitchControlLaw.Request(substructure=0, law="pd_local"))
    assert "not signed" in message_auth.request_refusal(run, unbound, service=mine)


def test_an_assembly_state_names_its_run_outside_the_mac_and_a_host_of_no_run_takes_only_a_finished_one():
    run, later = _runs()
    host = Signer(KEY)  # an external host no run loaded yet
    state = message_auth.sign(run, msgs.AssemblyState(stage=3, plan="c5", finished=False))
    assert state.header.frame_id == run.run_id and message_auth.authentic(run, state)
    assert not message_auth.authentic(host, state) and not message_auth.authentic(later, state)
    final = message_auth.sign(run, msgs.AssemblyState(stage=5, plan="c5", finished=True))
    assert message_auth.authentic(host, final)  # the run it waits for is over: it may exit
    final.header.frame_id = later.run_id  # another run named: the key is another
    assert not message_auth.authentic(host, final)


def test_a_reader_of_a_host_of_no_run_keeps_what_it_could_not_check_and_delivers_it_on_joining():
    from types import SimpleNamespace

    from rclpy.serialization import serialize_message

    from lss_ros.authentic_reader import AuthenticReader, message_check

    run, _ = _runs()
    host = Signer(KEY)
    got, warnings = [], []
    node = SimpleNamespace(
        get_logger=lambda: SimpleNamespace(warning=warnings.append),
        create_subscription=lambda *a, **k: SimpleNamespace(handle=None),
    )
    reader = AuthenticReader(
        node, msgs.AssemblyState, "/lss/assembly_state", None, message_check(host, msgs.AssemblyState), got.append, "s"
    )
    reader._take_waiting = lambda first: [first]
    real = serialize_message(message_auth.sign(run, msgs.AssemblyState(stage=2, plan="c5")))
    forged = serialize_message(msgs.AssemblyState(stage=7, plan="c5"))
    reader._on_sample(forged)
    reader._on_sample(real)  # the latched state, before the host's first load
    assert got == [] and len(reader.held) == 2 and reader.rejected == 2  # counted as refused, kept
    load = _load(run, incarnation=9)
    assert (
        message_auth.request_refusal(host, load, service="/lss/controller_host_b/load_controller", incarnation=9)
        is None
    )
    assert [m.stage for m in got] == [2] and reader.held == []  # the forged one is refused for good
