"""The report of an identification: estimates, measured against predicted efforts, residuals.

:func:`write_report` writes, into one folder,

- ``identification.md``: the robot, the log, the method and the model, the
  number of samples and the condition number, the estimates with their
  standard deviations and relative standard deviations, the residual RMS
  per joint, the prediction errors on the validation logs, the actuator
  parameters and the parameters that cannot be identified, and why;
- ``torques.png``: per joint, the measured effort against the effort the
  identified model predicts at the measured motion, on the validation log
  (the identification log if none is given), with the RMS of the error
  and its ratio to the effort's RMS;
- ``residuals.png``: per joint, the residual (measured minus predicted) on
  the identification log over time, and its histogram;
- ``estimates.json``: the names, values and standard deviations.

The comparison of a log (:func:`compare`) filters it as the identification
did (:func:`planar_pm.ident.identify.prepare`, the same cutoff and hold), keeps every
filtered sample (not only the decimated ones the fit used) and predicts the
efforts with :meth:`planar_pm.ident.identify.Identification.predict`; its RMS values
are over those samples, so they differ a little from the fit's own residual
RMS (:attr:`~planar_pm.ident.identify.Identification.residual_rms`, over the rows the
fit used).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from planar_pm._io import atomic_path, write_text
from planar_pm.errors import InvalidInputError, PlanarPMError
from planar_pm.ident.identify import Identification, prepare
from planar_pm.ident.logs import Log

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: The files :func:`write_report` writes, by key.
FILES = {
    "report": "identification.md",
    "torques": "torques.png",
    "residuals": "residuals.png",
    "estimates": "estimates.json",
}
#: At most this many samples of a log are compared and drawn (the rest decimated).
MAX_POINTS = 20_000
#: :func:`planar_pm.ident.identify.identify`'s default ``slow`` [rad/s or m/s]: with friction, the
#: rows of a joint slower than this are left out of the fit (shaded in ``residuals.png``).
SLOW = 0.1
#: A relative standard deviation above this [%] marks a poorly identified parameter.
POOR_RELATIVE_STD = 10.0

_METHODS = {
    "ols": "ordinary least squares",
    "wls": "weighted least squares (each joint's rows weighted by 1 / its noise estimate)",
    "physical": "physically consistent least squares (pseudo-inertias positive semidefinite; "
    "cvxpy with Clarabel)",
}


@dataclass(frozen=True)
class Comparison:
    """Measured against predicted efforts along one log.

    Attributes:
        source: The log's source (its file).
        t: Times of the compared samples (M,) [s].
        measured: The filtered measured efforts (M, n_a) [N m or N].
        predicted: The identified model's efforts at the filtered motion (M, n_a).
        rates: The filtered rates (M, n_a) [rad/s or m/s].
        joints: The actuated joints' names.
        units: The efforts' units per joint (``"N m"`` or ``"N"``).
    """

    source: str
    t: np.ndarray
    measured: np.ndarray
    predicted: np.ndarray
    rates: np.ndarray
    joints: tuple[str, ...]
    units: tuple[str, ...]

    @property
    def error(self) -> np.ndarray:
        """``measured - predicted`` (M, n_a) [N m or N]."""
        return self.measured - self.predicted

    @property
    def error_rms(self) -> np.ndarray:
        """RMS of the error per joint (n_a,) [N m or N]."""
        return np.sqrt((self.error**2).mean(axis=0))

    @property
    def effort_rms(self) -> np.ndarray:
        """RMS of the measured effort per joint (n_a,) [N m or N]."""
        return np.sqrt((self.measured**2).mean(axis=0))

    @property
    def relative(self) -> np.ndarray:
        """``100 error_rms / effort_rms`` per joint (n_a,) [%] (inf for a joint at zero effort)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = 100.0 * self.error_rms / self.effort_rms
        return np.where(self.effort_rms > 0, rel, np.inf)


def _check(identification: object) -> Identification:
    if not isinstance(identification, Identification):
        raise InvalidInputError(
            "identification", identification, "expected an Identification (ident.identify)"
        )
    return identification


def compare(
    identification: Identification,
    log: Log,
    *,
    cutoff: float | None = None,
    held: bool = True,
    max_points: int = MAX_POINTS,
) -> Comparison:
    """The identified model's efforts against the measured ones along ``log``.

    The log is filtered and differentiated as the identification's was
    (:func:`planar_pm.ident.identify.prepare`): give the same ``cutoff`` and ``held``.

    Args:
        identification: The identification (:func:`planar_pm.ident.identify.identify`).
        log: The log to compare on (the identification's own, or another).
        cutoff: The low-pass cutoff [Hz] the identification used (``None``:
            the default, a fiftieth of the log's sampling rate).
        held: The efforts were held over each period (see
            :func:`planar_pm.ident.identify.prepare`).
        max_points: At most this many samples are kept (evenly decimated).

    Raises:
        InvalidInputError: Not an identification or a log, a log of another
            number of joints, or one that :func:`planar_pm.ident.identify.prepare`
            refuses (too short for the filter, a cutoff above half its rate)
            or that does not assemble; the message names the log.
    """
    idn = _check(identification)
    if not isinstance(log, Log):
        raise InvalidInputError("log", log, "expected a Log (ident.logs.read_log)")
    robot = idn.nominal
    n = robot.n_active
    if log.n_active != n:
        raise InvalidInputError(
            f"log {log.source}", log.source, f"{log.n_active} joints, {robot.name} has {n}"
        )
    k = max(1, math.ceil(log.samples / max(int(max_points), 1)))
    try:
        s = prepare(log.t, log.q_a, log.tau_a, n, cutoff=cutoff, decimate=k, held=held)
        predicted = idn.predict(s.q_a, s.qd_a, s.qdd_a)
    except PlanarPMError as exc:  # which log, for a report of several
        raise InvalidInputError(f"log {log.source}", log.source, str(exc)) from exc
    return Comparison(
        source=log.source,
        t=s.t,
        measured=s.tau_a,
        predicted=np.asarray(predicted),
        rates=s.qd_a,
        joints=tuple(robot.active_joints),
        units=tuple(robot.effort_units),
    )


def write_report(
    identification: Identification,
    out_dir: str | Path,
    *,
    log: Log,
    validation: Log | Sequence[Log] | None = None,
    others: Mapping[str, Identification] | None = None,
    cutoff: float | None = None,
    held: bool = True,
    slow: float | None = None,
) -> dict[str, Path]:
    """Write the report of an identification into ``out_dir`` (the module's four files).

    Args:
        identification: The identification (:func:`planar_pm.ident.identify.identify`).
        out_dir: The folder to write into (made if absent); each file is
            written atomically.
        log: The log it was identified on (for the residuals, and for
            ``torques.png`` without a validation log).
        validation: Logs of other motions of the same robot: the identified
            model's prediction errors on each are tabulated, and
            ``torques.png`` shows the first.
        others: Identifications of the same model on other logs, by log
            source: their estimates are tabulated beside this one's, to see
            whether the logs agree.
        cutoff: The low-pass cutoff [Hz] the identification used (``None``:
            the default).
        held: The efforts were held over each period (as identified).
        slow: The ``slow`` given to :func:`planar_pm.ident.identify.identify`
            (``None``: its default, :data:`SLOW`); with friction, the samples
            it left out are shaded in ``residuals.png``.

    Returns:
        The paths written, by the keys ``report`` (``identification.md``),
        ``torques``, ``residuals`` and ``estimates`` (:data:`FILES`).

    Raises:
        InvalidInputError: Not an identification, or a log it cannot be
            compared on (see :func:`compare`).
    """
    idn = _check(identification)
    if isinstance(validation, Log):
        validation = [validation]
    checks = list(validation or [])
    fit = compare(idn, log, cutoff=cutoff, held=held)
    valid = [compare(idn, v, cutoff=cutoff, held=held) for v in checks]
    out = Path(out_dir)  # made only once everything is computed
    out.mkdir(parents=True, exist_ok=True)
    paths = {key: out / name for key, name in FILES.items()}
    shown = valid[0] if valid else fit
    _save(_torque_figure(idn, shown, validated=bool(valid)), paths["torques"])
    left_out = SLOW if slow is None else float(slow)
    _save(_residual_figure(idn, fit, left_out), paths["residuals"])
    write_text(paths["estimates"], json.dumps(_estimates(idn), indent=2) + "\n")
    text = _markdown(idn, log, fit, valid, dict(others or {}), cutoff, held)
    write_text(paths["report"], text)
    return paths


# -- the Markdown --------------------------------------------------------------------------


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(float(x)) else None


def _estimates(idn: Identification) -> dict[str, Any]:
    robot = idn.nominal
    return {
        "robot": robot.name,
        "kind": robot.kind,
        "method": idn.method,
        "model": dict(idn.friction),
        "samples": int(idn.samples),
        "condition": _finite(idn.condition),
        "names": list(idn.names),
        "values": [_finite(v) for v in idn.estimate],
        "std": [_finite(v) for v in idn.std],
        "relative_std_percent": [_finite(v) for v in idn.relative_std],
        "joints": list(robot.active_joints),
        "residual_rms": [_finite(v) for v in idn.residual_rms],
        "actuator_parameters": {k: _finite(v) for k, v in idn.actuator_parameters().items()},
    }


def _actuator_unit(name: str, prismatic: bool) -> str:
    kind = name.rpartition(".")[2]
    if prismatic:
        return {"fv": "N s/m", "fc": "N", "Ia": "kg", "tau0": "N"}.get(kind, "")
    return {"fv": "N m s/rad", "fc": "N m", "Ia": "kg m^2", "tau0": "N m"}.get(kind, "")


def _model(flags: Mapping[str, Any]) -> str:
    parts = ["rigid bodies"]
    if flags.get("friction"):
        band = float(flags.get("smoothing", 0.0))
        parts.append(
            "viscous and Coulomb friction"
            + (f" (Coulomb band {band:g})" if band > 0 else " (Coulomb: the sign of the rate)")
        )
    if flags.get("armature"):
        parts.append("armature")
    if flags.get("offset"):
        parts.append("effort offset")
    return " + ".join(parts)


def _g(x: float, digits: int = 4) -> str:
    return f"{x:.{digits}g}" if math.isfinite(x) else str(x)


def _markdown(
    idn: Identification,
    log: Log,
    fit: Comparison,
    valid: list[Comparison],
    others: dict[str, Identification],
    cutoff: float | None,
    held: bool,
) -> str:
    robot = idn.nominal
    units = robot.effort_units
    joints = robot.active_joints
    rate = 1.0 / log.period
    fc = cutoff if cutoff is not None else rate / 20.0
    joint_text = ", ".join(f"{j} [{u}]" for j, u in zip(joints, robot.actuated_units))
    lines = [
        f"# Identification of {robot.name}",
        "",
        "| | |",
        "|---|---|",
        f"| robot | {robot.name} ({robot.kind}); actuated joints {joint_text} |",
        f"| log | `{log.source}`: {log.samples} samples over {_g(log.duration)} s "
        f"at {_g(rate)} Hz |",
        f"| method | `{idn.method}`: {_METHODS.get(idn.method, idn.method)} |",
        f"| model | {_model(idn.friction)} |",
        f"| filter | zero-phase Butterworth low-pass (order 4) at {_g(fc)} Hz"
        + (" (the default, a fiftieth of the rate)" if cutoff is None else "")
        + ("; efforts held over each period" if held else "")
        + " |",
        f"| samples used | {idn.samples} (filtered, ends trimmed, decimated) |",
        f"| base parameters | {len(idn.names)} |",
        f"| condition number | {_g(idn.condition)} (the stacked base regressor) |",
        "",
        "## Estimates",
        "",
        "Base parameters: the combinations of the standard parameters (mass `m` [kg], "
        "first moments `mx`, `my` [kg m], inertias `Izz` [kg m^2] about the joint frame, "
        "per body) that the efforts determine; std is the standard deviation, rel. std "
        "100 std / |estimate|.",
        "",
        idn.table(),
        "",
    ]
    poor = [nm for nm, r in zip(idn.names, idn.relative_std) if not r <= POOR_RELATIVE_STD]
    if poor:
        lines += [
            f"{len(poor)} of {len(idn.names)} with a relative std above "
            f"{POOR_RELATIVE_STD:g} %: {', '.join(f'`{p}`' for p in poor)}. The log excites "
            "them poorly, or their value is near zero (then the std, not the relative std, "
            "says how well they are known).",
            "",
        ]
    if others:
        sources = [log.source, *others]
        head = "| base parameter | " + " | ".join(f"`{Path(s).name}`" for s in sources) + " |"
        lines += [
            "## Estimates from each log",
            "",
            "Each log identified on its own, with the same settings (the first is the "
            "estimate above); estimates that differ by more than a few std say the model "
            "or a log is wrong.",
            "",
            head,
            "|---|" + "---|" * len(sources),
        ]
        for k, nm in enumerate(idn.names):
            cells = [f"{idn.estimate[k]:.6g} ± {idn.std[k]:.2g}"]
            for o in others.values():
                if tuple(o.names) == tuple(idn.names):
                    cells.append(f"{o.estimate[k]:.6g} ± {o.std[k]:.2g}")
                else:
                    cells.append("(other base)")
            lines.append(f"| {nm} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += [
        "## Residuals",
        "",
        "Measured minus predicted effort on the identification log: the fit's RMS "
        "(over the rows it used) and the RMS over every filtered sample "
        "(`residuals.png`), each also relative to the effort's RMS.",
        "",
        "| joint | fit residual RMS | all samples | effort RMS | all samples / effort RMS [%] |",
        "|---|---|---|---|---|",
    ]
    for j in range(len(joints)):
        lines.append(
            f"| {joints[j]} | {_g(idn.residual_rms[j], 3)} {units[j]} | "
            f"{_g(fit.error_rms[j], 3)} {units[j]} | {_g(fit.effort_rms[j], 3)} {units[j]} | "
            f"{_g(fit.relative[j], 3)} |"
        )
    lines += ["", "## Validation", ""]
    if valid:
        lines += [
            "The identified model's efforts at the measured motion of each validation log "
            "against the measured efforts (`torques.png` shows the first).",
            "",
            "| log | joint | error RMS | effort RMS | error / effort RMS [%] |",
            "|---|---|---|---|---|",
        ]
        for c in valid:
            for j in range(len(joints)):
                lines.append(
                    f"| `{c.source}` | {joints[j]} | {_g(c.error_rms[j], 3)} {units[j]} | "
                    f"{_g(c.effort_rms[j], 3)} {units[j]} | {_g(c.relative[j], 3)} |"
                )
    else:
        lines += [
            "No validation log: `torques.png` shows the identification log itself, which "
            "flatters the model. Give a log of another motion (`--validate LOG`) to see how "
            "it predicts.",
        ]
    lines.append("")
    actuators = idn.actuator_parameters()
    if actuators:
        prismatic = dict(zip(joints, robot.prismatic))
        lines += [
            "## Actuator parameters",
            "",
            "Viscous `fv` and Coulomb `fc` friction, armature `Ia`, effort offset `tau0`, "
            "per actuated joint. One that is only part of a base parameter (an armature "
            "adds to its link's `Izz`) is not identified on its own: its value here is one "
            "split of that combination (least squares: the nominal values moved the least; "
            "physical: the fit's).",
            "",
            "| parameter | value | unit | identified |",
            "|---|---|---|---|",
        ]
        alone = set(idn.names)
        for nm, v in actuators.items():
            unit = _actuator_unit(nm, prismatic.get(nm.rpartition(".")[0], False))
            how = "alone" if nm in alone else "in a combination only"
            lines.append(f"| {nm} | {v:.6g} | {unit} | {how} |")
        lines.append("")
    by_reason: dict[str, list[str]] = {}
    for nm, why in idn.base.unidentifiable.items():
        by_reason.setdefault(why, []).append(nm)
    lines += ["## Unidentifiable parameters", ""]
    if by_reason:
        lines += [
            f"{len(idn.base.unidentifiable)} of {len(idn.base.standard_names)} standard "
            "parameters move no actuated effort of this mechanism: no log can identify "
            "them. Least squares keeps them at the nominal robot's values; the physically "
            "consistent fit moves them only as far as its constraints need.",
            "",
        ]
        for why, names in by_reason.items():
            lines.append(f"- {why}: {', '.join(f'`{n}`' for n in names)}")
        dependent = len(idn.base.standard_names) - len(idn.base.unidentifiable) - len(idn.names)
        if dependent > 0:
            lines += [
                "",
                f"The other {dependent} parameters that are not base parameters enter only "
                "in the combinations above (their names list them).",
            ]
    else:
        lines.append("None.")
    lines += [
        "",
        "## Files",
        "",
        "- `torques.png`: measured against predicted efforts per joint, "
        + (f"on the validation log `{valid[0].source}`" if valid else "on the identification log")
        + ".",
        "- `residuals.png`: the residuals per joint over time and their histogram.",
        "- `estimates.json`: the base parameters' names, values and standard deviations.",
        "",
    ]
    return "\n".join(lines)


# -- the figures ---------------------------------------------------------------------------


def _figure(**kwargs: Any) -> Figure:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: Path) -> None:
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")


def _torque_figure(idn: Identification, c: Comparison, validated: bool) -> Figure:
    n = len(c.joints)
    fig = _figure(figsize=(10.0, 1.0 + 3.2 * n), layout="constrained")
    axes = fig.subplots(2 * n, 1, sharex=True, gridspec_kw={"height_ratios": (3, 1) * n})
    for j in range(n):
        u = c.units[j]
        ax, err = axes[2 * j], axes[2 * j + 1]
        ax.plot(c.t, c.measured[:, j], color="black", lw=1.4, label="measured (filtered)")
        ax.plot(c.t, c.predicted[:, j], color="tab:orange", lw=1.4, ls="--", label="predicted")
        ax.set_ylabel(f"effort [{u}]")
        ax.set_title(
            f"{c.joints[j]}: error RMS {_g(c.error_rms[j], 3)} {u}, "
            f"{_g(c.relative[j], 3)} % of the effort RMS {_g(c.effort_rms[j], 3)} {u}",
            fontsize=9,
            loc="left",
        )
        ax.legend(loc="best", fontsize=8, framealpha=0.85)
        err.plot(c.t, c.error[:, j], color="tab:red", lw=0.9)
        err.axhline(0.0, color="0.5", lw=0.6)
        err.set_ylabel(f"error [{u}]")
        for a in (ax, err):
            a.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    which = "validation log" if validated else "identification log (no validation log given)"
    fig.suptitle(
        f"{idn.nominal.name}, {idn.method}: measured against predicted efforts "
        f"(error = measured - predicted)\n{which}: {Path(c.source).name}",
        fontsize=11,
    )
    return fig


def _residual_figure(idn: Identification, c: Comparison, slow: float) -> Figure:
    n = len(c.joints)
    fig = _figure(figsize=(10.0, 1.0 + 2.4 * n), layout="constrained")
    grid = fig.add_gridspec(n, 2, width_ratios=(4, 1))
    first = None
    for j in range(n):
        u = c.units[j]
        e = c.error[:, j]
        rms = float(c.error_rms[j])
        ax = fig.add_subplot(grid[j, 0], sharex=first)
        first = first or ax
        hist = fig.add_subplot(grid[j, 1], sharey=ax)
        ax.plot(c.t, e, color="tab:blue", lw=0.9)
        if idn.friction.get("friction") and slow > 0:
            ax.fill_between(
                c.t,
                0,
                1,
                where=np.abs(c.rates[:, j]) < slow,
                color="0.85",
                transform=ax.get_xaxis_transform(),
                label=f"|rate| < {slow:g}: left out of the fit",
                lw=0,
            )
            ax.legend(loc="upper right", fontsize=8, framealpha=0.85)
        for a in (ax, hist):
            a.axhline(0.0, color="0.5", lw=0.6)
            for s in (-rms, rms):
                a.axhline(s, color="tab:red", lw=0.8, ls="--")
            a.grid(True, alpha=0.3)
        ax.set_ylabel(f"{c.joints[j]} [{u}]")
        ax.set_title(
            f"{c.joints[j]}: residual RMS {_g(rms, 3)} {u} "
            f"({_g(c.relative[j], 3)} % of the effort RMS; dashed: ± RMS)",
            fontsize=9,
            loc="left",
        )
        hist.hist(e, bins=40, orientation="horizontal", color="tab:blue", alpha=0.75)
        hist.set_xlabel("samples" if j == n - 1 else "")
        hist.tick_params(labelleft=False)
        if j < n - 1:
            ax.tick_params(labelbottom=False)
    if first is not None:
        fig.axes[-2].set_xlabel("t [s]")
    fig.suptitle(
        f"{idn.nominal.name}, {idn.method}: residuals (measured - predicted) on "
        f"{Path(c.source).name}",
        fontsize=11,
    )
    return fig
