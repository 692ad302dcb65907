"""One run of a study: simulate a run of the design and reduce it to its row.

:func:`run_one` builds the run's plant and controller from its configuration
(nothing else: a worker needs only the installed package), perturbs the
plant's inertial parameters when the design asks for it (:data:`INERTIA_KEY
<planar_pm.study.design.INERTIA_KEY>`), simulates, and returns the row: a
run's fault (an unreachable start, a failed simulation) is a row with status
``failed``, never an exception.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from planar_pm.errors import ConfigError, PlanarPMError
from planar_pm.study.design import INERTIA_KEY
from planar_pm.study.records import Row, Run


def simulate(run: Run, trace_dir: str | None = None) -> Row:
    """Simulate one run and reduce it to its row (never raises a run's fault).

    Args:
        run: A run of :func:`planar_pm.study.design.runs`.
        trace_dir: A folder to save the run's full record in, as
            ``<hash>.npz``; ``None`` saves nothing.

    Returns:
        The run's row, with its status (``completed``, ``failed`` or
        ``interrupted``), message, metrics (when the run took a step) and
        wall time [s].
    """
    from planar_pm.app import experiments
    from planar_pm.errors import SimulationError

    t0 = time.perf_counter()
    result: Any = None
    p: Any = None
    try:
        p, controller = _preset(run)
        results = experiments.run(p, [controller], progress=False)
        result = results[controller]
        status, message = result.status, result.message
    except SimulationError as exc:
        result = exc.result
        status, message = "failed", str(exc)
    except PlanarPMError as exc:
        status, message = "failed", str(exc)
    metrics: dict[str, float] = {}
    if result is not None and p is not None and len(result) > 1:
        metrics = _metrics(result, run.transient, p)
        if trace_dir is not None:
            result.save(Path(trace_dir) / f"{run.hash}.npz")
    return Row.of(run, status, message, metrics, wall_time=time.perf_counter() - t0)


def _preset(run: Run) -> tuple[Any, str]:
    """The run's preset (its plant's inertias perturbed when the design asks) and controller."""
    from planar_pm.app import config

    p, controller = config.build(dict(run.settings))
    rel = run.varied.get(INERTIA_KEY)
    if rel:
        p = replace(
            p, plant_params=_perturb_inertia(p.plant_params, rel, run.varied["inertia_seed"])
        )
    return p, controller


def simulate_batch(
    runs: Sequence[Run], trace_dir: str | None = None, threads: int = 1
) -> list[Row]:
    """Simulate several runs at once and reduce each to its row (never raises a run's fault).

    The rows equal :func:`simulate`'s, wall times aside: the same runs, set up
    one after another (robots built once for the runs that share them, and
    a reference tabulated once for the runs on the same path), then
    run together by :func:`planar_pm.simulate_many`'s machinery, the built-in
    controllers' in C++ on ``threads`` threads, any other in turn.

    Args:
        runs: Runs of :func:`planar_pm.study.design.runs`.
        trace_dir: A folder to save each run's full record in, as
            ``<hash>.npz``; ``None`` saves nothing.
        threads: Threads for the compiled runs (``0``: one per core).

    Returns:
        One row per run, in order; a run's wall time is its set-up and its
        share of the batch's loop.
    """
    from planar_pm.app import experiments
    from planar_pm.sim.simulation import _execute_many, _prepare

    rows: list[Row | None] = [None] * len(runs)
    prepared, owners = [], []
    cache: dict[Any, Any] = {}
    memo: dict[Any, Any] = {}  # reference tables: the runs on one path share one
    for i, run in enumerate(runs):
        t0 = time.perf_counter()
        try:
            p, controller = _preset(run)
            a = experiments.run_arguments(p, controller, experiments._robots(p, cache))
            prepared.append(
                _prepare(
                    a["plant"], a["controller"], a["reference"], a["duration"], a["X0"], None,
                    a["sim_dt"], False, a["meta"], memo,
                )
            )  # fmt: skip
            owners.append((i, p, time.perf_counter() - t0))
        except PlanarPMError as exc:
            rows[i] = Row.of(run, "failed", str(exc), {}, wall_time=time.perf_counter() - t0)
    results = _execute_many(prepared, threads)
    for (i, p, setup), result in zip(owners, results):
        run = runs[i]
        message = result.message
        if result.status == "failed":  # as simulate's SimulationError says it
            message = f"simulation stopped at t = {len(result) * p.dt:.6g} s: {message}"
        metrics: dict[str, float] = {}
        if len(result) > 1:
            metrics = _metrics(result, run.transient, p)
            if trace_dir is not None:
                result.save(Path(trace_dir) / f"{run.hash}.npz")
        wall = setup + float(result.meta.get("wall_time", 0.0))
        rows[i] = Row.of(run, result.status, message, metrics, wall_time=wall)
    return rows  # type: ignore[return-value]


def run_batch(
    runs: Sequence[Mapping[str, Any] | Run], trace_dir: str | None = None
) -> list[dict[str, Any]]:
    """:func:`simulate_batch` of runs given as dicts (a task of the study back ends).

    Args:
        runs: Entries of :func:`planar_pm.study.design.configs` (or
            :class:`~planar_pm.study.records.Run` objects).
        trace_dir: A folder to save each run's full record in, as
            ``<hash>.npz``; ``None`` saves nothing.

    Returns:
        One row per run, as :func:`run_one`'s dicts.

    Raises:
        ConfigError: An entry is not a run.
    """
    records = [r if isinstance(r, Run) else Run.from_dict(r) for r in runs]
    return [row.to_dict() for row in simulate_batch(records, trace_dir)]


def run_one(run: Mapping[str, Any] | Run, trace_dir: str | None = None) -> dict[str, Any]:
    """Simulate one run of :func:`planar_pm.study.design.configs` and reduce it to a row.

    A run's fault is a row, never an exception (:func:`simulate`, whose row
    this is as a dict).

    Args:
        run: One entry of :func:`planar_pm.study.design.configs` (or a
            :class:`~planar_pm.study.records.Run`).
        trace_dir: A folder to save the run's full record in, as
            ``<hash>.npz``; ``None`` saves nothing.

    Returns:
        The row, a dict of ``hash``, ``controller``, ``grid_point``,
        ``sample``, ``replicate``, ``seed``, the varied keys (as ``x:<key>``),
        ``status`` (``completed``, ``failed``, ``interrupted``), ``message``,
        the metrics and ``wall_time`` [s]
        (:meth:`planar_pm.study.records.Row.to_dict`).

    Raises:
        ConfigError: ``run`` is not a run (a key missing or of the wrong type).
    """
    record = run if isinstance(run, Run) else Run.from_dict(run)
    return simulate(record, trace_dir).to_dict()


def _perturb_inertia(params: Any, rel: float, seed: int) -> Any:
    """Every mass and inertia of a kind's parameters times ``1 + U(-rel, rel)``, seeded."""
    import dataclasses
    import re

    if params is None or not dataclasses.is_dataclass(params) or isinstance(params, type):
        # a robot from files: no parameters (the study file's check refuses it first)
        raise ConfigError(INERTIA_KEY, str(rel), "the plant's robot has no parameters to perturb")
    rng = np.random.default_rng(seed)
    changes: dict[str, Any] = {}
    for f in dataclasses.fields(params):
        if not re.fullmatch(r"(m\d|mp|I\d|Ip)", f.name) and not re.search("mass|inertia", f.name):
            continue
        v = getattr(params, f.name)
        if isinstance(v, tuple):
            changes[f.name] = tuple(float(x * (1 + rng.uniform(-rel, rel))) for x in v)
        else:
            changes[f.name] = float(v * (1 + rng.uniform(-rel, rel)))
    return dataclasses.replace(params, **changes)


def _metrics(result: Any, transient: float | None, preset: Any) -> dict[str, float]:
    """The numbers of one run: errors whole and after the transient, efforts, energy."""
    out: dict[str, float] = {}
    t_from = transient if transient is not None else min(preset.period, 0.5 * preset.duration)
    for label, t in (("", 0.0), ("late_", t_from)):
        k = result.t >= t - 1e-12
        if not k.any():
            continue
        e, ex = result.e[k], result.X_error[k]
        for i in range(e.shape[1]):
            out[f"{label}joint{i + 1}_rms"] = float(np.sqrt(np.mean(e[:, i] ** 2)))
            out[f"{label}joint{i + 1}_max"] = float(np.abs(e[:, i]).max())
        out[f"{label}joint_rms"] = float(np.sqrt(np.mean(e**2)))
        out[f"{label}xy_rms"] = float(np.sqrt(np.mean(ex[:, :2] ** 2)))
        out[f"{label}xy_max"] = float(np.abs(ex[:, :2]).max())
        out[f"{label}sync_rms"] = float(np.sqrt(np.mean(result.sync[k] ** 2)))
    dt = float(result.meta.get("dt", 1e-3))
    out["tau_max"] = float(np.abs(result.tau).max())
    out["energy"] = float(np.abs(result.tau * result.qd_a).sum() * dt)  # control effort [J]
    out["t_end"] = float(result.t[-1])
    return out
