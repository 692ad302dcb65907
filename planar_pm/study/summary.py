"""A study's report: every row in one table, and percentiles per controller.

:func:`report` writes ``results.parquet`` (every row, every column) and
``summary.md`` into the study folder: a metric's percentiles per controller,
and each controller against the first on the same samples
(:func:`paired_ratios`: the median ratio, its 10th and 90th percentiles,
the share of samples where it is better, and a sign test).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from planar_pm._io import atomic_path, write_text
from planar_pm.errors import ConfigError, PlanarPMError
from planar_pm.study.records import Row
from planar_pm.study.storage import read_definition, read_rows


def metric_unit(metric: str, base: dict[str, Any] | None = None) -> str:
    """The unit of a metric of :func:`planar_pm.study.run.run_one` for the study's robot.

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
        from planar_pm.robots import DEFAULT_KIND, load_robot

        spec = dict(base or {})
        robot = load_robot(spec.get("robot", DEFAULT_KIND), loops=spec.get("loops"))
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
        metric: The metric column to summarise (a metric of
            :func:`planar_pm.study.run.run_one`, e.g. ``late_joint_rms``,
            ``xy_max``).

    Returns:
        The markdown summary.

    Raises:
        ConfigError: The folder holds no finished run, or no run has
            ``metric`` while some have metrics (a misspelt one: nothing is
            written then).
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = Path(out)
    rows = read_rows(out)
    if not rows:
        raise ConfigError("out", str(out), "no finished runs in this folder")
    known = sorted({k for r in rows for k in r.metrics})
    if known and all(r.value(metric) is None for r in rows):
        raise ConfigError(
            "metric", str(out), f"no run has the metric {metric!r}; theirs: {', '.join(known)}"
        )
    columns = [r.to_dict() for r in rows]
    with atomic_path(out / "results.parquet", suffix=".parquet") as tmp:
        # every column of every row (from_pylist alone takes the first row's)
        names = list(dict.fromkeys(k for c in columns for k in c))
        pq.write_table(pa.Table.from_pylist([{k: c.get(k) for k in names} for c in columns]), tmp)
    data = read_definition(out) or {}  # the study's own name; the folder's for rows alone
    unit = metric_unit(metric, data.get("base"))
    column = f"{metric} [{unit}]" if unit else metric
    lines = [
        f"# Study {data.get('name') or out.name}: {len(rows)} runs",
        "",
        f"| controller | runs | failed | median {column} | p10 | p90 |",
        "|---|---|---|---|---|---|",
    ]
    for c in dict.fromkeys(r.controller for r in rows):
        mine = [r for r in rows if r.controller == c]
        vals = np.array([r.value(metric) for r in mine if r.value(metric) is not None], dtype=float)
        failed = sum(r.status != "completed" for r in mine)
        if vals.size:
            p10, med, p90 = np.percentile(vals, [10, 50, 90])
            stats = f"{med:.4g} | {p10:.4g} | {p90:.4g}"
        else:
            stats = "- | - | -"
        lines.append(f"| {c.upper()} | {len(mine)} | {failed} | {stats} |")
    lines += _paired_table(rows, metric)
    text = "\n".join(lines) + "\n"
    write_text(out / "summary.md", text)
    return text


def paired_ratios(rows: list[Row], metric: str) -> dict[str, np.ndarray]:
    """Each later controller's metric over the first's, on the same samples.

    Args:
        rows: The study's rows (:func:`planar_pm.study.storage.read_rows`); the
            first controller is the first row's.
        metric: The metric column (a missing or non-finite value leaves its
            pair out).

    Returns:
        The ratios per controller but the first, in the rows' order; a
        controller without a pair is left out.
    """
    controllers = list(dict.fromkeys(r.controller for r in rows))
    by = {}
    for r in rows:
        v = r.value(metric)
        if v is not None and np.isfinite(v):
            by[(r.controller, r.grid_point, r.sample, r.replicate)] = v
    first = controllers[0]
    out = {}
    for c in controllers[1:]:
        pairs = [(v, by.get((first,) + k[1:])) for k, v in by.items() if k[0] == c]
        ratios = np.array([a / b for a, b in pairs if b is not None and b > 0])
        if ratios.size:
            out[c] = ratios
    return out


def _paired_table(rows: list[Row], metric: str) -> list[str]:
    """Each controller against the first on the same samples: ratio and sign test.

    Args:
        rows: The study's rows, as :func:`paired_ratios`.
        metric: The metric column.

    Returns:
        The markdown lines of the table (a blank line and its title first);
        none without a pair.
    """
    from scipy.stats import binomtest

    first = rows[0].controller
    lines: list[str] = []
    for c, ratios in paired_ratios(rows, metric).items():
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


def study_rows_equal(a: Iterable[dict[str, Any]], b: Iterable[dict[str, Any]]) -> bool:
    """Whether two lists of rows are identical but for their wall times.

    Args:
        a: Rows (as :func:`planar_pm.study.storage.load_rows` returns them).
        b: Rows to compare with, in the same order.
    """
    strip = [{k: v for k, v in r.items() if k != "wall_time"} for r in a]
    other = [{k: v for k, v in r.items() if k != "wall_time"} for r in b]
    return strip == other
