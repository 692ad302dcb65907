"""The records of a study: a run of its design and the row it reduces to.

A :class:`Run` is one entry of the design (:func:`planar_pm.study.design.configs`
gives them as dicts, :meth:`Run.to_dict`); a :class:`Row` is what a run
leaves in the study folder, one Parquet file of one row
(``runs/<hash>.parquet``). :meth:`Row.to_dict` and :meth:`Row.from_dict`
are the one place that knows a row's columns and their order on disk:

* which run: ``hash``, ``controller``, ``grid_point``, ``sample``,
  ``replicate``, ``seed`` (:data:`RUN_COLUMNS`), then each varied key as
  ``x:<key>`` (:data:`VARIED_PREFIX`);
* how it ended: ``status``, ``message``;
* the metrics of :func:`planar_pm.study.run.run_one` (any other column);
* ``wall_time`` [s], and ``lost`` (only in the row of a task that kept
  losing its worker, ``True``).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from planar_pm.errors import ConfigError

#: The columns that say which run a row is, first in every row, in this order.
RUN_COLUMNS = ("hash", "controller", "grid_point", "sample", "replicate", "seed")
#: The prefix of a varied key's column (``x:plant.payload_mass``).
VARIED_PREFIX = "x:"
#: The statuses of a row (how its run ended).
STATUSES = ("completed", "failed", "interrupted")
#: The columns of a row that are neither the run's nor a varied key's nor a metric.
OUTCOME_COLUMNS = ("status", "message", "wall_time", "lost")


def _integer(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


@dataclass(frozen=True)
class Run:
    """One run of a study's design: everything that defines it, and its hash.

    Attributes:
        hash: 16 hex digits of the SHA-256 of every other field (as canonical
            JSON): the run's identity in its study folder.
        settings: The full run configuration (dotted keys of ``planar-pm
            simulate``), the controller included.
        varied: The design's keys and this run's values of them (with
            ``inertia_seed`` beside ``plant.inertia_perturbation``).
        controller: The controller's name.
        grid_point: The index of the grid point.
        sample: The index of the random sample within the grid point.
        replicate: The index of the replicate within the sample.
        seed: The run's seed (the same for every controller of a replicate).
        transient: Metrics are also taken from this time on [s] (``None``: the
            preset's first lap, or half the run).
    """

    hash: str
    settings: dict[str, Any]
    varied: dict[str, Any]
    controller: str
    grid_point: int
    sample: int
    replicate: int
    seed: int
    transient: float | None = None

    def __post_init__(self) -> None:
        """Check the fields' types (a run dict built by hand may be wrong)."""
        if not isinstance(self.hash, str) or not self.hash:
            raise ConfigError("hash", "", f"expected a non-empty string, got {self.hash!r}")
        for name in ("settings", "varied"):
            if not isinstance(getattr(self, name), dict):
                raise ConfigError(name, "", "expected a dict")
        if not isinstance(self.controller, str):
            raise ConfigError("controller", "", f"expected a name, got {self.controller!r}")
        for name in ("grid_point", "sample", "replicate", "seed"):
            v = getattr(self, name)
            if not _integer(v) or v < 0:
                raise ConfigError(name, "", f"expected an integer >= 0, got {v!r}")

    @classmethod
    def create(
        cls,
        *,
        settings: dict[str, Any],
        varied: dict[str, Any],
        controller: str,
        grid_point: int,
        sample: int,
        replicate: int,
        seed: int,
        transient: float | None,
    ) -> Run:
        """A run with its hash computed from the other fields.

        Args:
            settings: As :attr:`settings`.
            varied: As :attr:`varied`.
            controller: As :attr:`controller`.
            grid_point: As :attr:`grid_point`.
            sample: As :attr:`sample`.
            replicate: As :attr:`replicate`.
            seed: As :attr:`seed`.
            transient: As :attr:`transient` [s].
        """
        fields: dict[str, Any] = {
            "settings": settings,
            "varied": varied,
            "controller": controller,
            "grid_point": grid_point,
            "sample": sample,
            "replicate": replicate,
            "seed": seed,
            "transient": transient,
        }
        blob = json.dumps(fields, sort_keys=True, default=float)
        return cls(hash=hashlib.sha256(blob.encode()).hexdigest()[:16], **fields)

    def to_dict(self) -> dict[str, Any]:
        """The run as :func:`planar_pm.study.design.configs` gives it (``hash`` last)."""
        return {
            "settings": self.settings,
            "varied": self.varied,
            "controller": self.controller,
            "grid_point": self.grid_point,
            "sample": self.sample,
            "replicate": self.replicate,
            "seed": self.seed,
            "transient": self.transient,
            "hash": self.hash,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Run:
        """A run from its dict (:meth:`to_dict`); the hash is taken as given.

        Args:
            data: The keys of :meth:`to_dict` (``transient`` may be missing).

        Raises:
            ConfigError: A key is missing or of the wrong type.
        """
        missing = [k for k in ("hash", *RUN_COLUMNS[1:], "settings", "varied") if k not in data]
        if missing:
            raise ConfigError(missing[0], "", "missing: not a run of planar_pm.study.configs")
        return cls(
            hash=data["hash"],
            settings=data["settings"],
            varied=data["varied"],
            controller=data["controller"],
            grid_point=data["grid_point"],
            sample=data["sample"],
            replicate=data["replicate"],
            seed=data["seed"],
            transient=data.get("transient"),
        )


@dataclass(frozen=True)
class Row:
    """One run's row: which run it is, how it ended, its numbers.

    Attributes:
        hash: The run's hash (:attr:`Run.hash`).
        controller: The controller's name.
        grid_point: The index of the grid point.
        sample: The index of the random sample within the grid point.
        replicate: The index of the replicate within the sample.
        seed: The run's seed.
        varied: The varied keys and their values (the ``x:<key>`` columns; a
            list or a table, as read back from the folder, is its JSON text).
        status: ``completed``, ``failed`` or ``interrupted`` (:data:`STATUSES`).
        message: Why it did not complete (``""`` when it did).
        metrics: The metrics of :func:`planar_pm.study.run.run_one`, in their
            order (errors in the actuated units, rad or m; efforts in N m or
            N; ``energy`` [J], ``t_end`` [s]); empty when the run failed
            before its first step.
        wall_time: The run's wall time [s]; NaN for a lost task.
        lost: The row of a task that kept failing (a worker lost each time),
            not of the run: kept as ``runs/<hash>.lost.parquet`` and run again
            on resume.
    """

    hash: str
    controller: str
    grid_point: int
    sample: int
    replicate: int
    seed: int
    varied: dict[str, Any]
    status: str
    message: str
    metrics: dict[str, float] = field(default_factory=dict)
    wall_time: float = math.nan
    lost: bool = False

    def __post_init__(self) -> None:
        """Check the fields' types and the status."""
        if not isinstance(self.hash, str) or not self.hash:
            raise ConfigError("hash", "", f"expected a non-empty string, got {self.hash!r}")
        for name in ("controller", "message"):
            if not isinstance(getattr(self, name), str):
                raise ConfigError(name, "", f"expected a string, got {getattr(self, name)!r}")
        for name in ("grid_point", "sample", "replicate", "seed"):
            v = getattr(self, name)
            if not _integer(v) or v < 0:
                raise ConfigError(name, "", f"expected an integer >= 0, got {v!r}")
        if self.status not in STATUSES:
            raise ConfigError(
                "status", "", f"{self.status!r} is no status. Known: {', '.join(STATUSES)}"
            )
        if not isinstance(self.varied, dict) or not isinstance(self.metrics, dict):
            raise ConfigError("varied", "", "expected dicts of varied keys and metrics")
        if not isinstance(self.wall_time, (int, float)) or isinstance(self.wall_time, bool):
            raise ConfigError("wall_time", "", f"expected seconds, got {self.wall_time!r}")

    @classmethod
    def of(
        cls,
        run: Run,
        status: str,
        message: str,
        metrics: Mapping[str, float] | None = None,
        wall_time: float = math.nan,
        lost: bool = False,
    ) -> Row:
        """The row of ``run``: its identifying fields and how it ended.

        Args:
            run: The run.
            status: As :attr:`status`.
            message: As :attr:`message`.
            metrics: As :attr:`metrics` (``None``: none).
            wall_time: As :attr:`wall_time` [s].
            lost: As :attr:`lost`.
        """
        return cls(
            hash=run.hash,
            controller=run.controller,
            grid_point=run.grid_point,
            sample=run.sample,
            replicate=run.replicate,
            seed=run.seed,
            varied=dict(run.varied),
            status=status,
            message=message,
            metrics=dict(metrics or {}),
            wall_time=wall_time,
            lost=lost,
        )

    def to_dict(self) -> dict[str, Any]:
        """The row's columns in their order on disk (``lost`` only when true)."""
        out: dict[str, Any] = {
            "hash": self.hash,
            "controller": self.controller,
            "grid_point": self.grid_point,
            "sample": self.sample,
            "replicate": self.replicate,
            "seed": self.seed,
        }
        out.update({f"{VARIED_PREFIX}{k}": v for k, v in self.varied.items()})
        out["status"] = self.status
        out["message"] = self.message
        out.update(self.metrics)
        out["wall_time"] = self.wall_time
        if self.lost:
            out["lost"] = True
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Row:
        """A row from its columns (:meth:`to_dict`, or a row file read back).

        Args:
            data: The columns: those of :data:`RUN_COLUMNS`, ``status``,
                ``message`` and ``wall_time`` are required; ``x:<key>`` are
                the varied keys; ``lost`` is optional; any other is a metric.

        Raises:
            ConfigError: A required column is missing, or a column has the
                wrong type.
        """
        missing = [k for k in (*RUN_COLUMNS, *OUTCOME_COLUMNS[:3]) if k not in data]
        if missing:
            raise ConfigError(missing[0], "", "missing")
        varied = {
            k[len(VARIED_PREFIX) :]: v for k, v in data.items() if k.startswith(VARIED_PREFIX)
        }
        known = {*RUN_COLUMNS, *OUTCOME_COLUMNS}
        metrics = {
            k: v for k, v in data.items() if k not in known and not k.startswith(VARIED_PREFIX)
        }
        lost = data.get("lost")
        if lost not in (None, False, True):
            raise ConfigError("lost", "", f"expected true or false, got {lost!r}")
        return cls(
            hash=data["hash"],
            controller=data["controller"],
            grid_point=data["grid_point"],
            sample=data["sample"],
            replicate=data["replicate"],
            seed=data["seed"],
            varied=varied,
            status=data["status"],
            message=data["message"],
            metrics=metrics,
            wall_time=data["wall_time"],
            lost=bool(lost),
        )

    def value(self, column: str) -> Any:
        """A column's value, ``None`` if the row has no such column (as ``to_dict().get``).

        Args:
            column: A metric (``late_joint_rms``), a varied key's column
                (``x:plant.payload_mass``) or any other column of
                :meth:`to_dict`.
        """
        if column in self.metrics:
            return self.metrics[column]
        if column.startswith(VARIED_PREFIX):
            return self.varied.get(column[len(VARIED_PREFIX) :])
        if column == "lost":
            return True if self.lost else None
        if column in RUN_COLUMNS or column in OUTCOME_COLUMNS:
            return getattr(self, column)
        return None
