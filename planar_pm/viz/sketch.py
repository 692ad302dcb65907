"""A robot's configuration drawn in its plane, as an RGB image (``render_mode="rgb_array"``).

The drawing of :mod:`planar_pm.envs`' environments, and of anything that
wants one picture of a configuration without a browser: the open chain's
links as segments from each joint to its children and to the frames it
carries (the loops' cut points meet, since the chain is assembled), the base
points, the task path and its current target, on matplotlib's Agg canvas.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from planar_pm.core.robot import ParallelRobot
from planar_pm.errors import InvalidInputError


def _segments(robot: ParallelRobot, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """The links as ``(start, end)`` points in the plane, from the joints' and frames' origins.

    A ground joint's segment (from the origin) is left out, it is a base
    point; so is a massless joint's, which is virtual (the platform's ``x, y``
    sliders of the equivalent open chain).
    """
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    out = []
    for j in range(1, model.njoints):
        p = model.parents[j]
        if p == 0 or model.inertias[j].mass == 0.0:
            continue  # on the ground (a base point), or virtual (a platform's x, y sliders)
        a, b = data.oMi[p].translation[:2], data.oMi[j].translation[:2]
        if np.hypot(*(b - a)) > 1e-9:
            out.append((a.copy(), b.copy()))
    for k, f in enumerate(model.frames):
        j = f.parentJoint
        if j == 0 or f.type == pin.FrameType.JOINT:
            continue
        a, b = data.oMi[j].translation[:2], data.oMf[k].translation[:2]
        if np.hypot(*(b - a)) > 1e-9:
            out.append((a.copy(), b.copy()))
    return out


def robot_image(
    robot: ParallelRobot,
    q: object,
    *,
    path: object = None,
    target: object = None,
    size: tuple[int, int] = (480, 480),
    title: str = "",
) -> np.ndarray:
    """The configuration ``q`` of ``robot`` drawn in its plane: an RGB image (H, W, 3), uint8.

    Args:
        robot: The robot.
        q: Full configuration (nq,), Pinocchio order [rad or m].
        path: Task path to draw under it, (K, 2) or (K, task_dim) points
            [m] (the first two coordinates are used), or ``None``.
        target: The current task target (2,) or (task_dim,) [m], or ``None``.
        size: ``(width, height)`` in pixels.
        title: A line above the drawing.

    Raises:
        InvalidInputError: ``q`` of the wrong size, or a bad ``size``.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    qv = np.asarray(q, dtype=float).reshape(-1)
    if qv.shape != (robot.nq,) or not np.isfinite(qv).all():
        raise InvalidInputError("q", q, f"expected {robot.nq} finite coordinates")
    try:
        w, h = (int(s) for s in size)
    except (TypeError, ValueError):
        raise InvalidInputError("size", size, "expected (width, height) in pixels") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise InvalidInputError("size", size, "expected 16..4096 pixels each way")
    fig = Figure(figsize=(w / 100.0, h / 100.0), dpi=100)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.02, 0.02, 0.96, 0.9 if title else 0.96))
    pts: list[np.ndarray] = []
    if path is not None:
        P = np.asarray(path, dtype=float)
        P = P.reshape(-1, P.shape[-1])[:, :2]
        ax.plot(P[:, 0], P[:, 1], color="0.7", lw=1.0, zorder=1)
        pts.append(P)
    base = robot.base_points()
    if len(base):
        from planar_pm.viz.visualization import polygon

        ring = polygon(base)
        ring = np.vstack((ring, ring[:1])) if len(ring) > 2 else ring
        ax.plot(ring[:, 0], ring[:, 1], "-", color="0.6", lw=1.0, zorder=1)
        ax.plot(base[:, 0], base[:, 1], "s", color="0.25", ms=7, zorder=3)
        pts.append(base)
    for a, b in _segments(robot, qv):
        ax.plot([a[0], b[0]], [a[1], b[1]], "-o", color="tab:blue", lw=3, ms=4, zorder=2)
        pts.append(np.array([a, b]))
    if target is not None:
        t = np.asarray(target, dtype=float).reshape(-1)[:2]
        ax.plot([t[0]], [t[1]], "x", color="tab:red", ms=10, mew=2, zorder=4)
        pts.append(t[None, :])
    allp = np.vstack(pts) if pts else np.zeros((1, 2))
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    c, r = 0.5 * (lo + hi), 0.55 * float(max(hi - lo)) + 1e-3
    ax.set_xlim(c[0] - r * w / h, c[0] + r * w / h)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        fig.suptitle(title, fontsize=9)
    canvas.draw()
    img: Any = np.asarray(canvas.buffer_rgba())
    return np.ascontiguousarray(img[:, :, :3])
