"""A study in a folder: its definition, one Parquet row per finished run, resumable.

The folder holds ``study.json`` (the definition, :meth:`Study.to_json
<planar_pm.study.design.Study.to_json>`: what identifies the folder's
study), ``runs/<hash>.parquet`` (one row per finished run, written
atomically, so an interrupted study loses only the runs in flight),
``runs/<hash>.lost.parquet`` (the row of a task that kept losing its
worker: shown, but run again on resume) and, with traces,
``traces/<hash>.npz``. A row's columns are those of
:meth:`planar_pm.study.records.Row.to_dict`; a list or a table (a varied
key's value) is stored as its JSON text.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from planar_pm._io import atomic_path, write_text
from planar_pm.errors import ConfigError
from planar_pm.study.design import Study, runs
from planar_pm.study.records import Row


def prepare_folder(out: Path, study: Study, *, force: bool = False) -> None:
    """Make ``out`` the folder of ``study``: check it, and write its ``study.json``.

    Args:
        out: The study folder (created if missing).
        study: The definition.
        force: Take a folder of another study (its rows are removed first).

    Raises:
        ConfigError: ``out`` is a file, or holds another study and ``force``
            is not set, or its ``study.json`` cannot be read.
    """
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


def write_row(out: Path, row: Row) -> None:
    """Write one run's row into the study folder, atomically.

    A lost task's row goes to ``runs/<hash>.lost.parquet``; a finished row to
    ``runs/<hash>.parquet``, and it removes the lost one of the same run.

    Args:
        out: The study folder (with its ``runs/``).
        row: The row.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pylist([{k: _plain(v) for k, v in row.to_dict().items()}])
    lost = out / "runs" / f"{row.hash}.lost.parquet"
    path = lost if row.lost else out / "runs" / f"{row.hash}.parquet"
    with atomic_path(path, suffix=".parquet") as tmp:
        pq.write_table(table, tmp)
    if path != lost:
        lost.unlink(missing_ok=True)


def _plain(v: Any) -> Any:
    """A column's value as stored: a list, tuple or table as its JSON text."""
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


def read_definition(out: str | Path) -> dict[str, Any] | None:
    """The study folder's ``study.json`` as a dict, ``None`` without one.

    Args:
        out: The study folder.

    Raises:
        ConfigError: A ``study.json`` that cannot be read, is not JSON, or is
            not a JSON object.
    """
    out = Path(out)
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


def read_row(path: Path, out: Path) -> Row:
    """One run's row (``runs/<hash>.parquet`` or ``runs/<hash>.lost.parquet``).

    Args:
        path: The row file.
        out: Its study folder (for the error messages).

    Raises:
        ConfigError: The file is not Parquet, or not one run's row.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        rows = pq.read_table(path).to_pylist()
    except (OSError, pa.ArrowException) as exc:
        raise ConfigError(
            "out", str(out), f"runs/{path.name} is not a readable row: {exc}"
        ) from None
    if len(rows) != 1:
        raise ConfigError("out", str(out), f"runs/{path.name} is not one run's row")
    try:
        return Row.from_dict(rows[0])
    except ConfigError as exc:
        raise ConfigError(
            "out", str(out), f"runs/{path.name} is not one run's row ({exc})"
        ) from None


def read_rows(out: str | Path) -> list[Row]:
    """Every row of a study folder, in the order of the study's runs.

    A finished row replaces the lost-task row of the same run; rows of runs
    the study does not have (or of a folder without ``study.json``) come
    last.

    Args:
        out: The study folder.

    Raises:
        ConfigError: A ``study.json`` or a row file that cannot be read or
            is not what the study wrote.
    """
    out = Path(out)
    rows: dict[str, Row] = {}
    for p in sorted((out / "runs").glob("*.parquet"), key=lambda p: -len(p.name)):
        row = read_row(p, out)
        rows[row.hash] = row  # a finished row replaces a lost one (sorted after it)
    order: dict[str, int] = {}
    data = read_definition(out)
    if data is not None:
        try:
            study = Study.from_definition(data, source="")
        except ConfigError as exc:
            raise ConfigError(
                "out", str(out), f"study.json is not a study definition ({exc})"
            ) from None
        try:
            order = {r.hash: i for i, r in enumerate(runs(study))}
        except (KeyError, TypeError, ValueError) as exc:
            if isinstance(exc, ConfigError):
                raise ConfigError("out", str(out), f"study.json: {exc}") from None
            raise ConfigError(
                "out", str(out), f"study.json is not a study definition ({exc!r})"
            ) from None
    return sorted(rows.values(), key=lambda r: order.get(r.hash, len(order)))


def load_rows(out: str | Path) -> list[dict[str, Any]]:
    """Every row of a study folder, in the order of the study's runs, as dicts.

    The rows of :func:`read_rows` as their columns
    (:meth:`planar_pm.study.records.Row.to_dict`). A finished row replaces
    the lost-task row of the same run.

    Args:
        out: The study folder.

    Raises:
        ConfigError: A ``study.json`` or a row file that cannot be read or
            is not what the study wrote.
    """
    return [row.to_dict() for row in read_rows(out)]
