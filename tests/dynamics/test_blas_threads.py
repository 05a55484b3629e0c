"""lss_core runs its BLAS on one thread whatever the caller imported first (lss_core/__init__.py).

A multi-threaded BLAS splits the step's products differently from one thread, so an offline run
in a script that imported NumPy before lss_core left the distributed run (one thread) by about
1e-13 of the peak at N = 21, a difference an unstable or long run grows. Each case runs in a fresh
interpreter with the BLAS variables unset, as a user's shell has them.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

BLAS_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")

POOL = "from threadpoolctl import threadpool_info; print(max(p['num_threads'] for p in threadpool_info()))"

# A growing plan (a stage every step, 31 stages, W on each new tip), simulated offline; prints a digest of
# its y and U bytes.
GROWING = """
import hashlib
from lss_core.database import open_database
from lss_core.offline import simulate_plan
from lss_core.plan import parse_plan
db = open_database(r"{db}")
plan = parse_plan({{"plan": {{"name": "grow31", "sequence": "spine1000", "stage_interval": 0.01, "t_end": 0.3,
    "loads": [{{"target": "newest", "frame": "tip", "force": 2.0, "start": 0.0, "end": 2.0, "each_stage": True}}],
    "controller": {{"enabled": True, "law": "pd_consensus"}}}}}}, "test", sequences=db.sequence)
r = simulate_plan(plan, db.load_model)
print(hashlib.sha256(r.y.tobytes() + r.u.tobytes()).hexdigest())
"""


def _run(code: str, **env: str) -> str:
    """The last line ``code`` prints, run in a fresh interpreter outside the checkout (whose lss_core/
    directory would be a namespace package shadowing the installed one)."""
    clean = {k: v for k, v in os.environ.items() if k not in BLAS_VARIABLES}
    done = subprocess.run(
        [sys.executable, "-c", code], env={**clean, **env}, cwd="/", capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    return done.stdout.strip().splitlines()[-1]


@pytest.mark.parametrize("first", ["import numpy, lss_core", "import lss_core, numpy"])
def test_one_blas_thread_whichever_is_imported_first(first):
    assert _run(f"{first}\n{POOL}") == "1"


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="one core: a BLAS pool of one thread whatever is asked")
def test_a_callers_choice_is_kept():
    assert _run(f"import numpy, lss_core\n{POOL}", OPENBLAS_NUM_THREADS="2") == "2"


def test_growing_run_is_bit_identical_whichever_is_imported_first(tmp_path):
    db = tmp_path / "substructures.sqlite"
    code = GROWING.format(db=db)  # the first run creates the database from the seed
    assert _run("import numpy\n" + code) == _run(code)
