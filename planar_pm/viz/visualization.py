"""Meshcat: the closed chain in the browser, live or as one offline HTML file.

:class:`Visualizer` wraps ``pinocchio.visualize.MeshcatVisualizer`` with the
URDF's visual geometry. It closes the loops itself: :meth:`Visualizer.display`
takes active angles (forward kinematics) or a platform pose (inverse
kinematics) and shows all nine joints. It draws the base triangle and paths
as lines, replays :class:`planar_pm.SimResult` records live, with the
controllers' end-effector paths as coloured ghosts, and exports a replay as a
standalone HTML file (meshcat's static HTML, all JavaScript inlined, with an
animation and its play controls) that opens offline in any browser.

The meshcat server runs as a local subprocess (``meshcat.Visualizer()``, on
127.0.0.1); a server already running can be given by its ``zmq_url``.
"""

from __future__ import annotations

import contextlib
import io
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from planar_pm._checks import as_vector
from planar_pm._io import write_text
from planar_pm.errors import InvalidInputError
from planar_pm.robots.rrr3.robot import Robot
from planar_pm.sim.simulation import SimResult

#: Ghost colours per controller name (as the figures: CTC green, SCTC blue, ASCTC red).
GHOST_COLORS = {"ctc": 0x2CA02C, "sctc": 0x1F77B4, "asctc": 0xD62728}
_FALLBACK = (0x9467BD, 0x8C564B, 0xE377C2, 0x7F7F7F)
#: Height of the drawn lines above the plane [m], so they show over the plates.
LINE_Z = 0.012
#: Scene node of the robot's visual geometry.
ROOT = "planar_3rrr"


def _meshcat() -> Any:
    try:
        import meshcat
        import meshcat.geometry
    except ImportError as exc:  # pragma: no cover - meshcat is a declared extra
        raise InvalidInputError(
            "meshcat", None, f"meshcat is not installed (pip install 'planar_pm[viz]'): {exc}"
        ) from exc
    return meshcat


class Visualizer:
    """The robot in a meshcat scene.

    Args:
        robot: The robot to show (its URDF's visual geometry).
        zmq_url: A running meshcat server (``tcp://127.0.0.1:6000``); default:
            start one in a subprocess.
        viewer: An existing ``meshcat.Visualizer`` (overrides ``zmq_url``).
        quiet: Do not let meshcat print its URL (for file exports).
    """

    def __init__(
        self,
        robot: Robot,
        zmq_url: str | None = None,
        viewer: Any | None = None,
        quiet: bool = False,
    ) -> None:
        meshcat = _meshcat()
        from pinocchio.visualize import MeshcatVisualizer

        self.robot = robot
        self._g = meshcat.geometry
        if viewer is None:
            with contextlib.redirect_stdout(io.StringIO()) if quiet else contextlib.nullcontext():
                viewer = meshcat.Visualizer(zmq_url=zmq_url)
        self.meshcat = viewer
        self.viz = MeshcatVisualizer(robot.model, robot.visual_model, robot.visual_model)
        self.viz.initViewer(viewer=self.meshcat)
        self.viz.loadViewerModel(rootNodeName=ROOT)
        self._X = robot.home_pose.copy()
        self._draw_base()
        self._camera()

    @property
    def url(self) -> str:
        """The viewer's web address (localhost)."""
        return str(self.meshcat.url())

    def _camera(self) -> None:
        # meshcat's orbit controls always aim at the origin: move the scene
        # (robot, lines, markers) so that the base centroid sits there, and
        # look down at it from above the -y side (camera offsets are in
        # meshcat's y-up frame: (x, up, -y)).
        A = self.robot.geometry.A
        shift = pin.SE3(np.eye(3), np.r_[-A.mean(axis=0), 0.0]).homogeneous
        for node in (ROOT, "lines", "markers"):
            self.meshcat[node].set_transform(shift)
        self.meshcat["/Cameras/default/rotated/<object>"].set_property(
            "position", [0.0, 1.05, 0.55]
        )

    def _draw_base(self) -> None:
        A = self.robot.geometry.A
        pts = np.vstack([A, A[:1]])
        self.line("base_triangle", pts, 0x555555)

    def line(self, name: str, points: np.ndarray, color: int, width: float = 2.0) -> None:
        """Draw a polyline through ``points`` (N, 2 or 3) [m] under ``/lines/<name>``."""
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] not in (2, 3) or len(pts) < 2:
            raise InvalidInputError("points", points, "expected (N, 2) or (N, 3), N >= 2")
        xyz = np.column_stack((pts[:, 0], pts[:, 1], np.full(len(pts), LINE_Z)))
        g = self._g
        self.meshcat["lines"][name].set_object(
            g.Line(
                g.PointsGeometry(xyz.T.astype(np.float32)),
                g.LineBasicMaterial(color=color, linewidth=width),
            )
        )

    def marker(self, name: str, color: int, radius: float = 0.012) -> None:
        """A sphere under ``/markers/<name>`` (moved by replays)."""
        g = self._g
        self.meshcat["markers"][name].set_object(
            g.Sphere(radius), g.MeshLambertMaterial(color=color, opacity=0.85, transparent=True)
        )

    def configuration(self, q_a: object = None, X: object = None) -> np.ndarray:
        """The 9 coordinates of the assembled chain, from ``q_a`` or from ``X``."""
        if (q_a is None) == (X is None):
            raise InvalidInputError("q_a/X", (q_a, X), "give exactly one of q_a or X")
        if X is not None:
            q = self.robot.configuration_from_pose(as_vector(X, 3, "X"))
        else:
            q = self.robot.configuration(as_vector(q_a, 3, "q_a"), guess=self._X)
        self._X = q[6:9]
        return q

    def display(self, q_a: object = None, X: object = None) -> np.ndarray:
        """Show the robot at active angles ``q_a`` or platform pose ``X``.

        Returns:
            The configuration shown, ``[q_a, q_p, X]`` (9,).
        """
        q = self.configuration(q_a, X)
        self.viz.display(self.robot.to_pinocchio(q))
        return q

    def _setup_replay(self, results: Sequence[SimResult]) -> list[str]:
        if not results:
            raise InvalidInputError("results", results, "nothing to replay")
        names = []
        for k, res in enumerate(results):
            if not isinstance(res, SimResult):
                raise InvalidInputError("results", res, "expected planar_pm.SimResult records")
            name = res.controller if res.controller not in names else f"{res.controller}{k}"
            names.append(name)
            color = GHOST_COLORS.get(res.controller, _FALLBACK[k % len(_FALLBACK)])
            self.line(f"path_{name}", res.X[:, :2], color)
            self.marker(name, color)
        ref = results[0].X_ref
        if np.isfinite(ref).all():
            self.line("reference", ref[:, :2], 0x000000, width=1.0)
        return names

    def _frames(self, res: SimResult, fps: float, speed: float) -> np.ndarray:
        duration = float(res.t[-1] - res.t[0]) if len(res) > 1 else 0.0
        n = max(1, int(duration / speed * fps) + 1)
        times = res.t[0] + np.arange(n) * speed / fps
        return np.searchsorted(res.t, np.minimum(times, res.t[-1]), side="left")

    def _place(
        self, viewer: Any, results: Sequence[SimResult], names: list[str], k: list[int]
    ) -> None:
        first = results[0]
        q = np.r_[
            first.q_a[k[0]],
            self.robot.passive_angles(first.q_a[k[0]], first.X[k[0]]),
            first.X[k[0]],
        ]
        saved = self.viz.viewer
        self.viz.viewer = viewer
        try:
            self.viz.display(self.robot.to_pinocchio(q))
        finally:
            self.viz.viewer = saved
        for name, res, i in zip(names, results, k):
            x, y = res.X[i, :2]
            viewer["markers"][name].set_transform(
                pin.SE3(np.eye(3), np.array([x, y, LINE_Z])).homogeneous
            )

    def replay(
        self, results: SimResult | Sequence[SimResult], speed: float = 1.0, fps: float = 30.0
    ) -> None:
        """Play records live (blocking): the robot of the first, ghosts of all.

        Args:
            results: One record or several (e.g. the three controllers).
            speed: Playback speed, 1 = real time.
            fps: Frames per second.
        """
        rs = [results] if isinstance(results, SimResult) else list(results)
        names = self._setup_replay(rs)
        frames = [self._frames(r, fps, speed) for r in rs]
        n = max(len(f) for f in frames)
        start = time.perf_counter()
        for j in range(n):
            k = [int(f[min(j, len(f) - 1)]) for f in frames]
            self._place(self.meshcat, rs, names, k)
            wait = start + (j + 1) / fps - time.perf_counter()
            if wait > 0:
                time.sleep(wait)

    def animate(
        self, results: SimResult | Sequence[SimResult], speed: float = 1.0, fps: float = 20.0
    ) -> int:
        """Load the replay as a meshcat animation (play controls in the page).

        Returns:
            The number of frames.
        """
        from meshcat.animation import Animation

        rs = [results] if isinstance(results, SimResult) else list(results)
        names = self._setup_replay(rs)
        frames = [self._frames(r, fps, speed) for r in rs]
        n = max(len(f) for f in frames)
        anim = Animation(default_framerate=fps)
        for j in range(n):
            k = [int(f[min(j, len(f) - 1)]) for f in frames]
            with anim.at_frame(self.meshcat, j) as frame:
                self._place(frame, rs, names, k)
        self.meshcat.set_animation(anim, play=True, repetitions=1)
        # show the first frame also as the static scene
        self._place(self.meshcat, rs, names, [int(f[0]) for f in frames])
        return n

    def static_html(self) -> str:
        """The scene as one standalone HTML page (meshcat's static HTML)."""
        return str(self.meshcat.static_html())

    def export_html(
        self,
        results: SimResult | Sequence[SimResult],
        path: str | Path,
        speed: float = 1.0,
        fps: float = 20.0,
    ) -> Path:
        """Write a standalone HTML replay of ``results`` to ``path`` (atomically)."""
        self.animate(results, speed=speed, fps=fps)
        return write_text(path, self.static_html())

    def close(self) -> None:
        """Stop the meshcat server this visualizer started, if any."""
        window: Any = getattr(self.meshcat, "window", None)
        proc = getattr(window, "server_proc", None)
        if proc is not None:
            proc.kill()
            proc.wait()
            window.server_proc = None

    def __enter__(self) -> Visualizer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def load_results(paths: Sequence[str | Path]) -> list[SimResult]:
    """Read several ``.npz`` records (clear errors for bad files)."""
    return [SimResult.load(p) for p in paths]
