"""The lockstep chain's trace (lss_core.lockstep.step_trace): each link's wall time from the events of the
plant and two hosts, timestamps chosen by hand (ms)."""

import importlib

from lss_core.lockstep import step_trace

MS = 1_000_000


def _write(path, rows):
    path.write_text("".join(f"{e}\t{k}\t{round(t * MS)}\n" for e, k, t in rows))


def test_each_link_of_a_step_is_the_time_from_the_link_before(tmp_path):
    plant, host1, host2 = [], [], []
    for k in range(5):
        t = 10.0 * k  # a step of 10 ms: open, hosts 1.0 and 1.5 ms later, batches out 3.0 / 4.5 ms later
        plant.append(("open", k, t))
        host1 += [("host_in", k, t + 1.0), ("host_out", k, t + 4.0)]
        host2 += [("host_in", k, t + 1.5), ("host_out", k, t + 6.0)]
        plant += [("batch", k, t + 4.5), ("ack", k, t + 2.0), ("batch", k, t + 6.25), ("commit", k, t + 6.5)]
    plant.append(("open", 5, 50.0))
    _write(tmp_path / "events-1.tsv", plant)
    _write(tmp_path / "host-2.tsv", host1)
    _write(tmp_path / "host-3.tsv", host2)
    lines = step_trace.report(str(tmp_path), skip=0)
    got = {line.split(")  ", 1)[1]: float(line.split()[0]) for line in lines[1:-1]}
    assert lines[0].startswith("5 steps traced")
    assert got == {
        "plant opens step k -> first host takes it": 1.0,
        "first host -> last host takes it": 0.5,
        "last host takes it -> last host's batch out": 4.5,
        "last batch out -> plant takes the last batch": 0.25,
        "last batch or ack in -> commit": 0.25,
        "commit (physics k -> k+1) -> plant opens step k+1": 3.5,
        "step (open k -> open k+1)": 10.0,
        "one host: takes step k -> its batch out": 3.75,  # median of 3.0 and 4.5
        "manager: plant opens step k -> ack in": 2.0,
    }
    assert lines[-1].endswith("the ack 0 times, a batch 5 times")


def test_marks_are_kept_and_written_only_when_asked_for(tmp_path, monkeypatch):
    monkeypatch.setenv("LSS_STEP_TRACE", str(tmp_path / "trace"))
    module = importlib.reload(step_trace)
    try:
        assert module.ENABLED
        module.name_process("plant")
        module.mark("open", 3)
        module.mark("commit", 3)
        path = module.write()
        rows = [line.split("\t") for line in open(path).read().splitlines()]
        assert path.endswith(".tsv") and "plant-" in path
        assert [(e, int(k)) for e, k, _ in rows] == [("open", 3), ("commit", 3)]
        assert int(rows[1][2]) >= int(rows[0][2])
    finally:
        monkeypatch.delenv("LSS_STEP_TRACE")
        module = importlib.reload(step_trace)
        module.atexit.unregister(module.write)
    assert not module.ENABLED and module.write() is None
