"""Studies: many runs over a design of the run configuration, one row each, resumable.

A study is a base run configuration (the keys of ``planar-pm simulate``:
robot, preset, controller parameters, trajectory, plant, duration) and a
design over named keys of it, written as TOML::

    name = "asctc-vs-sctc"
    [base]                                  # any key of planar-pm simulate
    preset = "paper"
    duration = 8.0
    [design]
    controllers = ["sctc", "asctc"]         # paired: every sample runs each
    replicates = 1                          # seeds per sample (run["seed"])
    seed = 2026                             # the master seed
    samples = 20                            # random samples (with [design.random])
    [design.grid]                           # cartesian product
    "plant.payload_mass" = [0.0, 1.0, 2.0]
    "controller_params.mu+controller_params.eta" = [1e-3, 1.0, 1e3]   # both at once
    [design.random]                         # one draw per sample
    "plant.mass_scale" = {dist = "uniform", low = 1.0, high = 1.3}
    "controller_params.mu" = {dist = "loguniform", low = 1e-3, high = 1e4}
    "plant.friction.coulomb" = {dist = "normal", mean = 0.5, std = 0.05}
    "trajectory.radius" = {dist = "choice", values = [0.02, 0.03]}
    "plant.inertia_perturbation" = 0.2      # every mass and inertia x (1 + U(-0.2, 0.2))
    [report]
    transient = 6.0                         # metrics also from this time on [s]

The runs are the product grid x samples x replicates x controllers; every
draw comes from ``numpy.random.default_rng([seed, grid_point, sample])``, so a run's
configuration does not depend on the order the runs execute in. Each run
is identified by the hash of its full configuration and reduces to one row
(:func:`run_one`): the varied keys, the status and message, the metrics over
the whole run and after the transient, the wall time. Rows are written one
Parquet file per finished run (atomically), so an interrupted study loses
only the runs in flight and a second ``run_study`` in the same folder runs
only what is missing; :func:`load_rows` merges them.

Execution: serial in this process (``workers=1``), local processes
(``workers=N``), a Dask ``LocalCluster`` (``dask=True``) or an existing
Dask cluster (``client=``); every run rebuilds its robots from the
configuration, so a worker needs nothing but the installed package, and the
rows are the same whichever runs them (wall times aside).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import sys
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from planar_pm._io import atomic_path, write_text
from planar_pm.errors import ConfigError, PlanarPMError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: Distributions of ``[design.random]``, with their parameters.
DISTRIBUTIONS = {
    "uniform": ("low", "high"),
    "loguniform": ("low", "high"),
    "normal": ("mean", "std"),
    "choice": ("values",),
}
#: The design key that perturbs every inertial parameter of the plant's robot.
INERTIA_KEY = "plant.inertia_perturbation"
FORMAT = "planar_pm.study/1"


@dataclass(frozen=True)
class Study:
    """A study definition (see the module docstring).

    Attributes:
        name: A name for reports.
        base: The base run configuration (dotted keys of ``planar-pm simulate``).
        controllers: Controller names; every sample runs each (paired design).
        grid: Values per key, combined as a cartesian product.
        random: A distribution per key (a dict), or a number for
            :data:`INERTIA_KEY`.
        samples: Random samples per grid point (1 without ``random``).
        replicates: Seeds per sample.
        seed: The master seed.
        transient: Metrics are also taken from this time on [s] (``None``: the
            preset's first lap, or half the run).
    """

    name: str
    base: dict[str, Any]
    controllers: tuple[str, ...] = ("ctc", "sctc", "asctc")
    grid: dict[str, list[Any]] = field(default_factory=dict)
    random: dict[str, Any] = field(default_factory=dict)
    samples: int = 1
    replicates: int = 1
    seed: int = 0
    transient: float | None = None

    def __post_init__(self) -> None:
        """Validate what needs no robot (the keys themselves are checked by :func:`configs`)."""
        from planar_pm.control import CONTROLLERS

        bad = [c for c in self.controllers if c not in CONTROLLERS]
        if bad or not self.controllers:
            raise ConfigError(
                "design.controllers",
                self.name,
                f"unknown controllers {bad}. Available: {', '.join(CONTROLLERS)}",
            )
        for key, values in self.grid.items():
            if not isinstance(values, list) or not values:
                raise ConfigError(f"design.grid.{key}", self.name, "expected a non-empty list")
        for key, spec in self.random.items():
            if key == INERTIA_KEY:
                if not isinstance(spec, (int, float)) or not 0 <= spec < 1:
                    raise ConfigError(key, self.name, "expected a relative amount in [0, 1)")
                continue
            if not isinstance(spec, dict) or spec.get("dist") not in DISTRIBUTIONS:
                raise ConfigError(
                    f"design.random.{key}",
                    self.name,
                    f"expected {{dist = ...}} with dist one of {', '.join(DISTRIBUTIONS)}",
                )
            need = DISTRIBUTIONS[spec["dist"]]
            missing = [k for k in need if k not in spec]
            if missing:
                raise ConfigError(f"design.random.{key}", self.name, f"missing {missing}")
        for name, v in (("samples", self.samples), ("replicates", self.replicates)):
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"design.{name}", self.name, "expected an integer >= 1")

    @classmethod
    def from_toml(cls, path: str | Path) -> Study:
        """Read a study file.

        Args:
            path: The study's TOML file (the module docstring shows one).

        Raises:
            ConfigError: Missing or unreadable file (a folder, no permission),
                not UTF-8, not TOML, or malformed tables.
        """
        path = Path(path)
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ConfigError("", str(path), "no such study file") from None
        except IsADirectoryError:
            raise ConfigError("", str(path), "a folder, not a study file") from None
        except OSError as exc:
            raise ConfigError("", str(path), f"cannot be read: {exc.strerror or exc}") from None
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ConfigError("", str(path), f"not valid TOML: {exc}") from None
        return cls.from_dict(data, str(path))

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "<study>") -> Study:
        """Build from the parsed mapping of a study file.

        Args:
            data: The tables ``name``, ``base``, ``design`` and ``report`` of
                a study file, as ``tomllib`` parses them.
            source: Where ``data`` comes from, for the error messages (and
                the default name: its stem).

        Raises:
            ConfigError: An unknown table or key, or a malformed value.
        """
        from planar_pm.app.config import _flatten, check_value

        unknown = sorted(set(data) - {"name", "base", "design", "report"})
        if unknown:
            raise ConfigError(
                unknown[0], source, "unknown table. Known: name, base, design, report"
            )
        base_raw = data.get("base", {})
        if not isinstance(base_raw, dict):
            raise ConfigError("base", source, "expected a table of run settings")
        base = {k: check_value(k, v, source) for k, v in _flatten(base_raw).items()}
        design = data.get("design", {})
        report = data.get("report", {})
        if not isinstance(design, dict) or not isinstance(report, dict):
            raise ConfigError("design", source, "expected tables [design] and [report]")
        known = {"controllers", "grid", "random", "samples", "replicates", "seed"}
        unknown = sorted(set(design) - known)
        if unknown:
            raise ConfigError(
                f"design.{unknown[0]}", source, f"unknown key. Known: {sorted(known)}"
            )
        grid = design.get("grid", {})
        random = design.get("random", {})
        if not isinstance(grid, dict) or not isinstance(random, dict):
            raise ConfigError("design", source, "grid and random must be tables")
        grid = {k: v for k, v in _flatten_design(grid).items()}
        random = _flatten_design(random, leaf=lambda v: isinstance(v, dict) and "dist" in v)
        for key, values in grid.items():
            if not isinstance(values, list) or not values:
                raise ConfigError(f"design.grid.{key}", source, "expected a non-empty list")
        for key, spec in random.items():
            ok = key == INERTIA_KEY or (
                isinstance(spec, dict) and spec.get("dist") in DISTRIBUTIONS
            )
            if not ok:
                raise ConfigError(
                    f"design.random.{key}",
                    source,
                    f"expected {{dist = ...}} with dist one of {', '.join(DISTRIBUTIONS)}",
                )
            missing = (
                []
                if key == INERTIA_KEY
                else [k for k in DISTRIBUTIONS[spec["dist"]] if k not in spec]
            )
            if missing:
                raise ConfigError(f"design.random.{key}", source, f"missing {missing}")
        if INERTIA_KEY in random or INERTIA_KEY in grid:
            from planar_pm.robots import KINDS

            robot = base.get("robot", "3-RRR")
            if robot not in KINDS:  # a URDF and loop file carry no parameters to perturb
                raise ConfigError(
                    INERTIA_KEY,
                    source,
                    f"perturbs a robot kind's parameters ({', '.join(KINDS)}); "
                    f"the robot {robot!r} from files has none",
                )
        for key in (*grid, *random):
            if key == INERTIA_KEY:
                continue
            example = _example(grid.get(key), random.get(key))
            parts = key.split("+")
            for i, part in enumerate(parts):  # "a+b": one value for both, or one each
                each = example[i] if len(parts) > 1 and isinstance(example, list) else example
                check_value(part, each, source)
        controllers = design.get("controllers", ["ctc", "sctc", "asctc"])
        if not isinstance(controllers, list) or not all(isinstance(c, str) for c in controllers):
            raise ConfigError(
                "design.controllers", source, f"expected a list of names, got {controllers!r}"
            )
        seed = design.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ConfigError("design.seed", source, f"expected an integer >= 0, got {seed!r}")
        transient = report.get("transient")
        if transient is not None and (
            isinstance(transient, bool)
            or not isinstance(transient, (int, float))
            or not (math.isfinite(transient) and transient >= 0)
        ):
            raise ConfigError(
                "report.transient", source, f"expected a time >= 0 [s], got {transient!r}"
            )
        name = data.get("name", Path(source).stem)
        if not isinstance(name, str):
            raise ConfigError("name", source, f"expected a string, got {name!r}")
        return cls(
            name=name,
            base=base,
            controllers=tuple(controllers),
            grid=grid,
            random=random,
            samples=design.get("samples", 1 if not random else 10),
            replicates=design.get("replicates", 1),
            seed=seed,
            transient=None if transient is None else float(transient),
        )

    def to_json(self) -> str:
        """The definition as canonical JSON (what identifies a study's folder)."""
        return json.dumps(
            {
                "format": FORMAT,
                "name": self.name,
                "base": self.base,
                "controllers": list(self.controllers),
                "grid": self.grid,
                "random": self.random,
                "samples": self.samples,
                "replicates": self.replicates,
                "seed": self.seed,
                "transient": self.transient,
            },
            sort_keys=True,
        )


def _flatten_design(
    table: dict[str, Any], prefix: str = "", leaf: Callable[[Any], bool] | None = None
) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and not (leaf is not None and leaf(v)):
            out.update(_flatten_design(v, key + ".", leaf))
        else:
            out[key] = v
    return out


def _example(grid_values: Any, spec: Any) -> Any:
    """A value of the key's type, to check the key against the configuration schema."""
    if grid_values is not None:
        return grid_values[0]
    if spec["dist"] == "choice":
        return spec["values"][0]
    return float(spec.get("low", spec.get("mean", 0.0)))


# -- the runs -------------------------------------------------------------------------------


def _draw(spec: Any, rng: np.random.Generator) -> Any:
    d = spec["dist"]
    if d == "uniform":
        return float(rng.uniform(spec["low"], spec["high"]))
    if d == "loguniform":
        return float(math.exp(rng.uniform(math.log(spec["low"]), math.log(spec["high"]))))
    if d == "normal":
        return float(rng.normal(spec["mean"], spec["std"]))
    values = spec["values"]
    return values[int(rng.integers(len(values)))]


def configs(study: Study) -> list[dict[str, Any]]:
    """Every run of ``study``: its full configuration, varied keys and hash, in a fixed order.

    Each entry has ``settings`` (the run configuration), ``varied`` (the
    design's keys and values), ``controller``, ``sample``, ``replicate``,
    ``seed`` and ``hash`` (of everything that defines the run).

    Args:
        study: The definition.
    """
    from planar_pm.control import controller_parameters

    keys = list(study.grid)
    points = list(itertools.product(*(study.grid[k] for k in keys))) or [()]
    out = []
    for gi, point in enumerate(points):
        for sample in range(study.samples):
            rng = np.random.default_rng([study.seed, gi, sample])
            varied: dict[str, Any] = dict(zip(keys, point))
            for key in sorted(study.random):
                spec = study.random[key]
                if key == INERTIA_KEY:
                    varied[key] = float(spec)
                    varied["inertia_seed"] = int(rng.integers(2**31))
                else:
                    varied[key] = _draw(spec, rng)
            for rep in range(study.replicates):
                seed = int(np.random.default_rng([study.seed, gi, sample, rep]).integers(2**31))
                for controller in study.controllers:
                    own = set(controller_parameters(controller))
                    settings = {**study.base, **_expand(varied)}
                    settings.pop(INERTIA_KEY, None)
                    # a paired design varies one law's parameters: the others ignore them
                    for k in [k for k in settings if k.startswith("controller_params.")]:
                        if k.split(".", 1)[1] not in own:
                            del settings[k]
                    settings["controller"] = controller
                    run = {
                        "settings": settings,
                        "varied": varied,
                        "controller": controller,
                        "grid_point": gi,
                        "sample": sample,
                        "replicate": rep,
                        "seed": seed,
                        "transient": study.transient,
                    }
                    blob = json.dumps(run, sort_keys=True, default=float)
                    run["hash"] = hashlib.sha256(blob.encode()).hexdigest()[:16]
                    out.append(run)
    return out


def _expand(varied: dict[str, Any]) -> dict[str, Any]:
    """The run settings of the varied keys: ``"a+b" = v`` sets both (v, or v[i] for each)."""
    out: dict[str, Any] = {}
    for key, value in varied.items():
        if "." not in key:
            continue
        parts = key.split("+")
        if len(parts) == 1:
            out[key] = value
        elif isinstance(value, list) and len(value) == len(parts):
            out.update(zip(parts, value))
        else:
            out.update({k: value for k in parts})
    return out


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


def run_one(run: dict[str, Any], trace_dir: str | None = None) -> dict[str, Any]:
    """Simulate one run of :func:`configs` and reduce it to a row (never raises a run's fault).

    Args:
        run: One entry of :func:`configs`.
        trace_dir: A folder to save the run's full record in, as
            ``<hash>.npz``; ``None`` saves nothing.

    Returns:
        The row, a dict of ``hash``, ``controller``, ``grid_point``,
        ``sample``, ``replicate``, ``seed``, the varied keys (as ``x:<key>``),
        ``status`` (``completed``, ``failed``, ``interrupted``), ``message``,
        the metrics and ``wall_time`` [s].
    """
    from planar_pm.app import config, experiments
    from planar_pm.errors import SimulationError

    t0 = time.perf_counter()
    row: dict[str, Any] = {
        "hash": run["hash"],
        "controller": run["controller"],
        "grid_point": run["grid_point"],
        "sample": run["sample"],
        "replicate": run["replicate"],
        "seed": run["seed"],
        **{f"x:{k}": v for k, v in run["varied"].items()},
    }
    result: Any = None
    p: Any = None
    try:
        p, controller = config.build(dict(run["settings"]))
        rel = run["varied"].get(INERTIA_KEY)
        if rel:
            p = replace(
                p, plant_params=_perturb_inertia(p.plant_params, rel, run["varied"]["inertia_seed"])
            )
        results = experiments.run(p, [controller], progress=False)
        result = results[controller]
        row["status"], row["message"] = result.status, result.message
    except SimulationError as exc:
        result = exc.result
        row["status"], row["message"] = "failed", str(exc)
    except PlanarPMError as exc:
        row["status"], row["message"] = "failed", str(exc)
    if result is not None and p is not None and len(result) > 1:
        row.update(_metrics(result, run["transient"], p))
        if trace_dir is not None:
            result.save(Path(trace_dir) / f"{run['hash']}.npz")
    row["wall_time"] = time.perf_counter() - t0
    return row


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


# -- a study in a folder ----------------------------------------------------------------------


def _write_row(out: Path, row: dict[str, Any]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pylist([{k: _plain(v) for k, v in row.items()}])
    # a lost task's row is kept as <hash>.lost.parquet: shown, but run again on resume
    lost = out / "runs" / f"{row['hash']}.lost.parquet"
    path = lost if row.get("lost") else out / "runs" / f"{row['hash']}.parquet"
    with atomic_path(path, suffix=".parquet") as tmp:
        pq.write_table(table, tmp)
    if path != lost:
        lost.unlink(missing_ok=True)


def _plain(v: Any) -> Any:
    if isinstance(v, (list, dict, tuple)):
        return json.dumps(v)
    return v


def done_hashes(out: str | Path) -> set[str]:
    """The runs already written in a study folder (a lost task's row is not done).

    Args:
        out: The study folder.

    Returns:
        The hashes of the finished runs (the stems of ``runs/<hash>.parquet``).
    """
    return {p.stem for p in (Path(out) / "runs").glob("*.parquet") if "." not in p.stem}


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
    if out.exists() and not out.is_dir():
        raise ConfigError("out", str(out), "an existing file, not a folder")
    defn = out / "study.json"
    text = study.to_json()
    if defn.is_file() and _read_text(defn, out) != text:
        if not force:
            raise ConfigError(
                "out",
                str(out),
                "holds another study (its study.json differs): use a new folder or force",
            )
        for old in (out / "runs").glob("*.parquet"):
            old.unlink()
    write_text(defn, text)
    runs = configs(study)
    done = done_hashes(out)
    todo = [r for r in runs if r["hash"] not in done]
    trace_dir = str(out / "traces") if traces else None
    if trace_dir is not None:
        Path(trace_dir).mkdir(parents=True, exist_ok=True)
    counts = {"total": len(runs), "skipped": len(runs) - len(todo), "run": 0, "failed": 0}
    if progress is not None:
        progress(counts["skipped"], counts["total"], 0)

    def finish(row: dict[str, Any]) -> None:
        _write_row(out, row)
        counts["run"] += 1
        counts["failed"] += row["status"] != "completed"
        if progress is not None:
            progress(counts["run"] + counts["skipped"], counts["total"], counts["failed"])

    if client is not None or dask:
        _run_dask(todo, trace_dir, finish, client, workers)
    elif workers <= 1:
        for run in todo:
            finish(run_one(run, trace_dir))
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = [pool.submit(run_one, run, trace_dir) for run in todo]
            try:
                for fut in as_completed(futures):
                    finish(fut.result())
            except KeyboardInterrupt:
                for fut in futures:
                    fut.cancel()
                raise
    return counts


def _lost(run: dict[str, Any], exc: BaseException) -> dict[str, Any]:
    """The row of a run whose task kept failing (a worker lost twice, say)."""
    return {
        "hash": run["hash"],
        "controller": run["controller"],
        "grid_point": run["grid_point"],
        "sample": run["sample"],
        "replicate": run["replicate"],
        "seed": run["seed"],
        **{f"x:{k}": v for k, v in run["varied"].items()},
        "status": "failed",
        "message": f"task failed: {type(exc).__name__}: {exc}",
        "wall_time": float("nan"),
        "lost": True,
    }


def _run_dask(
    todo: list[dict[str, Any]],
    trace_dir: str | None,
    finish: Callable[[dict[str, Any]], None],
    client: Any,
    workers: int,
) -> None:
    """The runs as Dask tasks, each row written as it arrives."""
    import os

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
    import uuid

    # a key per call: a cluster may still hold an earlier call's erred task of a run
    call = uuid.uuid4().hex[:8]
    try:
        futures = {
            client.submit(
                run_one, run, trace_dir, pure=False, retries=2, key=f"run-{run['hash']}-{call}"
            ): run
            for run in todo
        }
        for fut in dask_completed(list(futures)):
            run = futures.pop(fut)
            try:
                row = fut.result()
            except KeyboardInterrupt:
                raise
            except Exception as exc:  # the task, not the run, failed: still a row
                row = _lost(run, exc)
            # the row is the client's now: free the worker's copy, so that a worker
            # that dies later takes no finished run with it (it would run again)
            fut.release()
            finish(row)
    except KeyboardInterrupt:
        client.cancel(list(futures))
        raise
    finally:
        if own is not None:
            client.close()
            own.close()


def _read_text(path: Path, out: Path) -> str:
    """A study folder's text file (``study.json``); :class:`ConfigError` if it cannot be read."""
    try:
        return path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(
            "out", str(out), f"{path.name} cannot be read: {exc.strerror or exc}"
        ) from None
    except UnicodeDecodeError as exc:
        raise ConfigError("out", str(out), f"{path.name} is not UTF-8 text: {exc}") from None


def _definition(out: Path) -> dict[str, Any] | None:
    """The study folder's ``study.json`` as a dict, ``None`` without one.

    Raises:
        ConfigError: A ``study.json`` that cannot be read, is not JSON, or is
            not a JSON object.
    """
    defn = out / "study.json"
    if not defn.is_file():
        return None
    try:
        data = json.loads(_read_text(defn, out))
    except json.JSONDecodeError as exc:
        raise ConfigError("out", str(out), f"study.json is not valid JSON: {exc}") from None
    if not isinstance(data, dict):
        raise ConfigError("out", str(out), "study.json is not a study definition (an object)")
    return data


def _read_row(path: Path, out: Path) -> dict[str, Any]:
    """One run's row (``runs/<hash>.parquet``); :class:`ConfigError` if it is not one."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        rows = pq.read_table(path).to_pylist()
    except (OSError, pa.ArrowException) as exc:
        raise ConfigError(
            "out", str(out), f"runs/{path.name} is not a readable row: {exc}"
        ) from None
    if len(rows) != 1 or not isinstance(rows[0].get("hash"), str):
        raise ConfigError("out", str(out), f"runs/{path.name} is not one run's row")
    return rows[0]


def load_rows(out: str | Path) -> list[dict[str, Any]]:
    """Every row of a study folder, in the order of the study's runs.

    A finished row replaces the lost-task row of the same run.

    Args:
        out: The study folder.

    Raises:
        ConfigError: A ``study.json`` or a row file that cannot be read or
            is not what the study wrote.
    """
    out = Path(out)
    rows: dict[str, dict[str, Any]] = {}
    for p in sorted((out / "runs").glob("*.parquet"), key=lambda p: -len(p.name)):
        row = _read_row(p, out)
        rows[row["hash"]] = row  # a finished row replaces a lost one (sorted after it)
    order = {}
    data = _definition(out)
    if data is not None:
        try:
            study = Study(
                name=data["name"],
                base=data["base"],
                controllers=tuple(data["controllers"]),
                grid=data["grid"],
                random=data["random"],
                samples=data["samples"],
                replicates=data["replicates"],
                seed=data["seed"],
                transient=data["transient"],
            )
            runs = configs(study)
        except (KeyError, TypeError, ValueError) as exc:
            if isinstance(exc, ConfigError):
                raise ConfigError("out", str(out), f"study.json: {exc}") from None
            raise ConfigError(
                "out", str(out), f"study.json is not a study definition ({exc!r})"
            ) from None
        order = {r["hash"]: i for i, r in enumerate(runs)}
    return sorted(rows.values(), key=lambda r: order.get(r["hash"], len(order)))


def metric_unit(metric: str, base: dict[str, Any] | None = None) -> str:
    """The unit of a metric of :func:`run_one` for the study's robot.

    Args:
        metric: A row's metric column (``late_joint_rms``, ``xy_max``, ...).
        base: The study's base configuration (its ``robot``, default the
            3-RRR; a robot from files: ``robot`` and ``loops`` paths).

    Returns:
        ``"rad"``, ``"m"``, ``"N m"``, ``"N"``, ``"J"`` or ``"s"``; for a
        joint metric of a robot with both kinds of actuator, or one that
        cannot be loaded, ``"rad or m"`` (``"N m or N"`` for ``tau_max``).
    """
    name = metric.removeprefix("late_")
    if name.startswith(("xy_",)):
        return "m"
    if name in ("energy",):
        return "J"
    if name in ("t_end", "wall_time"):
        return "s"
    if not name.startswith(("joint", "sync", "tau_")):
        return ""
    try:
        from planar_pm.robots import load_robot

        spec = dict(base or {})
        robot = load_robot(spec.get("robot", "3-RRR"), loops=spec.get("loops"))
        units = set(robot.effort_units if name.startswith("tau_") else robot.actuated_units)
    except PlanarPMError:
        units = set()
    if len(units) == 1:
        return units.pop()
    return "N m or N" if name.startswith("tau_") else "rad or m"


def report(out: str | Path, metric: str = "late_joint_rms") -> str:
    """``results.parquet`` (every row) and ``summary.md`` (percentiles per controller).

    Args:
        out: The study folder; both files are written into it.
        metric: The metric column to summarise (a metric of :func:`run_one`,
            e.g. ``late_joint_rms``, ``xy_max``).

    Returns:
        The markdown summary.

    Raises:
        ConfigError: The folder holds no finished run.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = Path(out)
    rows = load_rows(out)
    if not rows:
        raise ConfigError("out", str(out), "no finished runs in this folder")
    with atomic_path(out / "results.parquet", suffix=".parquet") as tmp:
        # every column of every row (from_pylist alone takes the first row's)
        columns = list(dict.fromkeys(k for r in rows for k in r))
        pq.write_table(pa.Table.from_pylist([{k: r.get(k) for k in columns} for r in rows]), tmp)
    data = _definition(out) or {}  # the study's own name; the folder's for rows alone
    unit = metric_unit(metric, data.get("base"))
    column = f"{metric} [{unit}]" if unit else metric
    lines = [
        f"# Study {data.get('name') or out.name}: {len(rows)} runs",
        "",
        f"| controller | runs | failed | median {column} | p10 | p90 |",
        "|---|---|---|---|---|---|",
    ]
    for c in dict.fromkeys(r["controller"] for r in rows):
        mine = [r for r in rows if r["controller"] == c]
        vals = np.array([r.get(metric) for r in mine if r.get(metric) is not None], dtype=float)
        failed = sum(r["status"] != "completed" for r in mine)
        if vals.size:
            p10, med, p90 = np.percentile(vals, [10, 50, 90])
            stats = f"{med:.4g} | {p10:.4g} | {p90:.4g}"
        else:
            stats = "- | - | -"
        lines.append(f"| {c.upper()} | {len(mine)} | {failed} | {stats} |")
    lines += _paired(rows, metric)
    text = "\n".join(lines) + "\n"
    write_text(out / "summary.md", text)
    return text


def _paired_ratios(rows: list[dict[str, Any]], metric: str) -> dict[str, np.ndarray]:
    """Each later controller's metric over the first's, on the same samples."""
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    by = {
        (r["controller"], r["grid_point"], r["sample"], r["replicate"]): r[metric]
        for r in rows
        if r.get(metric) is not None and np.isfinite(r[metric])
    }
    first = controllers[0]
    out = {}
    for c in controllers[1:]:
        pairs = [(v, by.get((first,) + k[1:])) for k, v in by.items() if k[0] == c]
        ratios = np.array([a / b for a, b in pairs if b is not None and b > 0])
        if ratios.size:
            out[c] = ratios
    return out


def _paired(rows: list[dict[str, Any]], metric: str) -> list[str]:
    """Each controller against the first on the same samples: ratio and sign test."""
    from scipy.stats import binomtest

    first = rows[0]["controller"]
    lines: list[str] = []
    for c, ratios in _paired_ratios(rows, metric).items():
        if not lines:
            lines = [
                "",
                f"Paired, on the same samples: {metric} of each controller / {first.upper()}'s",
                "",
                "| controller | pairs | median ratio | p10 | p90 | better in | sign test p |",
                "|---|---|---|---|---|---|---|",
            ]
        wins = int(np.sum(ratios < 1.0))
        ties = int(np.sum(ratios == 1.0))
        n = ratios.size - ties
        p = binomtest(wins, n).pvalue if n else float("nan")
        p10, med, p90 = np.percentile(ratios, [10, 50, 90])
        lines.append(
            f"| {c.upper()} | {ratios.size} | {med:.3f} | {p10:.3f} | {p90:.3f} "
            f"| {wins}/{ratios.size} | {p:.2g} |"
        )
    return lines


def plots(out: str | Path, metric: str = "late_joint_rms") -> list[Path]:
    """The report's figures, PNG, in ``out``: what a person would rather look at than read.

    * ``box_<metric>.png``: the metric per controller (box plot, all runs);
    * ``heatmap_<metric>.png``: for a grid of two keys, the ratio of the
      last controller's median metric to the first's over them (e.g. ASCTC /
      SCTC); with a third key, one panel per value of it;
    * ``vs_<key>_<metric>.png``: for one swept key, the metric against it per
      controller, the spread of its samples and replicates as a band.

    Args:
        out: The study folder; the figures are written into it.
        metric: The metric column to plot (as :func:`report`).

    Returns:
        The files written.

    Raises:
        ConfigError: No finished run has ``metric``.
    """
    from planar_pm.viz.figures import COLORS, LABELS, _plt, save

    plt = _plt()
    out = Path(out)
    rows = [r for r in load_rows(out) if r.get(metric) is not None]
    if not rows:
        raise ConfigError("out", str(out), f"no finished run has the metric {metric!r}")
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    definition = _definition(out)
    unit = metric_unit(metric, None if definition is None else definition.get("base"))
    label = f"{metric} [{unit}]" if unit else metric
    written = []
    ratios = _paired_ratios(rows, metric)
    fig, axes = plt.subplots(1, 2 if ratios else 1, figsize=(10.0 if ratios else 6.0, 4.0))
    axes = np.atleast_1d(axes)
    ax = axes[0]
    data = [[r[metric] for r in rows if r["controller"] == c] for c in controllers]
    box = ax.boxplot(data, patch_artist=True)
    ax.set_xticks(range(1, len(controllers) + 1), [LABELS.get(c, c) for c in controllers])
    for patch, c in zip(box["boxes"], controllers):
        patch.set_facecolor(COLORS.get(c, "tab:gray"))
        patch.set_alpha(0.5)
    ax.set_ylabel(label)
    ax.set_title(f"{metric} per controller, {len(rows)} runs", fontsize=10)
    ax.grid(alpha=0.3)
    if ratios:
        ax = axes[1]
        box = ax.boxplot(list(ratios.values()), patch_artist=True)
        ax.set_xticks(range(1, len(ratios) + 1), [LABELS.get(c, c) for c in ratios])
        for patch, c in zip(box["boxes"], ratios):
            patch.set_facecolor(COLORS.get(c, "tab:gray"))
            patch.set_alpha(0.5)
        ax.axhline(1.0, color="k", lw=0.8, ls="--")
        first = controllers[0]
        ax.set_ylabel(f"{metric} / {LABELS.get(first, first)}'s, same sample")
        ax.set_title(
            f"paired: each controller / {LABELS.get(first, first)} (< 1: better)", fontsize=10
        )
        ax.grid(alpha=0.3)
    fig.tight_layout()
    written.append(save(fig, out / f"box_{metric}.png"))
    keys = [k for k in rows[0] if k.startswith("x:")]
    if definition is not None:  # the grid's keys: random draws are not axes of a heatmap
        grid = definition.get("grid", {})
        keys = [k for k in keys if k[2:] in grid]
    swept = [k for k in keys if 1 < len({json.dumps(r.get(k)) for r in rows}) <= 50]
    if len(swept) in (2, 3) and len(controllers) >= 2:
        kx, ky = swept[:2]
        kf = swept[2] if len(swept) == 3 else None  # a third key: one panel per value
        xs = sorted({r[kx] for r in rows})
        ys = sorted({r[ky] for r in rows})
        fs = sorted({r[kf] for r in rows}) if kf else [None]

        def grid_of(c: str, f: Any) -> np.ndarray:
            g = np.full((len(ys), len(xs)), np.nan)
            for i, y in enumerate(ys):
                for j, x in enumerate(xs):
                    v = [
                        r[metric]
                        for r in rows
                        if r["controller"] == c
                        and r[kx] == x
                        and r[ky] == y
                        and (kf is None or r[kf] == f)
                    ]
                    if v:
                        g[i, j] = float(np.median(v))
            return g

        first, last = controllers[0], controllers[-1]
        fig, axes = plt.subplots(
            1,
            len(fs),
            figsize=(1.5 + 6.0 * len(fs), 5.0),
            sharey=True,
            squeeze=False,
            layout="constrained",
        )
        for ax, f in zip(axes[0], fs):
            ratio = grid_of(last, f) / grid_of(first, f)
            im = ax.imshow(ratio, origin="lower", cmap="RdBu_r", vmin=0.0, vmax=2.0, aspect="auto")
            ax.set_xticks(range(len(xs)), [_label(x) for x in xs], rotation=45)
            ax.set_yticks(range(len(ys)), [_label(y) for y in ys])
            for i in range(len(ys)):
                for j in range(len(xs)):
                    if np.isfinite(ratio[i, j]):
                        ax.text(j, i, f"{ratio[i, j]:.2f}", ha="center", va="center", fontsize=7)
            ax.set_xlabel(kx[2:])
            if kf is not None:
                ax.set_title(f"{kf[2:]} = {_label(f)}", fontsize=10)
        axes[0][0].set_ylabel(ky[2:])
        fig.colorbar(im, ax=list(axes[0]), label=f"{last.upper()} / {first.upper()}")
        fig.suptitle(f"{metric}: {last.upper()} / {first.upper()} (< 1: {last.upper()} better)")
        written.append(save(fig, out / f"heatmap_{metric}.png"))
    elif len(swept) == 1:
        k = swept[0]
        xs = sorted({r[k] for r in rows})
        fig, ax = plt.subplots(figsize=(6.5, 4.0))
        for c in controllers:
            vals = [[r[metric] for r in rows if r["controller"] == c and r[k] == x] for x in xs]
            med = [np.median(v) if v else np.nan for v in vals]
            lo = [np.min(v) if v else np.nan for v in vals]
            hi = [np.max(v) if v else np.nan for v in vals]
            color = COLORS.get(c, None)
            ax.plot(xs, med, "o-", color=color, label=LABELS.get(c, c))
            ax.fill_between(xs, lo, hi, color=color, alpha=0.2)
        ax.set_xlabel(k[2:])
        ax.set_ylabel(label)
        ax.legend()
        ax.grid(alpha=0.3)
        fig.tight_layout()
        written.append(save(fig, out / f"vs_{k[2:]}_{metric}.png"))
    return written


def _label(v: Any) -> str:
    return f"{v:.3g}" if isinstance(v, (int, float)) else str(v)


def study_rows_equal(a: Iterable[dict[str, Any]], b: Iterable[dict[str, Any]]) -> bool:
    """Whether two lists of rows are identical but for their wall times.

    Args:
        a: Rows (as :func:`load_rows` returns them).
        b: Rows to compare with, in the same order.
    """
    strip = [{k: v for k, v in r.items() if k != "wall_time"} for r in a]
    other = [{k: v for k, v in r.items() if k != "wall_time"} for r in b]
    return strip == other


__all__ = [
    "DISTRIBUTIONS",
    "INERTIA_KEY",
    "Study",
    "configs",
    "done_hashes",
    "plots",
    "load_rows",
    "report",
    "run_one",
    "run_study",
    "study_rows_equal",
]
