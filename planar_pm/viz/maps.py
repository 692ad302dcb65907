"""Figures of the kinematic analysis: workspace and singularity maps, performance maps.

* :func:`plot_workspace`: the reachable set of one orientation and working
  mode, shaded by ``|parallel determinant|``, with the parallel (Type 2)
  singularity curves, the workspace boundary (where a leg of the RRR kinds
  reaches its serial singularity), the singularity-free region around home
  and its largest disc, the base joints, the home pose and a path.
* :func:`plot_performance`: the kinematic condition map and, when computed,
  the effort map.
* :func:`plot_orientation`: the share of an orientation range reachable at
  each point, with the total and maximal workspaces' outlines.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from planar_pm.viz.figures import _plt, save

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from planar_pm.core.maps import OrientationWorkspace, WorkspaceMap
    from planar_pm.core.robot import ParallelRobot


def _extent(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float, float]:
    dx, dy = (x[1] - x[0]) / 2.0, (y[1] - y[0]) / 2.0
    return (x[0] - dx, x[-1] + dx, y[0] - dy, y[-1] + dy)


def _decorate(
    ax: Any, wmap: Any, robot: ParallelRobot | None, path: np.ndarray | None, label: str = "path"
) -> None:
    b = robot.base_points() if robot is not None else np.zeros((0, 2))
    if len(b):
        ax.plot(b[:, 0], b[:, 1], "ks", ms=7, label="base joints")
    ax.plot(wmap.home[0], wmap.home[1], "*", color="gold", mec="k", ms=13, label="home")
    if path is not None:
        ax.plot(path[:, 0], path[:, 1], "-", color="tab:blue", lw=2, label=label)
    if robot is not None and len(b):  # show the base joints even outside the grid
        pad = 0.04 * max(wmap.x[-1] - wmap.x[0], wmap.y[-1] - wmap.y[0])
        ax.set_xlim(min(wmap.x[0], b[:, 0].min() - pad), max(wmap.x[-1], b[:, 0].max() + pad))
        ax.set_ylim(min(wmap.y[0], b[:, 1].min() - pad), max(wmap.y[-1], b[:, 1].max() + pad))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")


def _title(wmap: WorkspaceMap, what: str) -> str:
    mode = "default" if wmap.modes is None else str(tuple(np.asarray(wmap.modes).tolist()))
    phi = "" if wmap.phi is None else f", phi = {wmap.phi:.3g} rad"
    # two lines: one would run under the colour bar on a square map
    return f"{wmap.robot}: {what}\n{phi.removeprefix(', ')}{', ' if phi else ''}working mode {mode}"


def plot_workspace(
    wmap: WorkspaceMap,
    robot: ParallelRobot | None = None,
    path: np.ndarray | None = None,
    ax: Any = None,
    path_label: str = "path",
) -> Figure:
    """The reachable set, singularity curves and singularity-free region (see the module).

    Args:
        wmap: The map (:meth:`planar_pm.ParallelRobot.workspace`).
        robot: The robot, for its base joints; ``None`` draws none.
        path: A path (k, 2) [m] to draw, or ``None``.
        ax: The matplotlib axes to draw on; default a new figure.
        path_label: The path's legend entry (say its orientation if it
            differs from the map's).

    Returns:
        The figure (``ax``'s when given).
    """
    plt = _plt()
    if ax is None:
        fig, ax = plt.subplots(figsize=(7.5, 7.2))
    else:
        fig = ax.figure
    shade = np.ma.masked_invalid(np.abs(wmap.parallel))
    im = ax.imshow(
        shade,
        origin="lower",
        extent=_extent(wmap.x, wmap.y),
        cmap="viridis",
        vmin=0.0,
        vmax=max(float(shade.max()) if shade.count() else 1.0, 1e-9),
        interpolation="nearest",
    )
    fig.colorbar(im, ax=ax, label="|parallel determinant| (0: Type 2 singular)", shrink=0.8)
    if wmap.free.any():
        ax.contour(
            wmap.x,
            wmap.y,
            wmap.free.astype(float),
            [0.5],
            colors="tab:cyan",
            linewidths=1.6,
            linestyles="--",
        )
        ax.plot(
            [],
            [],
            "--",
            color="tab:cyan",
            label=f"singularity-free region about home ({wmap.free_area:.3g} m^2)",
        )
        circ = plt.Circle(
            wmap.home[:2], wmap.free_radius, fill=False, color="tab:orange", lw=1.4, ls=":"
        )
        ax.add_patch(circ)
        ax.plot(
            [],
            [],
            ":",
            color="tab:orange",
            label=f"largest disc about home, r = {wmap.free_radius:.3g} m",
        )
    for k, line in enumerate(wmap.boundary()):
        ax.plot(
            line[:, 0], line[:, 1], "k-", lw=1.2, label="workspace boundary" if k == 0 else None
        )
    for k, line in enumerate(wmap.curves("parallel")):
        ax.plot(
            line[:, 0],
            line[:, 1],
            "r-",
            lw=1.8,
            label="parallel (Type 2) singularity" if k == 0 else None,
        )
    for k, line in enumerate(wmap.curves("serial")):
        ax.plot(
            line[:, 0],
            line[:, 1],
            "m-",
            lw=1.8,
            label="serial (Type 1) singularity" if k == 0 else None,
        )
    _decorate(ax, wmap, robot, path, path_label)
    ax.set_facecolor("0.85")
    if not wmap.reachable.any():
        ax.text(0.5, 0.5, "nothing reachable here", transform=ax.transAxes, ha="center")
    ax.set_title(_title(wmap, "workspace and singularities"), fontsize=10)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=3, fontsize=7)
    fig.tight_layout()
    return fig


def plot_performance(
    wmap: WorkspaceMap,
    robot: ParallelRobot | None = None,
    path: np.ndarray | None = None,
    path_label: str = "path",
) -> Figure:
    """The kinematic condition map and, if computed, the effort map.

    Args:
        wmap: The map (:meth:`planar_pm.ParallelRobot.workspace`); its
            ``effort`` adds the second panel.
        robot: The robot, for its base joints; ``None`` draws none.
        path: A path (k, 2) [m] to draw, or ``None``.
        path_label: The path's legend entry.
    """
    plt = _plt()
    n = 2 if wmap.effort is not None else 1
    fig, axes = plt.subplots(1, n, figsize=(6.8 * n, 6.6), squeeze=False)
    ax = axes[0, 0]
    im = ax.imshow(
        np.ma.masked_invalid(wmap.condition),
        origin="lower",
        extent=_extent(wmap.x, wmap.y),
        cmap="magma",
        vmin=0.0,
        vmax=1.0,
        interpolation="nearest",
    )
    what = (
        "1 / cond(dq_a / d(x, y))"
        if wmap.phi is None
        else f"1 / cond(dq_a / d(x, y, L phi)), L = {wmap.length:.3g} m"
    )
    fig.colorbar(im, ax=ax, label=what, shrink=0.8)
    _decorate(ax, wmap, robot, path, path_label)
    ax.set_facecolor("0.85")
    ax.set_title(_title(wmap, "kinematic conditioning"), fontsize=9)
    if wmap.effort is not None:
        ax = axes[0, 1]
        from matplotlib.colors import LogNorm

        e = np.ma.masked_invalid(wmap.effort)
        lo, hi = (
            (float(np.nanpercentile(wmap.effort, 1)), float(np.nanpercentile(wmap.effort, 99)))
            if e.count()
            else (1.0, 10.0)
        )
        lo = max(lo, 1e-12)
        im = ax.imshow(
            e,
            origin="lower",
            extent=_extent(wmap.x, wmap.y),
            cmap="cividis_r",
            norm=LogNorm(vmin=lo, vmax=max(hi, 2.0 * lo)),
            interpolation="nearest",
        )
        fig.colorbar(
            im,
            ax=ax,
            shrink=0.8,
            label=f"largest effort per unit task acceleration [{wmap.effort_unit}]",
        )
        _decorate(ax, wmap, robot, path, path_label)
        ax.set_facecolor("0.85")
        ax.set_title(_title(wmap, "effort at rest (dark: weak)"), fontsize=9)
    for a in axes.ravel():
        a.legend(loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=3, fontsize=7)
    fig.tight_layout()
    return fig


def plot_orientation(
    ows: OrientationWorkspace, robot: ParallelRobot | None = None, title: str = ""
) -> Figure:
    """Share of the orientation range reachable per point; total and maximal outlines.

    Args:
        ows: The orientation workspace
            (:meth:`planar_pm.ParallelRobot.orientation_workspace`).
        robot: The robot, for its base joints and name; ``None`` draws none.
        title: The figure's title; default the robot and the orientation range.
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.0, 6.2))
    im = ax.imshow(
        np.ma.masked_equal(ows.fraction, 0.0),
        origin="lower",
        extent=_extent(ows.x, ows.y),
        cmap="Blues",
        vmin=0.0,
        vmax=1.0,
        interpolation="nearest",
    )
    fig.colorbar(im, ax=ax, label="share of the orientations reachable", shrink=0.8)
    for field, style, label in (
        (ows.total, "k-", "total orientation"),
        (ows.maximal, "k--", "maximal"),
    ):
        if field.any():
            ax.contour(
                ows.x,
                ows.y,
                field.astype(float),
                [0.5],
                colors="k",
                linestyles=style[1:],
                linewidths=1.2,
            )
            ax.plot([], [], style, label=f"{label} workspace")
    if robot is not None:
        b = robot.base_points()
        ax.plot(b[:, 0], b[:, 1], "ks", ms=7, label="base joints")
        if len(b):
            pad = 0.04 * max(ows.x[-1] - ows.x[0], ows.y[-1] - ows.y[0])
            ax.set_xlim(min(ows.x[0], b[:, 0].min() - pad), max(ows.x[-1], b[:, 0].max() + pad))
            ax.set_ylim(min(ows.y[0], b[:, 1].min() - pad), max(ows.y[-1], b[:, 1].max() + pad))
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    lo, hi = float(ows.phis[0]), float(ows.phis[-1])
    ax.set_title(
        title
        or (f"{robot.name}: " if robot is not None else "")
        + f"orientation workspace, phi in [{lo:.3g}, {hi:.3g}] rad ({len(ows.phis)} samples)",
        fontsize=10,
    )
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    return fig


def save_maps(
    robot: ParallelRobot,
    wmap: WorkspaceMap,
    out_dir: str | Path,
    path: np.ndarray | None = None,
    ows: OrientationWorkspace | None = None,
    stem: str = "",
    path_label: str = "path",
) -> list[Path]:
    """Write the PNGs of :func:`plot_workspace`, :func:`plot_performance` (and orientation).

    Args:
        robot: The robot.
        wmap: Its workspace map.
        out_dir: The folder to write in.
        path: A path (k, 2) [m] to draw on both maps, or ``None``.
        ows: An orientation workspace to plot too (:func:`plot_orientation`),
            or ``None``.
        stem: Prefix of the file names: ``<stem>workspace.png``,
            ``<stem>performance.png``, ``<stem>orientation.png``.
        path_label: The path's legend entry.

    Returns:
        The files written.
    """
    out = Path(out_dir)
    plt = _plt()
    written = []
    for name, fig in (
        ("workspace", plot_workspace(wmap, robot, path, path_label=path_label)),
        ("performance", plot_performance(wmap, robot, path, path_label)),
    ):
        written.append(save(fig, out / f"{stem}{name}.png"))
        plt.close(fig)
    if ows is not None:
        fig = plot_orientation(ows, robot)
        written.append(save(fig, out / f"{stem}orientation.png"))
        plt.close(fig)
    return written
