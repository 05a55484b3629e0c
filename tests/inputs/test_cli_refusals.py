"""Options that used to end in a traceback end in a one-line error naming the option and the value."""

import pytest

from lss_cli.main import main


def test_modes_count_above_the_stages_dof_is_refused(isolated_db, capsys):
    assert main(["modes", "--plan", "c5", "--stages", "1", "--count", "200"]) == 2
    assert "--count: count = 200: stage 1 has 156 independent DOF" in capsys.readouterr().err


def test_db_init_force_on_a_directory_is_refused(tmp_path, capsys):
    target = tmp_path / "a_directory"
    target.mkdir()
    assert main(["db", "init", "--force", "--database", str(target)]) == 2
    assert "is a directory" in capsys.readouterr().err
    assert target.is_dir() and not any(target.iterdir())


@pytest.mark.parametrize("out", ["/proc/x", "FILE/inside"])
def test_bag_record_into_a_place_no_directory_can_be_made_is_refused(tmp_path, capsys, out):
    if out.startswith("FILE"):
        (tmp_path / "FILE").write_text("a file")
        out = str(tmp_path / out)
    assert main(["bag", "record", "-a", "--out", out]) == 2
    assert "cannot be made" in capsys.readouterr().err


@pytest.mark.parametrize("peer", ["999.1.1.1", "1.2.3", "10.0.0.256"])
def test_a_peer_that_is_not_an_address_is_refused_before_rclpy_starts(capsys, peer):
    assert main(["controller", "list", "--peer", peer]) == 2
    assert f"--peer: peer = '{peer}': is not an IPv4 address" in capsys.readouterr().err


def test_a_swap_after_t_end_is_refused_in_a_plan_on_the_command_line_and_after_an_override(
    tmp_path, isolated_db, capsys
):
    plan = tmp_path / "late_swap.yaml"
    plan.write_text(
        "plan:\n  sequence: c5\n  t_end: 5.0\n  controller: {enabled: true}\n"
        "  swaps:\n    - {t: 6.0, substructure: 2, law: pd_local}\n"
    )
    out = str(tmp_path / "x.npz")
    assert main(["simulate", "--plan", str(plan), "--out", out]) == 2
    assert "plan.swaps[0].t = 6.0: after t_end = 5 s" in capsys.readouterr().err
    assert main(["simulate", "--plan", "c5", "--t-end", "1", "--swap", "2:3:pd_local", "--out", out]) == 2
    assert "--swap: swap = '2:3:pd_local': after t_end = 1 s" in capsys.readouterr().err
    plan.write_text(
        "plan:\n  sequence: c5\n  t_end: 5.0\n  controller: {enabled: true}\n"
        "  swaps:\n    - {t: 3.0, substructure: 2, law: pd_local}\n"
    )
    assert main(["simulate", "--plan", str(plan), "--t-end", "2", "--out", out]) == 2
    assert "plan.swaps[0].t = 3.0: after t_end = 2 s" in capsys.readouterr().err
