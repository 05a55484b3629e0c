"""``lss`` starts, and ``lss db`` and ``lss bag info`` work, where ``mcap`` is not installed.

Each check runs in a fresh interpreter whose ``sys.modules['mcap']`` is None,
which makes every ``import mcap`` (and ``mcap.*``) raise ImportError, as on a
machine without the package. Only reading or writing an ``.mcap`` file needs it.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

import lss_bag

#: std_msgs/String "" in CDR: the little-endian encapsulation header, then length 1 and the NUL.
EMPTY_STRING_CDR = b"\x00\x01\x00\x00" + b"\x01\x00\x00\x00" + b"\x00"
HIDE_MCAP = "import sys; sys.modules['mcap'] = None\n"


def run_without_mcap(code: str, tmp_path, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, LSS_DATABASE=str(tmp_path / "substructures.sqlite"))
    return subprocess.run(
        [sys.executable, "-c", HIDE_MCAP + textwrap.dedent(code), *args],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )


def test_the_shim_really_hides_mcap(tmp_path):
    # Without this, the other tests would pass on a machine where the shim did nothing.
    proc = run_without_mcap("import mcap\n", tmp_path)
    assert proc.returncode == 1 and "import of mcap halted" in proc.stderr


def test_lss_db_list_without_mcap(tmp_path):
    proc = run_without_mcap(
        """
        import sys
        from lss_cli.main import main
        code = main(["db", "list"])
        assert "mcap" not in sys.modules or sys.modules["mcap"] is None
        sys.exit(code)
        """,
        tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert "truss_bay13" in proc.stdout


def test_lss_bag_info_reads_metadata_yaml_without_mcap(tmp_path):
    pytest.importorskip("mcap")  # the bag itself is written here, with mcap
    bag = tmp_path / "bag"
    with lss_bag.Rosbag2McapWriter(bag, compression="none") as writer:
        writer.add_topic("/x", "std_msgs/msg/String", lss_bag.qos_profiles_yaml([lss_bag.qos_profile_dict(depth=3)]))
        writer.write("/x", EMPTY_STRING_CDR, 1_000)
    proc = run_without_mcap(
        """
        import sys
        from lss_cli.main import main
        sys.exit(main(["bag", "info", sys.argv[1]]))
        """,
        tmp_path,
        str(bag),
    )
    assert proc.returncode == 0, proc.stderr
    assert "Topic: /x | Type: std_msgs/msg/String | Count: 1" in proc.stdout


def test_writing_a_bag_without_mcap_says_what_is_missing(tmp_path):
    proc = run_without_mcap(
        """
        import sys
        from lss_bag import Rosbag2McapWriter
        Rosbag2McapWriter(sys.argv[1])
        """,
        tmp_path,
        str(tmp_path / "bag"),
    )
    assert proc.returncode == 1
    assert "lss_bag needs the 'mcap' package" in proc.stderr


def test_lss_bag_info_says_the_files_were_not_checked_without_mcap(tmp_path):
    pytest.importorskip("mcap")
    bag = tmp_path / "bag"
    with lss_bag.Rosbag2McapWriter(bag, compression="none") as writer:
        writer.add_topic("/x", "std_msgs/msg/String", lss_bag.qos_profiles_yaml([lss_bag.qos_profile_dict(depth=3)]))
        writer.write("/x", EMPTY_STRING_CDR, 1_000)
    proc = run_without_mcap(
        "import sys\nfrom lss_cli.main import main\nsys.exit(main(['bag', 'info', sys.argv[1]]))\n", tmp_path, str(bag)
    )
    assert proc.returncode == 0, proc.stderr
    assert "Readable:          not checked (lss_bag needs the 'mcap' package" in proc.stdout


def test_lss_bag_reindex_without_mcap_is_a_one_line_error(tmp_path):
    """Issue 12: `lss bag reindex` without mcap ended in a traceback; now one line and exit 2."""
    pytest.importorskip("mcap")
    bag = tmp_path / "bag"
    with lss_bag.Rosbag2McapWriter(bag, compression="none") as writer:
        writer.add_topic("/x", "std_msgs/msg/String", lss_bag.qos_profiles_yaml([lss_bag.qos_profile_dict(depth=3)]))
        writer.write("/x", EMPTY_STRING_CDR, 1_000)
    (bag / "metadata.yaml").unlink()
    proc = run_without_mcap(
        "import sys\nfrom lss_cli.main import main\nsys.exit(main(['bag', 'reindex', sys.argv[1]]))\n",
        tmp_path,
        str(bag),
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout == "" and "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and str(bag) in lines[0] and "pip install mcap" in lines[0], proc.stderr
    assert not (bag / "metadata.yaml").exists()
