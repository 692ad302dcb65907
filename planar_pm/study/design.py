"""A study's definition and design: the study, read from TOML or a dict, and its runs.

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

The runs (:func:`runs`, as dicts :func:`configs`) are the product grid x
samples x replicates x controllers; every draw comes from
``numpy.random.default_rng([seed, grid_point, sample])``, so a run's
configuration does not depend on the order the runs execute in, and each
run is identified by the hash of its full configuration
(:class:`planar_pm.study.records.Run`).
"""

from __future__ import annotations

import itertools
import json
import math
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planar_pm.errors import ConfigError
from planar_pm.study.records import Run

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
#: The format of a study folder's ``study.json`` (its ``format`` key).
FORMAT = "planar_pm.study/1"


@dataclass(frozen=True)
class Study:
    """A study definition (see the module docstring and :func:`runs`).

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
        """Validate what needs no robot (:meth:`from_dict` checks the keys themselves)."""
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
            from planar_pm.robots import DEFAULT_KIND, KINDS

            robot = base.get("robot", DEFAULT_KIND)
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

    @classmethod
    def from_definition(cls, data: Mapping[str, Any], source: str = "study.json") -> Study:
        """The study of a folder's ``study.json``: the object :meth:`to_json` writes.

        Args:
            data: The parsed object (its ``format`` key is not read).
            source: Where ``data`` comes from, for the error messages.

        Raises:
            ConfigError: A key is missing or of the wrong type, or a value
                that :class:`Study` refuses.
        """
        if not isinstance(data, Mapping):
            raise ConfigError("", source, f"expected an object, got {data!r}")
        kinds: dict[str, tuple[tuple[type, ...], str]] = {
            "name": ((str,), "a string"),
            "base": ((dict,), "an object"),
            "controllers": ((list,), "a list"),
            "grid": ((dict,), "an object"),
            "random": ((dict,), "an object"),
            "samples": ((int,), "an integer"),
            "replicates": ((int,), "an integer"),
            "seed": ((int,), "an integer"),
            "transient": ((int, float, type(None)), "a time [s] or null"),
        }
        for key, (allowed, what) in kinds.items():
            if key not in data:
                raise ConfigError(key, source, "missing")
            value = data[key]
            if isinstance(value, bool) or not isinstance(value, allowed):
                raise ConfigError(key, source, f"expected {what}, got {value!r}")
        return cls(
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


def runs(study: Study) -> list[Run]:
    """Every run of ``study``, in a fixed order: grid point, sample, replicate, controller.

    A run's settings are the base configuration with the varied keys set
    (``"a+b" = v`` sets both); a controller's run leaves out the
    ``controller_params`` of the design that are not its own (a paired
    design may vary one law's parameters only).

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
                    out.append(
                        Run.create(
                            settings=settings,
                            varied=varied,
                            controller=controller,
                            grid_point=gi,
                            sample=sample,
                            replicate=rep,
                            seed=seed,
                            transient=study.transient,
                        )
                    )
    return out


def configs(study: Study) -> list[dict[str, Any]]:
    """Every run of ``study``: its full configuration, varied keys and hash, in a fixed order.

    The runs of :func:`runs` as dicts (:meth:`planar_pm.study.records.Run.to_dict`):
    each has ``settings`` (the run configuration), ``varied`` (the design's
    keys and values), ``controller``, ``grid_point``, ``sample``,
    ``replicate``, ``seed``, ``transient`` and ``hash`` (of everything that
    defines the run).

    Args:
        study: The definition.
    """
    return [run.to_dict() for run in runs(study)]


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
