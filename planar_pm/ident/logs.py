"""Logs of a robot's encoders and efforts: the files that ``planar-pm identify`` reads.

A log is what a robot's controller records, one sample per controller
period: the time, the encoder reading of every actuated joint and the
effort (commanded or measured) of every actuated joint, in SI units. Two
file formats hold one, told apart by their suffix:

**CSV** (``.csv``): comma-separated, UTF-8, a header row naming the
columns, then one row per sample; lines starting with ``#`` are comments.

======================  ==========================================================
column                  what
======================  ==========================================================
``t``                   time [s], strictly increasing
``q[<joint>]``          encoder reading of the actuated joint ``<joint>``
                        [rad, or m for a prismatic joint]
``tau[<joint>]``        its effort, commanded or measured [N m, or N]
======================  ==========================================================

one ``q[...]`` and one ``tau[...]`` column per actuated joint, named as the
robot names its actuated joints (:attr:`planar_pm.ParallelRobot.active_joints`;
the five-bar's are ``leg1_active`` and ``leg2_active``). The columns may
come in any order; other columns are ignored (a passive joint's
``q[<joint>]`` too), but a ``q[...]`` or ``tau[...]`` of a joint the robot
does not have is refused: the log of another robot. A five-bar's log::

    t,q[leg1_active],q[leg2_active],tau[leg1_active],tau[leg2_active]
    0,2.30465,0.836942,-1.03061,1.03061
    0.001,2.30465,0.836939,-1.03799,1.03771

**NumPy** (``.npz``): an array ``t`` (N,) and either ``q_a`` and ``tau_a``
(N, n_a), the columns in the order of the robot's actuated joints, or one
array per joint, ``q[<joint>]`` and ``tau[<joint>]`` (N,) each (what
:func:`write_log` writes). A result of :func:`planar_pm.simulate` saved by
:meth:`planar_pm.SimResult.save` is a log too (its ``t``, ``q_a`` and
``tau``).

**Convention.** The effort ``tau_k`` of sample ``k`` is the one applied
from ``t_k`` until the next sample (a controller's zero-order hold), and
``q_k`` is the encoder reading at ``t_k``, before ``tau_k`` acts; this is
how :func:`~planar_pm.ident.identify.identify` (``held=True``) reads a log. The
times must increase, not necessarily uniformly: what the identification
does with uneven steps is :func:`planar_pm.ident.identify.prepare`'s.

:func:`write_log` writes both formats, so the quickest way to see the
format for a robot is to write a log of it.
"""

from __future__ import annotations

import csv
import io
import json
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from planar_pm._io import atomic_path, write_text
from planar_pm.core.robot import ParallelRobot
from planar_pm.errors import InvalidInputError

#: The suffixes of the log formats.
SUFFIXES = (".csv", ".npz")


def _bad(source: str, reason: str) -> InvalidInputError:
    """The error of a bad log: ``invalid log <source>: <reason>``."""
    return InvalidInputError(f"log {source}", source, reason)


def position_column(joint: str) -> str:
    """The column of a joint's encoder reading: ``q[<joint>]``.

    Args:
        joint: The actuated joint's name.
    """
    return f"q[{joint}]"


def effort_column(joint: str) -> str:
    """The column of a joint's effort: ``tau[<joint>]``.

    Args:
        joint: The actuated joint's name.
    """
    return f"tau[{joint}]"


def columns(robot: ParallelRobot) -> tuple[str, ...]:
    """The columns of a log of ``robot``: ``t``, its ``q[...]``, then its ``tau[...]``.

    Args:
        robot: The robot the log is of.
    """
    joints = robot.active_joints
    return ("t", *map(position_column, joints), *map(effort_column, joints))


def _foreign(names: Sequence[str], robot: ParallelRobot) -> list[str]:
    """The ``q[...]``/``tau[...]`` names of joints the robot does not have (another robot's log)."""
    joints = set(robot.model.names)
    out = []
    for name in names:
        for head in ("q[", "tau["):
            if name.startswith(head) and name.endswith("]") and name[len(head) : -1] not in joints:
                out.append(name)
    return out


def _refuse_foreign(src: str, what: str, names: Sequence[str], robot: ParallelRobot) -> None:
    foreign = _foreign(names, robot)
    if foreign:
        raise _bad(
            src,
            f"{what} {', '.join(foreign)} of joints that {robot.name} does not have "
            f"(its actuated joints: {', '.join(robot.active_joints)}): a log of another robot?",
        )


def _first_bad(values: np.ndarray) -> int:
    return int(np.flatnonzero(~np.isfinite(values))[0])


@dataclass(frozen=True)
class Log:
    """A log of times, encoder readings and efforts of the actuated joints.

    The arrays are copied, as floats, and made read-only.

    Attributes:
        t: Times (N,) [s], strictly increasing.
        q_a: Encoder readings (N, n_a) [rad or m], in the order of the
            robot's actuated joints.
        tau_a: Efforts (N, n_a) [N m or N], held from each sample to the next.
        source: Where the log comes from (a file path, or ``"<memory>"``).

    Raises:
        InvalidInputError: Arrays of the wrong shape or not numbers, times
            that do not increase, or non-finite values.
    """

    t: np.ndarray
    q_a: np.ndarray
    tau_a: np.ndarray
    source: str = "<memory>"

    def __post_init__(self) -> None:
        src = str(self.source)
        object.__setattr__(self, "source", src)
        arrays = {}
        for name in ("t", "q_a", "tau_a"):
            try:
                arr = np.array(getattr(self, name), dtype=float)
            except (TypeError, ValueError):
                raise _bad(src, f"{name} is not numbers") from None
            arrays[name] = arr
        t, q, tau = arrays["t"], arrays["q_a"], arrays["tau_a"]
        if t.ndim != 1 or t.size < 2:
            raise _bad(src, f"t must hold at least 2 times (N,), got shape {t.shape}")
        for name, arr in (("q_a", q), ("tau_a", tau)):
            if arr.ndim == 1:
                arr = arr[:, None]
            if arr.ndim != 2 or arr.shape[0] != t.size:
                raise _bad(
                    src, f"{name} must be ({t.size}, n_a), one row per time, not {arr.shape}"
                )
            arrays[name] = arr
        q, tau = arrays["q_a"], arrays["tau_a"]
        if q.shape != tau.shape:
            raise _bad(src, f"q_a {q.shape} and tau_a {tau.shape} differ in shape")
        for name, arr in (("t", t), ("q_a", q), ("tau_a", tau)):
            if not np.isfinite(arr).all():
                k = _first_bad(arr)
                row, col = (k, None) if arr.ndim == 1 else divmod(k, arr.shape[1])
                where = f"sample {row}" + ("" if col is None else f", column {col}")
                raise _bad(src, f"{name} holds a non-finite value ({arr.flat[k]}) at {where}")
        steps = np.diff(t)
        if (steps <= 0).any():
            k = int(np.flatnonzero(steps <= 0)[0])
            raise _bad(
                src,
                f"times must increase: t[{k + 1}] = {t[k + 1]:.9g} s follows t[{k}] = {t[k]:.9g} s",
            )
        for name, arr in (("t", t), ("q_a", q), ("tau_a", tau)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def samples(self) -> int:
        """``N``, the number of samples."""
        return int(self.t.size)

    @property
    def n_active(self) -> int:
        """``n_a``, the number of actuated joints."""
        return int(self.q_a.shape[1])

    @property
    def period(self) -> float:
        """The median sampling period [s]."""
        return float(np.median(np.diff(self.t)))

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` [s]."""
        return float(self.t[-1] - self.t[0])


def _check_robot(log: Log, robot: ParallelRobot) -> Log:
    if not isinstance(robot, ParallelRobot):
        raise InvalidInputError("robot", robot, "expected a planar_pm robot")
    if log.n_active != robot.n_active:
        raise _bad(
            log.source,
            f"it has {log.n_active} actuated joints, {robot.name} has {robot.n_active} "
            f"({', '.join(robot.active_joints)})",
        )
    return log


def _suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise _bad(str(path), f"expected a {' or '.join(SUFFIXES)} file, not {suffix or 'none'!r}")
    return suffix


def read_log(path: str | Path, robot: ParallelRobot) -> Log:
    """Read a log of ``robot`` from a ``.csv`` or ``.npz`` file (the module's formats).

    Args:
        path: The file; its suffix says the format.
        robot: The robot the log is of: its actuated joints name the
            columns, its number of actuated joints is the log's.

    Returns:
        The :class:`Log`, with ``source`` the path.

    Raises:
        InvalidInputError: The file is missing, unreadable or of another
            format; a column or array is missing (the message names it and
            lists those found); a value is not a number or not finite (the
            message names the column and the line or sample); the times do
            not increase; the log has another number of joints than the robot,
            or columns of joints it does not have.
    """
    if not isinstance(path, (str, Path)):
        raise InvalidInputError("path", path, "expected a file path")
    if not isinstance(robot, ParallelRobot):
        raise InvalidInputError("robot", robot, "expected a planar_pm robot")
    p = Path(path)
    suffix = _suffix(p)
    if p.is_dir():
        raise _bad(str(p), "a folder, not a file")
    if not p.is_file():
        raise _bad(str(p), "no such file")
    reader = _read_csv if suffix == ".csv" else _read_npz
    return _check_robot(reader(p, robot), robot)


def _read_csv(path: Path, robot: ParallelRobot) -> Log:
    src = str(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise _bad(src, f"not UTF-8 text (byte at offset {exc.start})") from None
    except OSError as exc:
        raise _bad(src, f"cannot be read: {exc.strerror or exc}") from None
    rows = [
        (k + 1, row)
        for k, row in enumerate(csv.reader(io.StringIO(text)))
        if row and any(c.strip() for c in row) and not row[0].lstrip().startswith("#")
    ]
    if not rows:
        raise _bad(src, "no header row (expected " + ", ".join(columns(robot)) + ")")
    header_line, header = rows[0]
    names = [c.strip() for c in header]
    if len(names) == 1 and any(sep in names[0] for sep in (";", "\t")):
        raise _bad(src, f"line {header_line}: the columns must be separated by commas")
    index: dict[str, int] = {}
    for k, name in enumerate(names):
        if name in index:
            raise _bad(src, f"column {name!r} appears twice in the header (line {header_line})")
        index[name] = k
    missing = [c for c in columns(robot) if c not in index]
    if missing:
        raise _missing(src, "column", missing, names, robot)
    _refuse_foreign(src, "columns", names, robot)
    data = rows[1:]
    if len(data) < 2:
        raise _bad(src, f"{len(data)} data rows: a log needs at least 2 samples")
    values: dict[str, np.ndarray] = {}
    for name in columns(robot):
        k = index[name]
        cells = [row[k].strip() if k < len(row) else "" for _, row in data]
        try:
            col = np.array(cells, dtype=float)
        except ValueError:
            col = np.full(len(cells), np.nan)
        if not np.isfinite(col).all():
            _cell_error(src, name, k, len(names), data)
        values[name] = col
    return _assemble(src, values, robot)


def _cell_error(src: str, name: str, k: int, width: int, data: list[tuple[int, list[str]]]) -> None:
    """Raise the error of the first bad cell of column ``name`` (index ``k``)."""
    for line, row in data:
        if k >= len(row):
            raise _bad(src, f"line {line} has {len(row)} fields, the header {width}")
        cell = row[k].strip()
        try:
            value = float(cell)
        except ValueError:
            raise _bad(src, f"column {name!r}, line {line}: {cell!r} is not a number") from None
        if not np.isfinite(value):
            raise _bad(src, f"column {name!r}, line {line}: {cell!r} is not finite")
    raise _bad(src, f"column {name!r} cannot be read as numbers")  # pragma: no cover


def _missing(
    src: str,
    what: str,
    missing: list[str],
    found: Sequence[str],
    robot: ParallelRobot,
    quote: bool = True,
) -> InvalidInputError:
    """A missing column or array, with what was found, and a hint when the joints differ."""
    listed = ", ".join(repr(m) if quote else m for m in missing)
    text = (
        f"no {what} {listed} ({robot.name}'s actuated joints: {', '.join(robot.active_joints)}); "
        f"found: {', '.join(found) or 'none'}"
    )
    foreign = _foreign(found, robot)
    if foreign:
        text += f" ({', '.join(foreign)}: a log of another robot?)"
    return _bad(src, text)


def _assemble(src: str, values: dict[str, np.ndarray], robot: ParallelRobot) -> Log:
    joints = robot.active_joints
    q = np.column_stack([values[position_column(j)] for j in joints])
    tau = np.column_stack([values[effort_column(j)] for j in joints])
    return Log(values["t"], q, tau, source=src)


def _read_npz(path: Path, robot: ParallelRobot) -> Log:
    src = str(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            keys = list(z.files)
            arrays: dict[str, Any] = {}
            for k in keys:
                try:
                    arrays[k] = z[k]
                except ValueError:  # an object array (pickled)
                    raise _bad(src, f"array {k!r} holds Python objects, not numbers") from None
    except (zipfile.BadZipFile, EOFError):
        raise _bad(src, "not a .npz (zip) archive") from None
    except OSError as exc:
        raise _bad(src, f"cannot be read: {exc.strerror or exc}") from None
    except ValueError as exc:  # np.load: neither a zip nor an array
        raise _bad(src, f"not a .npz archive ({exc})") from None
    if not keys:
        raise _bad(src, "an empty archive")
    joints = robot.active_joints
    n = robot.n_active

    def number(name: str, value: Any, shape: str) -> np.ndarray:
        arr = np.asarray(value)
        if arr.dtype.kind not in "biuf":
            raise _bad(src, f"array {name!r} holds {arr.dtype} values, not numbers")
        arr = arr.astype(float)
        if not np.isfinite(arr).all():
            k = _first_bad(arr)
            raise _bad(src, f"array {name!r} holds a non-finite value ({arr.flat[k]}) at index {k}")
        if name in ("q_a", "tau_a", "tau") and n == 1 and arr.ndim == 1:
            arr = arr[:, None]
        if (arr.ndim != 1) if shape == "(N,)" else (arr.ndim != 2 or arr.shape[1] != n):
            raise _bad(
                src,
                f"array {name!r} has shape {arr.shape}, expected {shape}"
                + (
                    ""
                    if shape == "(N,)"
                    else f": one column per actuated joint of {robot.name} ({', '.join(joints)})"
                ),
            )
        return arr

    if "t" not in arrays:
        raise _missing(src, "array", ["t"], keys, robot)
    values: dict[str, np.ndarray] = {"t": number("t", arrays["t"], "(N,)")}
    shape2 = f"(N, {n})"
    _refuse_foreign(src, "arrays", keys, robot)
    if "header" in arrays and "tau" in arrays and "q_a" in arrays:  # a saved SimResult
        _check_result_joints(src, arrays["header"], robot)
        q = number("q_a", arrays["q_a"], shape2)
        tau = number("tau", arrays["tau"], shape2)
    else:
        q = _stacked(src, arrays, "q_a", position_column, number, shape2, keys, robot)
        tau = _stacked(src, arrays, "tau_a", effort_column, number, shape2, keys, robot)
    return Log(values["t"], q, tau, source=src)


def _stacked(
    src: str,
    arrays: dict[str, Any],
    whole: str,
    column: Any,
    number: Any,
    shape: str,
    keys: list[str],
    robot: ParallelRobot,
) -> np.ndarray:
    """The (N, n_a) array ``whole`` (``q_a``), else its per-joint arrays (``q[<joint>]``)."""
    if whole in arrays:
        return np.asarray(number(whole, arrays[whole], shape))
    need = [column(j) for j in robot.active_joints]
    missing = [c for c in need if c not in arrays]
    if len(missing) == len(need):
        raise _missing(src, "array", [f"{whole} (or {', '.join(need)})"], keys, robot, quote=False)
    if missing:
        raise _missing(src, "array", missing, keys, robot)
    return np.column_stack([number(c, arrays[c], "(N,)") for c in need])


def _check_result_joints(src: str, header: Any, robot: ParallelRobot) -> None:
    """A saved SimResult of another robot is refused by its recorded joint names."""
    try:
        meta = json.loads(str(np.asarray(header)[()])).get("meta", {})
        recorded = meta.get("actuated_joints")
    except (ValueError, TypeError, AttributeError):
        return
    if isinstance(recorded, list) and tuple(recorded) != tuple(robot.active_joints):
        raise _bad(
            src,
            f"a result of a robot with the actuated joints {', '.join(map(str, recorded))}, "
            f"not {robot.name}'s {', '.join(robot.active_joints)}",
        )


def write_log(
    path: str | Path,
    log: Log | tuple[ArrayLike, ArrayLike, ArrayLike],
    robot: ParallelRobot,
) -> Path:
    """Write a log of ``robot`` as ``.csv`` or ``.npz`` (the module's formats), atomically.

    CSV: the header ``t, q[<joint>]..., tau[<joint>]...``, then the values
    in Python's shortest round-trip notation (reading the file back gives
    the same floats). ``.npz``: the arrays ``t``, ``q[<joint>]``,
    ``tau[<joint>]`` (compressed).

    Args:
        path: The file to write; its suffix (``.csv`` or ``.npz``) says the format.
        log: A :class:`Log`, or the arrays ``(t, q_a, tau_a)``: times (N,)
            [s], encoder readings (N, n_a) [rad or m], efforts (N, n_a) [N m or N].
        robot: The robot it is of (its actuated joints name the columns).

    Returns:
        ``path``, as a :class:`~pathlib.Path`.

    Raises:
        InvalidInputError: Another suffix, arrays that do not make a log, or
            a log with another number of joints than the robot.
    """
    if not isinstance(path, (str, Path)):
        raise InvalidInputError("path", path, "expected a file path")
    p = Path(path)
    suffix = _suffix(p)
    if not isinstance(log, Log):
        if not isinstance(log, (tuple, list)) or len(log) != 3:
            raise InvalidInputError("log", log, "expected a Log or the arrays (t, q_a, tau_a)")
        t, q_a, tau_a = (np.asarray(a, dtype=float) for a in log)
        log = Log(t, q_a, tau_a)
    _check_robot(log, robot)
    joints = robot.active_joints
    if suffix == ".npz":
        arrays = {"t": log.t}
        arrays.update({position_column(j): log.q_a[:, k] for k, j in enumerate(joints)})
        arrays.update({effort_column(j): log.tau_a[:, k] for k, j in enumerate(joints)})
        with atomic_path(p, suffix=".npz") as tmp:
            np.savez_compressed(tmp, **arrays)  # type: ignore[arg-type]
        return p
    table = np.column_stack((log.t, log.q_a, log.tau_a)).tolist()
    lines = [",".join(columns(robot))]
    lines += [",".join(map(repr, row)) for row in table]
    write_text(p, "\n".join(lines) + "\n")
    return p
