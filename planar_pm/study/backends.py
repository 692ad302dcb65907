"""Where a study's runs execute: in this process, local processes, or on Dask.

:func:`run_study` runs what a study folder is missing: serially in this
process (``workers=1``), in local processes (``workers=N``), on a Dask
``LocalCluster`` (``dask=True``) or on an existing Dask cluster
(``client=``). A task is a batch of a few runs
(:func:`planar_pm.study.run.run_batch`: their robots built once, the
built-in controllers' runs together in the compiled loop,
:func:`planar_pm.simulate_many`); every task rebuilds its robots from its
runs' configurations, so a worker needs nothing but the installed package,
and the rows are the same whichever runs them (wall times aside). The rows
are written by the calling process, each as its task returns
(:func:`planar_pm.study.storage.write_row`): a study loses at most the
tasks in flight.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

from planar_pm.study import design, storage
from planar_pm.study.design import Study
from planar_pm.study.records import Row, Run
from planar_pm.study.run import run_batch

#: At most this many runs make one task (enough to share a task's fixed costs,
#: a worker's call and its robots; few enough that the tasks in flight are a
#: small loss).
BATCH = 8


def batches(todo: list[Run], workers: int) -> list[list[Run]]:
    """The runs in tasks of at most :data:`BATCH`, about four tasks per worker at least.

    Args:
        todo: The runs to do, in order.
        workers: The workers that share them.
    """
    if not todo:
        return []
    size = max(1, min(BATCH, math.ceil(len(todo) / (4 * max(1, workers)))))
    return [todo[i : i + size] for i in range(0, len(todo), size)]


def run_study(
    study: Study,
    out: str | Path,
    *,
    workers: int = 1,
    force: bool = False,
    traces: bool = False,
    progress: Callable[[int, int, int], None] | None = None,
    client: Any = None,
    dask: bool = False,
) -> dict[str, int]:
    """Run every missing run of ``study`` into the folder ``out``.

    With ``workers > 1`` or ``dask`` the runs go to new processes, which import
    the calling script again: a script that calls this must do so under
    ``if __name__ == "__main__":`` (Python's ``multiprocessing`` rule; without
    it the workers fail to start, e.g. Dask's "Nanny failed to start").

    Args:
        study: The definition.
        out: The study folder: ``study.json`` (the definition), ``runs/``
            (one Parquet row per finished run), ``traces/`` (``.npz``, with
            ``traces``).
        workers: 1 runs in this process; N > 1 in N local processes (or,
            with ``dask``, a ``LocalCluster`` of N single-threaded workers).
        force: Run in a folder of another study (its rows are removed first).
        traces: Also save every run's full record.
        progress: Called as ``progress(done, total, failed)`` once before the
            first run (``done``: the runs done before) and after each run.
        client: A ``distributed.Client`` of an existing Dask cluster (how a
            study outgrows one machine): every run is a task; a task whose
            worker dies goes to another worker (up to Dask's
            ``distributed.scheduler.allowed-failures``, 3 by default), one that
            raises is retried twice; then it is recorded as a failed row.
        dask: Without ``client``: start a ``distributed.LocalCluster`` (on
            127.0.0.1, ``workers`` processes, default one per core) for the study.

    Returns:
        The counts of runs by ``total``, ``skipped`` (done before), ``run``
        and ``failed``, as a dict.

    Raises:
        ConfigError: ``out`` holds another study and ``force`` is not set.
    """
    out = Path(out)
    storage.prepare_folder(out, study, force=force)
    runs = design.runs(study)
    done = storage.done_hashes(out)
    todo = [r for r in runs if r.hash not in done]
    trace_dir = str(out / "traces") if traces else None
    if trace_dir is not None:
        Path(trace_dir).mkdir(parents=True, exist_ok=True)
    counts = {"total": len(runs), "skipped": len(runs) - len(todo), "run": 0, "failed": 0}
    if progress is not None:
        progress(counts["skipped"], counts["total"], 0)

    def finish(row: Row) -> None:
        storage.write_row(out, row)
        counts["run"] += 1
        counts["failed"] += row.status != "completed"
        if progress is not None:
            progress(counts["run"] + counts["skipped"], counts["total"], counts["failed"])

    if client is not None or dask:
        _run_dask(todo, trace_dir, finish, client, workers)
    elif workers <= 1:
        for task in batches(todo, 1):
            for row in run_batch(task, trace_dir):
                finish(Row.from_dict(row))
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = [pool.submit(run_batch, task, trace_dir) for task in batches(todo, workers)]
            try:
                for fut in as_completed(futures):
                    for row in fut.result():
                        finish(Row.from_dict(row))
            except KeyboardInterrupt:
                for fut in futures:
                    fut.cancel()
                raise
    return counts


def _lost(run: Run, exc: BaseException) -> Row:
    """The row of a run whose task kept failing (a worker lost twice, say)."""
    message = f"task failed: {type(exc).__name__}: {exc}"
    return Row.of(run, "failed", message, wall_time=math.nan, lost=True)


def _run_dask(
    todo: list[Run],
    trace_dir: str | None,
    finish: Callable[[Row], None],
    client: Any,
    workers: int,
) -> None:
    """The runs as Dask tasks, each row written as it arrives."""
    import os
    import uuid

    from distributed import Client, LocalCluster
    from distributed import as_completed as dask_completed

    own = None
    if client is None:
        n = workers if workers > 1 else (os.cpu_count() or 1)
        own = LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        )
        client = Client(own)
    # a key per call: a cluster may still hold an earlier call's erred task of a run
    call = uuid.uuid4().hex[:8]
    n = len(client.scheduler_info().get("workers", {})) or workers or 1
    try:
        futures = {
            client.submit(
                run_batch, task, trace_dir, pure=False, retries=2, key=f"runs-{task[0].hash}-{call}"
            ): task
            for task in batches(todo, n)
        }
        for fut in dask_completed(list(futures)):
            task = futures.pop(fut)
            try:
                rows = [Row.from_dict(row) for row in fut.result()]
            except KeyboardInterrupt:
                raise
            except Exception as exc:  # the task, not its runs, failed: still rows
                rows = [_lost(run, exc) for run in task]
            # the rows are the client's now: free the worker's copy, so that a worker
            # that dies later takes no finished run with it (it would run again)
            fut.release()
            for row in rows:
                finish(row)
    except KeyboardInterrupt:
        client.cancel(list(futures))
        raise
    finally:
        if own is not None:
            client.close()
            own.close()
