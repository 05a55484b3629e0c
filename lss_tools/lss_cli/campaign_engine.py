"""The campaign engine: Dask runs the cases (dask.distributed), this process writes what they find.

By default a :class:`distributed.LocalCluster` of worker processes on this
machine, one per core with one thread and one BLAS thread each (a step is a
few small dense products: one BLAS thread per process is both faster and the
order of summation ``lss simulate`` has), bound to 127.0.0.1; or an existing
cluster (``--scheduler tcp://HOST:8786``). Each case is one task keyed
``case-<id>``: the scheduler re-runs the tasks of a worker that dies on
another worker, and this process writes each case's result file once, when
its task's result arrives (a result for a case already written is ignored),
so a case appears exactly once however often it ran. A task that keeps
killing its workers (``distributed.scheduler.allowed-failures``) is recorded as
failed. Results are written as they arrive and the table is rebuilt every
few seconds, so an interrupted campaign keeps its finished rows and a run of
the same command again runs only the missing cases.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import time
from dataclasses import dataclass, field

from lss_cli.campaign_table import write_table

#: BLAS thread counts the local workers start with (inherited by the spawned processes).
BLAS_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
#: Default dashboard address of the local cluster (loopback only).
DASHBOARD = "127.0.0.1:8787"
#: Wall s between rebuilds of results.parquet while a campaign runs.
TABLE_EVERY = 10.0
#: Wall s between progress lines when stderr is not a terminal.
LOG_EVERY = 10.0
#: Dask settings of the local cluster (its scheduler and nannies in this process, its workers):
#: no statistical profiler in the workers (a thread that takes the GIL every 10 ms to sample the
#: task's stack: a case is one long, single-threaded, GIL-bound call), and the periodic checks
#: of each process less often (the event-loop tick, 20 ms by default; the memory monitor, 100 ms;
#: the system monitor, 500 ms). Idle, a local cluster of 2 workers then takes about 16 ms of CPU
#: a second instead of 60-80 ms (this process 9 instead of 30-44, each worker 4 instead of 16-19):
#: CPU the cases get on a machine whose every core runs a worker. The workers' environment is
#: Dask's without its MALLOC_TRIM_THRESHOLD_=65536 (glibc returning freed memory to the system at
#: 64 KiB): with it a c10 case's NumPy temporaries page-fault about 4150 times on a worker's task
#: thread, without it 1 to 750 times (BLAS stays at one thread).
LOCAL_WORKER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.nanny.pre-spawn-environ": {var: 1 for var in BLAS_VARIABLES},
}


def one_blas_thread() -> None:
    """One BLAS thread in this process's environment, before local workers are spawned from it."""
    for var in BLAS_VARIABLES:
        os.environ[var] = "1"


@contextlib.contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None, dashboard: str | None = DASHBOARD):
    """A ``distributed.Client``: on ``scheduler`` (an existing cluster) or on a new local cluster.

    The local cluster: ``workers`` processes (default one per core), one thread each, on
    127.0.0.1, the dashboard on ``dashboard`` (None: none), the workers without Dask's
    statistical profiler and every part's periodic checks less often (:data:`LOCAL_WORKER_CONFIG`).
    Closed on exit.
    """
    from distributed import Client, LocalCluster

    if scheduler:
        client = Client(scheduler, timeout="30s")
        try:
            yield client
        finally:
            client.close()
        return
    import dask

    one_blas_thread()
    with dask.config.set(LOCAL_WORKER_CONFIG):  # read as each part starts; the nannies pass it to the workers
        cluster = LocalCluster(
            n_workers=workers or os.cpu_count() or 1,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=dashboard,
            silence_logs=logging.ERROR,
        )
    try:
        with dask.config.set(LOCAL_WORKER_CONFIG):
            client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


def dashboard_text(client, served: bool = True) -> str:
    """Where the cluster's dashboard is; ``served`` False: a local cluster started without one.

    (The scheduler's HTTP server, and so ``client.dashboard_link``, exists either way.)
    """
    import importlib.util

    link = getattr(client, "dashboard_link", None) if served else None
    if not link:
        return "Dask dashboard: none"
    if importlib.util.find_spec("bokeh") is None:  # the dashboard's pages need it
        return f"Dask dashboard: {link} (its pages need bokeh)"
    return f"Dask dashboard: {link}"


@dataclass
class Progress:
    """Counts of a running campaign and the line that shows them (on stderr)."""

    name: str
    total: int
    done: int = 0
    failed: int = 0
    running: int = 0
    stream: object = None
    t0: float = field(default_factory=time.perf_counter)
    _last: float = 0.0
    _started: int = 0

    def __post_init__(self) -> None:
        self.stream = self.stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._started = self.done

    def left_text(self) -> str:
        ran = self.done - self._started
        if ran <= 0:
            return "time left ?"
        rate = ran / max(time.perf_counter() - self.t0, 1e-9)
        secs = (self.total - self.done) / rate
        return f"{int(secs // 60):d}:{int(secs % 60):02d} left"

    def line(self) -> str:
        return (
            f"{self.name}: {self.done}/{self.total} done, {self.failed} failed, {self.running} running, "
            f"{self.left_text()}"
        )

    def due(self) -> bool:
        """Whether :meth:`show` would write a line now (it writes every 0.2 s on a terminal, else every LOG_EVERY)."""
        return time.perf_counter() - self._last >= (0.2 if self.tty else LOG_EVERY)

    def show(self, force: bool = False) -> None:
        now = time.perf_counter()
        if not force and not self.due():
            return
        self._last = now
        if self.tty:
            self.stream.write("\r" + self.line() + "\033[K")
        else:
            self.stream.write(self.line() + "\n")
        self.stream.flush()

    def close(self) -> None:
        self.show(force=True)
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _running(client) -> int:
    """Tasks executing now: per worker, its processing tasks up to its threads."""
    try:
        processing = client.processing()
        threads = client.nthreads()
    except Exception:  # the scheduler is busy or gone: the count is only for the progress line
        return 0
    return sum(min(len(keys), threads.get(w, 1)) for w, keys in processing.items())


def _record(prepared, out: dict, progress: Progress) -> None:
    row = out["row"]
    if row["id"] in prepared.done:
        return  # a late duplicate of a case already written (a re-run of a lost worker's task)
    prepared.directory.write_result(row, out["result"])
    prepared.done.add(row["id"])
    progress.done += 1
    progress.failed += row["status"] != "ok"


def _failed_task_row(task: dict, exc: BaseException) -> dict:
    return {
        "row": {
            "id": task["id"],
            "status": "failed",
            "error": f"{type(exc).__name__}: {exc}",
            "worker": "",
            "applied": {},
            "wall_s": None,
            "cpu_s": None,
        },
        "result": None,
    }


def run_on_dask(prepared, client, progress: Progress | None = None) -> Progress:
    """Submit the pending tasks of ``prepared`` to ``client`` and write each result as it arrives.

    Returns the final counts. On KeyboardInterrupt the tasks are cancelled, the table is
    rebuilt from the results written so far and the interrupt propagates.
    """
    from distributed import wait
    from distributed.client import FutureCancelledError

    from lss_core.campaign.runner import run_case

    tasks = {t["id"]: t for t in prepared.tasks}
    progress = progress or Progress(prepared.campaign.name, len(prepared.cases), done=len(prepared.done))
    futures = client.map(run_case, list(tasks.values()), key=[f"case-{i}" for i in tasks])
    by_key = {f.key: tid for f, tid in zip(futures, tasks, strict=True)}
    pending = set(futures)
    last_table = time.perf_counter()
    try:
        while pending:
            try:
                finished, pending = wait(pending, timeout=1.0, return_when="FIRST_COMPLETED")
            except TimeoutError:
                finished = set()
            for fut in finished:
                task = tasks[by_key[fut.key]]
                try:
                    out = fut.result()
                except FutureCancelledError:
                    raise
                except Exception as exc:  # the task itself failed: a worker it ran on kept dying
                    out = _failed_task_row(task, exc)
                _record(prepared, out, progress)
                fut.release()
            if progress.due():  # the count asks the scheduler twice: only for a line that is shown
                progress.running = _running(client) if pending else 0
                progress.show()
            if time.perf_counter() - last_table > TABLE_EVERY:
                write_table(prepared.directory.root)
                last_table = time.perf_counter()
    except KeyboardInterrupt:
        client.cancel(list(pending))
        raise
    finally:
        progress.running = 0
        progress.close()
        write_table(prepared.directory.root)
    return progress


def run_serially(prepared, progress: Progress | None = None) -> Progress:
    """The pending tasks one after the other in this process (no Dask), written as :func:`run_on_dask` does."""
    from lss_core.campaign.runner import run_case

    progress = progress or Progress(prepared.campaign.name, len(prepared.cases), done=len(prepared.done))
    last_table = time.perf_counter()
    try:
        for task in prepared.tasks:
            progress.running = 1
            progress.show()
            _record(prepared, run_case(task), progress)
            if time.perf_counter() - last_table > TABLE_EVERY:
                write_table(prepared.directory.root)
                last_table = time.perf_counter()
    finally:
        progress.running = 0
        progress.close()
        write_table(prepared.directory.root)
    return progress
