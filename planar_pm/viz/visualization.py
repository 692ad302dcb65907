"""Meshcat: the closed chain in the browser, live or as one offline HTML file.

:class:`Visualizer` wraps ``pinocchio.visualize.MeshcatVisualizer`` with the
URDF's visual geometry of any robot of the core
(:class:`planar_pm.ParallelRobot`: the 3-RRR, the 3-RPR, the five-bar, a
robot from a URDF and its loop file). It closes the loops itself:
:meth:`Visualizer.display` takes actuated coordinates (forward kinematics
from the configuration last shown), a task pose (inverse kinematics) or a
full configuration, and shows every joint. It draws the base (the revolute
joints on the ground, joined) and paths as lines, replays
:class:`planar_pm.SimResult` records live, with the controllers' task-point
paths as coloured ghosts, and exports a replay as a standalone HTML file
(meshcat's static HTML, all JavaScript inlined, with an animation and its
play controls) that opens offline in any browser.

:meth:`Visualizer.for_result` builds the visualizer on the robot a record
was run on (``result.robot()``).

The meshcat server runs as a local subprocess (``meshcat.Visualizer()``, on
127.0.0.1); a server already running can be given by its ``zmq_url``.
"""

from __future__ import annotations

import contextlib
import io
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from planar_pm._checks import as_vector
from planar_pm._io import write_text
from planar_pm.core.robot import ParallelRobot
from planar_pm.errors import (
    AssemblyError,
    InvalidInputError,
    ResultFileError,
    SingularConfigurationError,
    UnreachablePoseError,
)
from planar_pm.sim.simulation import SimResult

#: Ghost colours per controller name, as in the figures (CTC green, SCTC blue, ASCTC red).
GHOST_COLORS = {"ctc": 0x2CA02C, "sctc": 0x1F77B4, "asctc": 0xD62728}
_FALLBACK = (0x9467BD, 0x8C564B, 0xE377C2, 0x7F7F7F)
#: Height of the drawn lines above the plane [m], so they show over the plates.
LINE_Z = 0.012
#: Scene node of the paper's 3-RRR's visual geometry (every robot's is its ``name``).
ROOT = "planar_3rrr"
#: Camera offset from the view centre in meshcat's y-up frame ``(x, up, -y)``
#: [m], for a robot of size :data:`CAMERA_SIZE`; scaled with the robot's size.
CAMERA = (0.0, 1.05, 0.55)
#: Size (largest distance of a frame from the view centre at the home
#: configuration) of the paper's 3-RRR [m], for which :data:`CAMERA` was set.
CAMERA_SIZE = 0.7625433517334437
_MODE_TOL = 1e-6


def _meshcat() -> Any:
    try:
        import meshcat
        import meshcat.geometry
    except ImportError as exc:  # pragma: no cover - meshcat is a declared extra
        raise InvalidInputError(
            "meshcat", None, f"meshcat is not installed (pip install 'planar_pm[viz]'): {exc}"
        ) from exc
    return meshcat


def _results(results: SimResult | Sequence[SimResult]) -> list[SimResult]:
    return [results] if isinstance(results, SimResult) else list(results)


def polygon(points: np.ndarray) -> np.ndarray:
    """``points`` (k, 2); four or more sorted by angle about their centroid (no crossing).

    Args:
        points: The points, e.g. :meth:`planar_pm.ParallelRobot.base_points`.
    """
    if len(points) < 4:
        return points
    d = points - points.mean(axis=0)
    return points[np.argsort(np.arctan2(d[:, 1], d[:, 0]), kind="stable")]


class Visualizer:
    """Any robot of the core in a meshcat scene.

    Args:
        robot: The robot to show (its URDF's visual geometry), a
            :class:`planar_pm.ParallelRobot` (e.g. ``result.robot()``).
        zmq_url: A running meshcat server (``tcp://127.0.0.1:6000``); default:
            start one in a subprocess.
        viewer: An existing ``meshcat.Visualizer`` (overrides ``zmq_url``).
        quiet: Do not let meshcat print its URL (for file exports).

    Attributes:
        robot: The robot shown.
        root: Scene node of its visual geometry.
        base: The base points drawn (:meth:`planar_pm.ParallelRobot.base_points`
            as a :func:`polygon`), (m, 2) [m].
        center: The scene point moved to the origin (the camera's target),
            midway between the base points' centroid and the home task
            point (the 3-RRR's base centroid), (2,) [m].
    """

    def __init__(
        self,
        robot: ParallelRobot,
        zmq_url: str | None = None,
        viewer: Any | None = None,
        quiet: bool = False,
    ) -> None:
        if not isinstance(robot, ParallelRobot):
            raise InvalidInputError(
                "robot", robot, "expected a planar_pm robot (planar_pm.load_robot, result.robot())"
            )
        meshcat = _meshcat()
        from pinocchio.visualize import MeshcatVisualizer

        self.robot = robot
        self._g = meshcat.geometry
        if viewer is None:
            with contextlib.redirect_stdout(io.StringIO()) if quiet else contextlib.nullcontext():
                viewer = meshcat.Visualizer(zmq_url=zmq_url)
        self.meshcat = viewer
        self.root = str(robot.name).replace("/", "_")
        self.viz = MeshcatVisualizer(robot.model, robot.visual_model, robot.visual_model)
        self.viz.initViewer(viewer=self.meshcat)
        self.viz.loadViewerModel(rootNodeName=self.root)
        self._q = self._home()
        self._frame_q: dict[int, np.ndarray] = {}
        self.base = polygon(robot.base_points())
        self.center = self._center()
        self._draw_base()
        self._camera()

    @classmethod
    def for_result(
        cls,
        results: SimResult | Sequence[SimResult],
        robot: ParallelRobot | None = None,
        **kwargs: Any,
    ) -> Visualizer:
        """A visualizer of the robot recorded in the first result (``result.robot()``).

        Args:
            results: One record or several (the first one's robot is used).
            robot: The robot for a record written before results recorded
                their robot (``ResultFileError`` without it).
            **kwargs: For :class:`Visualizer` (``quiet``, ``zmq_url``, ``viewer``).

        Raises:
            InvalidInputError: No results, or not :class:`planar_pm.SimResult`.
            ResultFileError: The first record names no robot and none is given.
        """
        rs = _results(results)
        if not rs or not isinstance(rs[0], SimResult):
            raise InvalidInputError("results", results, "expected planar_pm.SimResult records")
        try:
            recorded = rs[0].robot()
        except ResultFileError:
            if robot is None:
                raise
            recorded = robot
        return cls(recorded, **kwargs)

    @property
    def url(self) -> str:
        """The viewer's web address (localhost)."""
        return str(self.meshcat.url())

    def _home(self) -> np.ndarray:
        """The assembled home configuration (Pinocchio order), or the declared one."""
        r = self.robot
        if r.has_task:
            with contextlib.suppress(UnreachablePoseError, SingularConfigurationError):
                return r.pose_configuration(r.home_pose, check=False)
        return r.home_configuration

    def _center(self) -> np.ndarray:
        """The view centre: midway between the base centroid and the home task point.

        For the 3-RRR and the 3-RPR the home task point is the base centroid
        (so this is the base centroid); a five-bar's task point works above
        its base, and this centres the whole linkage.
        """
        r = self.robot
        home = None
        if r.has_task:
            with contextlib.suppress(InvalidInputError):
                home = np.asarray(r.task_pose(self._q)[:2], dtype=float)
        if len(self.base) == 0:
            return np.zeros(2) if home is None else home
        c = np.asarray(self.base.mean(axis=0), dtype=float)
        return c if home is None else 0.5 * (c + home)

    def _size(self) -> float:
        """Largest distance of a frame from :attr:`center` at the home configuration [m]."""
        model = self.robot.model
        data = model.createData()
        pin.framesForwardKinematics(model, data, self._q)
        pts = np.array([f.translation[:2] for f in data.oMf]) - self.center
        size = float(np.hypot(pts[:, 0], pts[:, 1]).max()) if len(pts) else 0.0
        return size if size > 1e-3 else CAMERA_SIZE

    def _camera(self) -> None:
        # meshcat's orbit controls always aim at the origin: move the scene
        # (robot, lines, markers) so that the view centre sits there, and
        # look down at it from above the -y side (camera offsets are in
        # meshcat's y-up frame: (x, up, -y)), from a distance that fits the
        # robot's size.
        shift = pin.SE3(np.eye(3), np.r_[-self.center, 0.0]).homogeneous
        for node in (self.root, "lines", "markers"):
            self.meshcat[node].set_transform(shift)
        scale = self._size() / CAMERA_SIZE
        self.meshcat["/Cameras/default/rotated/<object>"].set_property(
            "position", [c * scale for c in CAMERA]
        )

    def _draw_base(self) -> None:
        pts = self.base
        if len(pts) >= 3:
            self.line(
                "base_triangle" if len(pts) == 3 else "base", np.vstack([pts, pts[:1]]), 0x555555
            )
        elif len(pts) == 2:
            self.line("base", pts, 0x555555)

    def line(self, name: str, points: np.ndarray, color: int, width: float = 2.0) -> None:
        """Draw a polyline through ``points`` (N, 2 or 3) [m] under ``/lines/<name>``.

        Args:
            name: The line's scene node under ``/lines`` (drawing the same
                name again replaces it).
            points: Points (N, 2) or (N, 3) [m], N >= 2; drawn at height
                :data:`LINE_Z` (a z column is ignored).
            color: RGB colour as an integer (``0xRRGGBB``).
            width: Line width [pixels] (WebGL in most browsers draws 1 whatever the value).
        """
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
        """A sphere under ``/markers/<name>`` (moved by replays).

        Args:
            name: The marker's scene node under ``/markers``.
            color: RGB colour as an integer (``0xRRGGBB``).
            radius: Sphere radius [m].
        """
        g = self._g
        self.meshcat["markers"][name].set_object(
            g.Sphere(radius), g.MeshLambertMaterial(color=color, opacity=0.85, transparent=True)
        )

    # -- configurations ---------------------------------------------------------------

    def full_configuration(
        self, q_a: object = None, X: object = None, q: object = None
    ) -> np.ndarray:
        """The assembled configuration (nq,), Pinocchio order, from one of ``q_a``, ``X``, ``q``.

        ``q_a``: forward kinematics from the configuration last shown (its
        assembly mode); ``X``: the robot's inverse kinematics
        (:meth:`planar_pm.ParallelRobot.pose_configuration`, its default
        working mode, no singularity check); ``q``: a full configuration as
        is. The result becomes the guess of the next ``q_a``.

        Args:
            q_a: Actuated coordinates (n_a,) [rad or m].
            X: Task pose (task_dim,), e.g. ``(x_P, y_P, phi)`` [m, m, rad].
            q: Full configuration (nq,), Pinocchio order [rad or m].

        Raises:
            InvalidInputError: Not exactly one of them, or a wrong size.
            AssemblyError: The chain does not close at ``q_a``.
            UnreachablePoseError: ``X`` out of reach.
        """
        if sum(v is not None for v in (q_a, X, q)) != 1:
            raise InvalidInputError("q_a/X/q", (q_a, X, q), "give exactly one of q_a, X or q")
        r = self.robot
        if q is not None:
            out = as_vector(q, r.nq, "q")
        elif X is not None:
            out = r.pose_configuration(as_vector(X, r.task_dim, "X"), check=False)
        else:
            out = r.full_configuration(as_vector(q_a, r.n_active, "q_a"), q_guess=self._q)
        self._q = out.copy()
        return out

    def _returned(self, q: np.ndarray) -> np.ndarray:
        """The 3-RRR's paper order ``[q_a, q_p, X]``; other robots' Pinocchio order."""
        from_pinocchio = getattr(self.robot, "from_pinocchio", None)
        if callable(from_pinocchio):
            return np.asarray(from_pinocchio(q), dtype=float)
        return q

    def configuration(self, q_a: object = None, X: object = None, q: object = None) -> np.ndarray:
        """The coordinates of the assembled chain, from ``q_a``, ``X`` or ``q``.

        As :meth:`full_configuration`, but in the robot's own order.

        Args:
            q_a: Actuated coordinates (n_a,) [rad or m].
            X: Task pose (task_dim,), e.g. ``(x_P, y_P, phi)`` [m, m, rad].
            q: Full configuration (nq,), Pinocchio order [rad or m].

        Returns:
            For the 3-RRR the paper's order ``[q_a, q_p, X]`` (9,); for other
            robots the full configuration (nq,), Pinocchio order.
        """
        return self._returned(self.full_configuration(q_a, X, q))

    def display(self, q_a: object = None, X: object = None, q: object = None) -> np.ndarray:
        """Show the robot at actuated coordinates ``q_a``, task pose ``X`` or configuration ``q``.

        ``q`` is a full configuration in Pinocchio's order. See
        :meth:`full_configuration`.

        Args:
            q_a: Actuated coordinates (n_a,) [rad or m].
            X: Task pose (task_dim,), e.g. ``(x_P, y_P, phi)`` [m, m, rad].
            q: Full configuration (nq,), Pinocchio order [rad or m].

        Returns:
            The configuration shown, for the 3-RRR ``[q_a, q_p, X]`` (9,)
            (paper order), for other robots the full configuration (nq,)
            in Pinocchio's order.
        """
        full = self.full_configuration(q_a, X, q)
        self.viz.display(full)
        return self._returned(full)

    def replay_configurations(self, result: SimResult, indices: Sequence[int]) -> np.ndarray:
        """Full configurations (len(indices), nq) of ``result`` at sample ``indices``.

        Rebuilt from the recorded ``q_a``: the 3-RRR by its closed form
        (``q_a`` and the recorded ``X`` fix the elbows), other robots by
        forward kinematics from the previous frame's configuration (the
        first from the recorded ``X``), which follows the assembly mode; where
        a jump between frames loses it, through every sample in between. A
        sample that does not assemble shows the last one that did.

        Args:
            result: A record of this visualizer's robot.
            indices: Sample (row) indices of ``result``, in playing order.
        """
        r = self.robot
        idx = [int(k) for k in indices]
        out = np.empty((len(idx), r.nq))
        prev: np.ndarray | None = None
        last = -1
        lost = 0
        for j, k in enumerate(idx):
            q = self._assemble(result, k, prev, last)
            if q is None:
                lost += 1
                q = self._q.copy() if prev is None else prev
            else:
                last = k
            out[j] = prev = q
        if lost:
            warnings.warn(
                f"{lost} of {len(idx)} replay frames of {result.controller!r} do not assemble "
                "on this robot; they show the last frame that did",
                RuntimeWarning,
                stacklevel=3,
            )
        return out

    def _assemble(
        self, res: SimResult, k: int, prev: np.ndarray | None, last: int
    ) -> np.ndarray | None:
        r = self.robot
        q_a, X = res.q_a[k], res.X[k]
        if not np.isfinite(q_a).all():
            return None
        if r.has_task and np.isfinite(X).all():  # a kind's closed form of the recorded pair
            q = r._configuration_at(q_a, X)
            if q is not None:
                return q
        if prev is None:
            guess = self._q
            if r.has_task and np.isfinite(X).all():
                with contextlib.suppress(UnreachablePoseError, SingularConfigurationError):
                    guess = r.pose_configuration(X, check=False)
            try:
                return r.full_configuration(q_a, q_guess=guess)
            except AssemblyError:
                return None
        try:
            q = r.full_configuration(q_a, q_guess=prev)
            if self._matches(q, X):
                return q
        except AssemblyError:
            pass
        # walk through the samples in between, from the last frame that assembled
        q = prev
        try:
            for i in range(max(last, 0) + 1, k + 1):
                q = r.full_configuration(res.q_a[i], q_guess=q)
        except AssemblyError:
            return None
        return q

    def _matches(self, q: np.ndarray, X: np.ndarray) -> bool:
        """Whether ``q``'s task pose is the recorded one (the same assembly mode)."""
        r = self.robot
        if not r.has_task or not np.isfinite(X).all():
            return True
        d = r.task_pose(q) - X
        for i, c in enumerate(r.task_coordinates):
            if c == "phi":
                d[i] = (d[i] + np.pi) % (2.0 * np.pi) - np.pi
        return bool(np.abs(d).max() < _MODE_TOL)

    # -- replays ------------------------------------------------------------------------

    def _setup_replay(self, results: Sequence[SimResult]) -> list[str]:
        if not results:
            raise InvalidInputError("results", results, "nothing to replay")
        names = []
        for k, res in enumerate(results):
            if not isinstance(res, SimResult):
                raise InvalidInputError("results", res, "expected planar_pm.SimResult records")
            name = res.controller if res.controller not in names else f"{res.controller}{k}"
            names.append(name)
        first = results[0]
        if first.q_a.ndim != 2 or first.q_a.shape[1] != self.robot.n_active:
            raise InvalidInputError(
                "results",
                first.meta.get("robot_kind", "?"),
                f"the first record has {first.q_a.shape[-1]} actuated joints, this "
                f"{self.robot.kind} robot {self.robot.n_active}: show it on its own robot "
                "(Visualizer.for_result(results))",
            )
        for k, (res, name) in enumerate(zip(results, names)):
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

    def _prepare(self, first: SimResult, frames: np.ndarray) -> None:
        """The first record's configurations at its frames, for :meth:`_place`."""
        idx = sorted({int(k) for k in frames})
        qs = self.replay_configurations(first, idx)
        self._frame_q = dict(zip(idx, qs))

    def _place(
        self, viewer: Any, results: Sequence[SimResult], names: list[str], k: list[int]
    ) -> None:
        q = self._frame_q.get(int(k[0]))
        if q is None:
            q = self.replay_configurations(results[0], [int(k[0])])[0]
        saved = self.viz.viewer
        self.viz.viewer = viewer
        try:
            self.viz.display(q)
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
        rs = _results(results)
        names = self._setup_replay(rs)
        frames = [self._frames(r, fps, speed) for r in rs]
        self._prepare(rs[0], frames[0])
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

        Args:
            results: One record or several (e.g. the three controllers).
            speed: Playback speed, 1 = real time.
            fps: Frames per second.

        Returns:
            The number of frames.
        """
        from meshcat.animation import Animation

        rs = _results(results)
        names = self._setup_replay(rs)
        frames = [self._frames(r, fps, speed) for r in rs]
        self._prepare(rs[0], frames[0])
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
        """Write a standalone HTML replay of ``results`` to ``path`` (atomically).

        Args:
            results: One record or several (as :meth:`animate`).
            path: The HTML file to write.
            speed: Playback speed, 1 = real time.
            fps: Frames per second.

        Returns:
            ``path``, as a :class:`~pathlib.Path`.
        """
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
    """Read several ``.npz`` records (clear errors for bad files).

    Args:
        paths: The files, each read by :meth:`planar_pm.SimResult.load`.

    Raises:
        ResultFileError: A file that is not a readable record.
    """
    return [SimResult.load(p) for p in paths]
