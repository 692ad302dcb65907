"""Figures in the layout of the paper's Figures 5-8 (matplotlib, PNG), for any robot.

* Figure 5: the task point's path in the plane (``X[:, :2]``), the reference
  and the controllers, the start marked (``A0`` for the paper's 3-RRR), with
  a zoom on the start.
* Figure 6: the joint errors ``e_i = q_dai - q_ai``, one panel per actuated
  joint [mrad for revolute, mm for prismatic joints].
* Figure 7: the task errors, one panel per task coordinate: x, y [mm], phi
  [mrad].
* Figure 8: (a) the RBF weights of ASCTC, (b) the error compensators'
  outputs ``theta_hat``, (c) the network outputs ``rho_hat``.

The sizes and units come from the records: the number of actuated joints
from ``q_a``, their units from ``meta["actuated_units"]`` and the task
coordinates from ``meta["task_coordinates"]`` (defaults: the 3-RRR's, for
records written before these keys existed).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from planar_pm._io import atomic_path
from planar_pm.errors import InvalidInputError
from planar_pm.sim.simulation import SimResult

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: The paper's colours by controller name (CTC green, SCTC blue, ASCTC red).
COLORS = {"ctc": "tab:green", "sctc": "tab:blue", "asctc": "tab:red"}
LABELS = {"ctc": "CTC", "sctc": "SCTC", "asctc": "ASCTC"}
#: Colours of the joints in Figure 8 (the first three as the paper's).
JOINT_COLORS = (
    "tab:red",
    "tab:blue",
    "tab:green",
    "tab:orange",
    "tab:purple",
    "tab:brown",
    "tab:pink",
    "tab:gray",
)
#: Shown unit (after scaling by 1e3) of each recorded unit.
_MILLI = {"rad": "mrad", "m": "mm"}
#: Task coordinates: panel title, y label, unit (before scaling by 1e3).
_TASK = {
    "x": ("error in the x direction", "e_x", "m"),
    "y": ("error in the y direction", "e_y", "m"),
    "phi": ("error of phi", "e_phi", "rad"),
}


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _style(name: str) -> dict[str, object]:
    return {"color": COLORS.get(name, None), "label": LABELS.get(name, name), "lw": 1.2}


def _first(results: Mapping[str, SimResult]) -> SimResult:
    if not results:
        raise InvalidInputError("results", results, "no results to plot")
    return next(iter(results.values()))


def _is_paper_robot(result: SimResult) -> bool:
    """Whether a record follows the paper's presentation (records without a kind do)."""
    from planar_pm.robots import is_paper_kind

    return is_paper_kind(result.meta.get("robot_kind"))


def actuated_units(result: SimResult) -> tuple[str, ...]:
    """Unit (``"rad"`` or ``"m"``) of each actuated coordinate of a record (default rad).

    Args:
        result: The record; its ``meta["actuated_units"]`` are read.
    """
    n = result.q_a.shape[1]
    units = result.meta.get("actuated_units")
    if not isinstance(units, (list, tuple)) or len(units) != n:
        return ("rad",) * n
    return tuple(str(u) for u in units)


def task_coordinates(result: SimResult) -> tuple[str, ...]:
    """The task coordinates of a record (default ``x, y, phi``).

    Args:
        result: The record; its ``meta["task_coordinates"]`` are read.
    """
    coords = result.meta.get("task_coordinates")
    if not isinstance(coords, (list, tuple)) or len(coords) != result.X.shape[1]:
        return ("x", "y", "phi")[: result.X.shape[1]]
    return tuple(str(c) for c in coords)


def _letter(i: int) -> str:
    return f"({chr(ord('a') + i)})" if i < 26 else f"({i + 1})"


def figure5(results: Mapping[str, SimResult], title: str = "") -> Figure:
    """The task point's path in the plane, reference and controllers; zoom on the start.

    Args:
        results: The records by controller name (``"ctc"``, ``"sctc"``,
            ``"asctc"`` or any), in the order of the legend; the first one's
            sizes and units are used.
        title: The figure's title; default the paper's caption.
    """
    plt = _plt()
    fig, (ax, zoom) = plt.subplots(
        1, 2, figsize=(10.0, 5.4), gridspec_kw={"width_ratios": [1.6, 1.0]}
    )
    first = _first(results)
    from planar_pm.robots import start_label

    start = start_label(first.meta.get("robot_kind"))
    a0, ref0 = first.X[0, :2], first.X_ref[0, :2]
    for a in (ax, zoom):
        a.plot(first.X_ref[:, 0], first.X_ref[:, 1], "k--", lw=1.0, label="reference")
        for name, r in results.items():
            a.plot(r.X[:, 0], r.X[:, 1], **_style(name))
        a.plot(a0[0], a0[1], "ko", ms=5)
        a.annotate(start, (a0[0], a0[1]), textcoords="offset points", xytext=(6, 4))
        a.set_xlabel("x [m]")
        a.set_aspect("equal", adjustable="datalim")
        a.grid(alpha=0.3)
    ax.set_ylabel("y [m]")
    ax.legend(loc="lower left")
    ax.set_title(
        "path of the platform centre P" if _is_paper_robot(first) else "path of the task point",
        fontsize=10,
    )
    if not np.isfinite(ref0).all():  # open loop: zoom on the start alone
        ref0 = a0
    cx, cy = 0.5 * (a0[0] + ref0[0]), 0.5 * (a0[1] + ref0[1])
    half = max(abs(a0[0] - ref0[0]), abs(a0[1] - ref0[1]), 2e-3) * 0.8
    zoom.set_xlim(cx - half, cx + half)
    zoom.set_ylim(cy - half, cy + half)
    zoom.set_aspect("equal", adjustable="box")
    zoom.set_title("zoom on the start", fontsize=10)
    zoom.ticklabel_format(useOffset=False)
    zoom.locator_params(nbins=4)
    fig.suptitle(title or "Figure 5: tracking the path")
    fig.tight_layout()
    return fig


def _stacked(
    results: Mapping[str, SimResult],
    signal: Callable[[SimResult], np.ndarray],
    titles: Sequence[str],
    ylabels: Sequence[str],
    suptitle: str,
    legend: str,
) -> Figure:
    """One panel per column: ``1e3 * signal(result)[:, i]`` against time, stacked."""
    plt = _plt()
    n = len(titles)
    fig, axes = plt.subplots(n, 1, sharex=True, squeeze=False, figsize=(7.0, 1.0 + 2.0 * n))
    axes = axes[:, 0]
    for i, ax in enumerate(axes):
        for name, r in results.items():
            ax.plot(r.t, 1e3 * signal(r)[:, i], **_style(name))
        ax.set_ylabel(ylabels[i])
        ax.set_title(titles[i], fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].legend(loc=legend, ncol=max(1, len(results)), fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(suptitle)
    fig.tight_layout()
    return fig


def figure6(results: Mapping[str, SimResult], title: str = "") -> Figure:
    """Joint errors, one panel per actuated joint [mrad or mm].

    Args:
        results: The records by controller name (``"ctc"``, ``"sctc"``,
            ``"asctc"`` or any), in the order of the legend; the first one's
            sizes and units are used.
        title: The figure's title; default the paper's caption.
    """
    units = actuated_units(_first(results))
    return _stacked(
        results,
        lambda r: r.e,
        [f"{_letter(i)} error of actuated joint {i + 1}" for i in range(len(units))],
        [f"e{i + 1} [{_MILLI.get(u, 'm' + u)}]" for i, u in enumerate(units)],
        title or "Figure 6: tracking errors in actuated joint space",
        "upper right",
    )


def figure7(results: Mapping[str, SimResult], title: str = "") -> Figure:
    """Task errors, one panel per task coordinate: x, y [mm], phi [mrad].

    Args:
        results: The records by controller name (``"ctc"``, ``"sctc"``,
            ``"asctc"`` or any), in the order of the legend; the first one's
            sizes and units are used.
        title: The figure's title; default the paper's caption.
    """
    coords = task_coordinates(_first(results))
    rows = [_TASK.get(c, (f"error of {c}", f"e_{c}", "m")) for c in coords]
    return _stacked(
        results,
        lambda r: r.X_error,
        [f"{_letter(i)} {t}" for i, (t, _, _) in enumerate(rows)],
        [f"{lab} [{_MILLI[u]}]" for _, lab, u in rows],
        title or "Figure 7: tracking errors of the end-effector",
        "lower right",
    )


def _rate_unit(units: Sequence[str]) -> str:
    """The unit of ``theta_hat`` and ``rho_hat`` (accelerations of the joints)."""
    names = list(dict.fromkeys(f"{u}/s^2" for u in units)) or ["rad/s^2"]
    return " or ".join(names)


def figure8(result: SimResult, title: str = "") -> Figure:
    """ASCTC's RBF weights, error compensators and network outputs over time.

    Args:
        result: An ASCTC record (with the signals ``weights``,
            ``theta_hat`` and ``rho_hat``).
        title: The figure's title; default the paper's caption.

    Raises:
        InvalidInputError: ``result`` has no ``weights`` signal.
    """
    plt = _plt()
    W = result.signals.get("weights")
    if W is None:
        raise InvalidInputError(
            "result", result.controller, "figure8 needs an ASCTC result (signal 'weights')"
        )
    n, L = W.shape[1], W.shape[2]
    fig, (ax_w, ax_c, ax_r) = plt.subplots(3, 1, sharex=True, figsize=(7.0, 8.0))
    colors = [JOINT_COLORS[i % len(JOINT_COLORS)] for i in range(n)]
    # W(0): the controller's w0 (a record's first row is after the first period's update)
    w0 = result.meta.get("controller_settings", {}).get("w0")
    base = float(w0) if isinstance(w0, (int, float)) and not isinstance(w0, bool) else W[0]
    dW = W - base
    for i in range(n):
        for j in range(L):
            ax_w.plot(
                result.t,
                dW[:, i, j],
                color=colors[i],
                lw=0.6,
                alpha=0.6,
                label=f"joint {i + 1}" if j == 0 else None,
            )
    ax_w.set_ylabel("W_ij - W_ij(0)")
    ax_w.set_title(
        f"(a) weights of the RBF networks, {L} per joint, W(0) = "
        + (f"{base:g}" if isinstance(base, float) else f"{W[0, 0, 0]:g} (first record)"),
        fontsize=9,
    )
    ax_w.legend(loc="upper left", ncol=n, fontsize=8)
    ax_w.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2), useOffset=False)
    th = result.signals["theta_hat"]
    rho = result.signals["rho_hat"]
    for i in range(n):
        ax_c.plot(result.t, th[:, i], color=colors[i], lw=1.2, label=f"joint {i + 1}")
        ax_r.plot(result.t, rho[:, i], color=colors[i], lw=1.2, label=f"joint {i + 1}")
    unit = _rate_unit(actuated_units(result)[:n])
    ax_c.set_ylabel(f"theta_hat [{unit}]")
    ax_c.set_title("(b) outputs of the error compensators, theta_hat (eq. 49)", fontsize=9)
    ax_r.set_ylabel(f"rho_hat [{unit}]")
    ax_r.set_title("(c) outputs of the RBF networks, rho_hat (eq. 46)", fontsize=9)
    ax_r.set_xlabel("t [s]")
    for a in (ax_w, ax_c, ax_r):
        a.grid(alpha=0.3)
    for a in (ax_c, ax_r):
        a.legend(loc="upper left", ncol=n, fontsize=8)
        a.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2), useOffset=False)
    fig.suptitle(title or "Figure 8: online tuning of ASCTC")
    fig.tight_layout()
    return fig


def save(fig: Figure, path: str | Path, dpi: int = 120) -> Path:
    """Save a figure as PNG atomically and close it.

    Args:
        fig: The figure.
        path: The PNG file to write.
        dpi: Resolution [dots per inch].

    Returns:
        ``path``, as a :class:`~pathlib.Path`.
    """
    plt = _plt()
    path = Path(path)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    plt.close(fig)
    return path


def save_all(results: Mapping[str, SimResult], out_dir: str | Path, title: str = "") -> list[Path]:
    """Figures 5-8 as ``figure5.png`` ... ``figure8.png`` in ``out_dir``.

    Figure 8 only when ``results`` has an ``"asctc"`` run.

    Args:
        results: The records by controller name (as :func:`figure5`).
        out_dir: The folder to write in.
        title: Added to each caption, in parentheses.

    Returns:
        The files written.
    """
    out = Path(out_dir)
    suffix = f" ({title})" if title else ""
    # the 3-RRR's presets all track the paper's circle; other robots any path
    path = "circle" if _is_paper_robot(_first(results)) else "path"
    paths = [
        save(figure5(results, f"Figure 5: tracking the {path}{suffix}"), out / "figure5.png"),
        save(figure6(results, f"Figure 6: joint errors{suffix}"), out / "figure6.png"),
        save(figure7(results, f"Figure 7: end-effector errors{suffix}"), out / "figure7.png"),
    ]
    if "asctc" in results:
        paths.append(
            save(figure8(results["asctc"], f"Figure 8: ASCTC tuning{suffix}"), out / "figure8.png")
        )
    return paths
