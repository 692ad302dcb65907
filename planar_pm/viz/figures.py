"""Figures in the layout of the paper's Figures 5-8 (matplotlib, PNG).

* Figure 5: the platform's path in the plane, the reference circle and the
  three controllers, ``A0`` marked, with a zoom on the start.
* Figure 6: the joint errors ``e_i = q_dai - q_ai`` [mrad].
* Figure 7: the platform errors in x, y [mm] and phi [mrad].
* Figure 8: (a) the RBF weights of ASCTC, (b) the error compensators'
  outputs ``theta_hat`` (and the network outputs ``rho_hat``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from planar_pm._io import atomic_path
from planar_pm.errors import InvalidInputError
from planar_pm.sim.simulation import SimResult

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: The paper's colours: CTC green, SCTC blue, ASCTC red.
COLORS = {"ctc": "tab:green", "sctc": "tab:blue", "asctc": "tab:red"}
LABELS = {"ctc": "CTC", "sctc": "SCTC", "asctc": "ASCTC"}


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _style(name: str) -> dict[str, object]:
    return {"color": COLORS.get(name, None), "label": LABELS.get(name, name), "lw": 1.2}


def figure5(results: Mapping[str, SimResult], title: str = "") -> Figure:
    """The path in the plane, reference and controllers, ``A0`` marked; zoom on the start."""
    plt = _plt()
    fig, (ax, zoom) = plt.subplots(
        1, 2, figsize=(10.0, 5.4), gridspec_kw={"width_ratios": [1.6, 1.0]}
    )
    first = next(iter(results.values()))
    a0, ref0 = first.X[0], first.X_ref[0]
    for a in (ax, zoom):
        a.plot(first.X_ref[:, 0], first.X_ref[:, 1], "k--", lw=1.0, label="reference")
        for name, r in results.items():
            a.plot(r.X[:, 0], r.X[:, 1], **_style(name))
        a.plot(a0[0], a0[1], "ko", ms=5)
        a.annotate("A0", (a0[0], a0[1]), textcoords="offset points", xytext=(6, 4))
        a.set_xlabel("x [m]")
        a.set_aspect("equal", adjustable="datalim")
        a.grid(alpha=0.3)
    ax.set_ylabel("y [m]")
    ax.legend(loc="lower left")
    ax.set_title("path of the platform centre P", fontsize=10)
    cx, cy = 0.5 * (a0[0] + ref0[0]), 0.5 * (a0[1] + ref0[1])
    half = max(abs(a0[0] - ref0[0]), abs(a0[1] - ref0[1]), 2e-3) * 0.8
    zoom.set_xlim(cx - half, cx + half)
    zoom.set_ylim(cy - half, cy + half)
    zoom.set_aspect("equal", adjustable="box")
    zoom.set_title("zoom on the start", fontsize=10)
    zoom.ticklabel_format(useOffset=False)
    zoom.locator_params(nbins=4)
    fig.suptitle(title or "Figure 5: tracking the circle")
    fig.tight_layout()
    return fig


def _three_errors(
    results: Mapping[str, SimResult],
    signal: Callable[[SimResult], np.ndarray],
    titles: tuple[str, str, str],
    ylabels: tuple[str, str, str],
    suptitle: str,
    legend: str,
) -> Figure:
    """Three stacked panels of ``1e3 * signal(result)[:, i]`` against time."""
    plt = _plt()
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(7.0, 7.0))
    for i, ax in enumerate(axes):
        for name, r in results.items():
            ax.plot(r.t, 1e3 * signal(r)[:, i], **_style(name))
        ax.set_ylabel(ylabels[i])
        ax.set_title(titles[i], fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].legend(loc=legend, ncol=3, fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(suptitle)
    fig.tight_layout()
    return fig


def figure6(results: Mapping[str, SimResult], title: str = "") -> Figure:
    """Joint errors of the three active joints [mrad]."""
    return _three_errors(
        results,
        lambda r: r.e,
        (
            "(a) error of active joint 1",
            "(b) error of active joint 2",
            "(c) error of active joint 3",
        ),
        ("e1 [mrad]", "e2 [mrad]", "e3 [mrad]"),
        title or "Figure 6: tracking errors in active joint space",
        "upper right",
    )


def figure7(results: Mapping[str, SimResult], title: str = "") -> Figure:
    """Platform errors: x, y [mm], phi [mrad]."""
    return _three_errors(
        results,
        lambda r: r.X_error,
        ("(a) error in the x direction", "(b) error in the y direction", "(c) error of phi"),
        ("e_x [mm]", "e_y [mm]", "e_phi [mrad]"),
        title or "Figure 7: tracking errors of the end-effector",
        "lower right",
    )


def figure8(result: SimResult, title: str = "") -> Figure:
    """ASCTC's RBF weights, error compensators and network outputs over time."""
    plt = _plt()
    W = result.signals.get("weights")
    if W is None:
        raise InvalidInputError(
            "result", result.controller, "figure8 needs an ASCTC result (signal 'weights')"
        )
    fig, (ax_w, ax_c, ax_r) = plt.subplots(3, 1, sharex=True, figsize=(7.0, 8.0))
    colors = ("tab:red", "tab:blue", "tab:green")
    dW = W - W[0]
    for i in range(W.shape[1]):
        for j in range(W.shape[2]):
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
        f"(a) weights of the RBF networks, 25 per joint, W(0) = {W[0, 0, 0]:g}", fontsize=9
    )
    ax_w.legend(loc="upper left", ncol=3, fontsize=8)
    ax_w.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2), useOffset=False)
    th = result.signals["theta_hat"]
    rho = result.signals["rho_hat"]
    for i in range(3):
        ax_c.plot(result.t, th[:, i], color=colors[i], lw=1.2, label=f"joint {i + 1}")
        ax_r.plot(result.t, rho[:, i], color=colors[i], lw=1.2, label=f"joint {i + 1}")
    ax_c.set_ylabel("theta_hat [rad/s^2]")
    ax_c.set_title("(b) outputs of the error compensators, theta_hat (eq. 49)", fontsize=9)
    ax_r.set_ylabel("rho_hat [rad/s^2]")
    ax_r.set_title("(c) outputs of the RBF networks, rho_hat (eq. 46)", fontsize=9)
    ax_r.set_xlabel("t [s]")
    for a in (ax_w, ax_c, ax_r):
        a.grid(alpha=0.3)
    for a in (ax_c, ax_r):
        a.legend(loc="upper left", ncol=3, fontsize=8)
        a.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2), useOffset=False)
    fig.suptitle(title or "Figure 8: online tuning of ASCTC")
    fig.tight_layout()
    return fig


def save(fig: Figure, path: str | Path, dpi: int = 120) -> Path:
    """Save a figure as PNG atomically and close it."""
    plt = _plt()
    path = Path(path)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    plt.close(fig)
    return path


def save_all(results: Mapping[str, SimResult], out_dir: str | Path, title: str = "") -> list[Path]:
    """Figures 5-8 as ``figure5.png`` ... ``figure8.png`` in ``out_dir``."""
    out = Path(out_dir)
    suffix = f" ({title})" if title else ""
    paths = [
        save(figure5(results, f"Figure 5: tracking the circle{suffix}"), out / "figure5.png"),
        save(figure6(results, f"Figure 6: joint errors{suffix}"), out / "figure6.png"),
        save(figure7(results, f"Figure 7: end-effector errors{suffix}"), out / "figure7.png"),
    ]
    if "asctc" in results:
        paths.append(
            save(figure8(results["asctc"], f"Figure 8: ASCTC tuning{suffix}"), out / "figure8.png")
        )
    return paths
