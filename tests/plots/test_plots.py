"""``lss plot``: the paper's figures from an offline .npz and from a ``lss run`` directory.

Small inputs only: a 3-stage growing plan of 0.5 s (50 steps), run offline
closed loop (MDMA) and open loop (MDMA and TDMA). The run directory is faked
with a bag written by Rosbag2McapWriter from rclpy-serialized messages of
the closed-loop result, plus a summary.json.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from lss_cli.main import main
from lss_core.offline import simulate_plan
from lss_core.plan import ControllerSpec, LoadSpec, Plan, StageSpec

# rosbags parses message definitions with lark, which imports the deprecated sre_parse
pytestmark = pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
ALL_FIGURES = {
    "first_frequency_per_stage.png",
    "tip_responses.png",
    "mdma_tdma_error.png",
    "mdma_tdma_relative_error.png",
    "control_response.png",
    "control_force.png",
    "sparsity.png",
    "stage_timeline.png",
}


def _plan(controller: bool) -> Plan:
    return Plan(
        name="grow_closed" if controller else "grow_open",
        stages=(StageSpec("truss_bay13", 0.0), StageSpec("truss_bay13", 0.2), StageSpec("truss_bay13", 0.35)),
        loads=(LoadSpec("newest", "tip", 2.0, 0.0, 0.1, each_stage=True),),
        controller=ControllerSpec(enabled=controller),
        t_end=0.5,
    )


@pytest.fixture(scope="module")
def results(truss_bay13):
    model = lambda name: truss_bay13
    return {
        "closed": simulate_plan(_plan(True), model, "mdma"),
        "open": simulate_plan(_plan(False), model, "mdma"),
        "open_tdma": simulate_plan(_plan(False), model, "tdma"),
    }


@pytest.fixture(scope="module")
def files(results, tmp_path_factory):
    d = tmp_path_factory.mktemp("npz")
    paths = {}
    for key, res in results.items():
        paths[key] = d / f"{key}.npz"
        res.save(paths[key])
    return paths


@pytest.fixture(scope="module")
def database(tmp_path_factory):
    """One database for the module, from the seed; the user's default is never touched."""
    from lss_core.database import open_database

    path = tmp_path_factory.mktemp("db") / "substructures.sqlite"
    open_database(path, create=True).close()
    return path


def check_png(path) -> None:
    """A valid PNG of some size whose pixels are not all the same."""
    from matplotlib.image import imread

    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC, path
    assert len(data) > 8_000, (path, len(data))
    img = imread(path)
    assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 300, (path, img.shape)
    assert float(img[..., :3].var()) > 1e-3, f"{path.name} looks blank"


def plot(args, capsys):
    code = main(["plot", *map(str, args)])
    out = capsys.readouterr().out
    assert code == 0, out
    return out


def written(out_dir) -> set:
    return {p.name for p in out_dir.iterdir()}


# -- offline .npz ----------------------------------------------------------------


def test_closed_loop_npz_with_open_loop_compare(files, database, tmp_path, capsys):
    out_dir = tmp_path / "fig"
    out = plot(
        [
            files["closed"],
            "--out",
            out_dir,
            "--compare",
            files["open"],
            "--database",
            database,
            "--stages",
            "3",  # the file records its 3 substructure types, so 3 is the last stage
            "--dpi",
            "80",
        ],
        capsys,
    )
    expected = ALL_FIGURES - {"mdma_tdma_error.png", "mdma_tdma_relative_error.png"}
    assert written(out_dir) == expected
    for name in expected:
        check_png(out_dir / name)
    assert "skipped mdma_tdma_error.png, mdma_tdma_relative_error.png: both results use --method mdma" in out


def test_open_loop_mdma_vs_tdma_gives_the_error_figures_and_no_control(files, database, tmp_path, capsys):
    out_dir = tmp_path / "fig"
    out = plot(
        [files["open"], "--out", out_dir, "--compare", files["open_tdma"], "--database", database, "--dpi", "80"],
        capsys,
    )
    expected = ALL_FIGURES - {"control_response.png", "control_force.png"}
    assert written(out_dir) == expected
    for name in expected:
        check_png(out_dir / name)
    assert "skipped control_response.png, control_force.png: no control" in out


def test_without_compare_error_figures_are_skipped(files, database, tmp_path, capsys):
    out_dir = tmp_path / "fig"
    out = plot([files["open"], "--out", out_dir, "--database", database, "--stages", "2", "--dpi", "60"], capsys)
    assert "skipped mdma_tdma_error.png, mdma_tdma_relative_error.png: no --compare" in out
    assert not (out_dir / "mdma_tdma_error.png").exists()
    assert {"first_frequency_per_stage.png", "tip_responses.png", "sparsity.png"} <= written(out_dir)


def test_bad_input_exits_2(files, database, tmp_path, capsys):
    assert main(["plot", str(tmp_path / "missing.npz"), "--out", str(tmp_path / "o"), "--database", str(database)]) == 2
    assert (
        main(["plot", str(files["open"]), "--out", str(tmp_path / "o"), "--database", str(database), "--stages", "99"])
        == 2
    )
    err = capsys.readouterr().err
    assert "no such file" in err and "--stages" in err


def test_npz_source_structure(files, results):
    from lss_plots.sources import load_source

    d = load_source(files["closed"])
    res = results["closed"]
    assert d.kind == "npz" and d.name == "grow_closed" and d.method == "mdma" and d.n_substructures == 3
    assert np.array_equal(d.t, res.t) and np.array_equal(d.y, res.y, equal_nan=True)
    assert np.allclose(d.stage_start_times, [0.0, 0.2, 0.35]) and d.grows and d.has_control
    assert load_source(files["open"]).is_open_loop


def test_relative_error_is_percent_of_the_tdma_peak(results, files):
    from lss_plots.figures import method_errors
    from lss_plots.sources import load_source

    a, b = load_source(files["open"]), load_source(files["open_tdma"])
    _t, _err, rel, first, ref = method_errors(b, a)  # either order: the TDMA run is the reference
    assert ref.method == "tdma" and first.method == "mdma"
    peak = np.nanmax(np.abs(results["open_tdma"].tip_z), axis=0)
    assert np.allclose(rel, 100 * np.abs(results["open"].tip_z - results["open_tdma"].tip_z) / peak, equal_nan=True)


def test_sparsity_stages():
    from lss_cli.plot import sparsity_stages

    assert [sparsity_stages(n) for n in (1, 2, 3, 10)] == [[1], [1, 2], [1, 2, 3], [1, 2, 3]]


# -- a run directory (bag + summary.json) ------------------------------------------


def write_run_dir(run_dir, res, h, types, with_control=True):
    """A run directory as `lss run` leaves it, from an offline result."""
    serialization = pytest.importorskip("rclpy.serialization")
    msgs = pytest.importorskip("lss_msgs.msg")
    from lss_bag import Rosbag2McapWriter, qos_profile_dict, qos_profiles_yaml
    from lss_bag import message_definitions as md

    ser = serialization.serialize_message
    qos = qos_profiles_yaml(
        [qos_profile_dict(history="keep_last", depth=1000, reliability="reliable", durability="transient_local")]
    )
    steps, n = res.y.shape
    starts = res.stage_start_step
    t0 = 1_700_000_000_000_000_000

    def stamp(m, k):
        sec, ns = divmod(round(k * h * 1e9), 1_000_000_000)
        m.header.stamp.sec, m.header.stamp.nanosec = int(sec), int(ns)
        return m

    with Rosbag2McapWriter(run_dir / "bag", compression="none") as w:

        def topic(name, type_name):
            if not w.has_topic(name):
                w.add_topic(name, type_name, qos, md.type_description_hash(type_name))

        topic("/lss/plant/step", "lss_msgs/msg/PlantStep")
        topic("/lss/assembly_state", "lss_msgs/msg/AssemblyState")
        for k in range(steps):
            log = t0 + k * 1_000_000
            present = int(np.isfinite(res.y[k]).sum())
            if k == 0 or present > int(np.isfinite(res.y[k - 1]).sum()):
                state = stamp(
                    msgs.AssemblyState(stage=present, stage_started_at=k * h, plan="grow_closed", finished=False), k
                )
                state.substructures = [
                    msgs.SubstructureInfo(
                        index=i + 1,
                        type_name=types[i],
                        neighbours=[j + 1 for j in (i - 1, i + 1) if 0 <= j < present],
                        x_offset=19.5 * i,
                        attached_at=float(starts[i] * h),
                    )
                    for i in range(present)
                ]
                w.write("/lss/assembly_state", ser(state), log)
            u_prev = [0.0 if k == 0 or math.isnan(res.u[k - 1, i]) else float(res.u[k - 1, i]) for i in range(present)]
            ps = stamp(
                msgs.PlantStep(
                    step=k,
                    stage=present,
                    y=res.y[k, :present].tolist(),
                    ydot=res.ydot[k, :present].tolist(),
                    tip_z=res.tip_z[k, :present].tolist(),
                    u_applied=u_prev,
                ),
                k,
            )
            w.write("/lss/plant/step", ser(ps), log + 1)
            for i in range(present):
                meas = f"/lss/substructure_{i + 1}/measurement"
                topic(meas, "lss_msgs/msg/SubstructureMeasurement")
                m = stamp(
                    msgs.SubstructureMeasurement(
                        stage=present,
                        substructure=i + 1,
                        step=k,
                        y=float(res.y[k, i]),
                        ydot=float(res.ydot[k, i]),
                        tip_z=float(res.tip_z[k, i]),
                    ),
                    k,
                )
                w.write(meas, ser(m), log + 2 + i)
                if with_control:
                    ctl = f"/lss/substructure_{i + 1}/control"
                    topic(ctl, "lss_msgs/msg/ControlCommand")
                    c = stamp(
                        msgs.ControlCommand(substructure=i + 1, step=k, u=float(res.u[k, i]), law="pd_consensus"), k
                    )
                    w.write(ctl, ser(c), log + 500 + i)
    settling = [None if math.isnan(s) else float(s) for s in res.settling_time]
    (run_dir / "summary.json").write_text(
        json.dumps(
            {
                "plan": "grow_closed",
                "stages": n,
                "types": types,
                "stage_start_times_s": [float(s * h) for s in starts],
                "settling_times_s": settling,
                "steps": steps,
                "t_end_s": (steps - 1) * h,
                "h_s": h,
            }
        )
    )


def test_bag_loader_reads_what_the_run_recorded(results, tmp_path):
    from lss_plots.sources import load_bag, load_source

    res = results["closed"]
    run_dir = tmp_path / "run"
    write_run_dir(run_dir, res, 0.01, ["truss_bay13"] * 3)
    d = load_source(run_dir)
    assert d.kind == "run" and d.name == "grow_closed" and d.types == ["truss_bay13"] * 3
    assert d.h == 0.01 and np.allclose(d.t, res.t)
    for key in ("y", "ydot", "tip_z", "u"):
        assert np.array_equal(getattr(d, key), getattr(res, key), equal_nan=True), key
    assert np.allclose(d.stage_start_times, [0.0, 0.2, 0.35]) and d.grows
    # the bag alone (no summary.json): h from the stamps, starts from the assembly state
    bare = load_bag(run_dir / "bag")
    assert math.isclose(bare.h, 0.01, rel_tol=1e-9) and np.allclose(bare.stage_start_times, [0.0, 0.2, 0.35])
    assert bare.types == ["truss_bay13"] * 3 and np.array_equal(bare.u, res.u, equal_nan=True)


def test_bag_without_control_topics_takes_u_from_u_applied(results, tmp_path):
    from lss_plots.sources import load_run_dir

    res = results["closed"]
    run_dir = tmp_path / "run"
    write_run_dir(run_dir, res, 0.01, ["truss_bay13"] * 3, with_control=False)
    d = load_run_dir(run_dir)
    assert np.array_equal(d.u[:-1], res.u[:-1], equal_nan=True)  # U of the last step is applied after the run


def test_plot_a_run_directory(results, database, tmp_path, capsys):
    run_dir = tmp_path / "run"
    write_run_dir(run_dir, results["closed"], 0.01, ["truss_bay13"] * 3)
    out_dir = tmp_path / "fig"
    out = plot([run_dir, "--out", out_dir, "--database", database, "--dpi", "80"], capsys)
    expected = ALL_FIGURES - {"mdma_tdma_error.png", "mdma_tdma_relative_error.png"}
    assert written(out_dir) == expected
    for name in expected:
        check_png(out_dir / name)
    assert "skipped mdma_tdma_error.png" in out
