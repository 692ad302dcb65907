"""The hooks a robot kind may override: what the core, the plant and the views call.

:class:`planar_pm.ParallelRobot` implements every hook generically (Newton's
methods, multi-start searches, Pinocchio's order); a kind
(:mod:`planar_pm.robots`) overrides the ones where it knows better: a
closed form, its own coordinate order, its own checks. These are the only
members a kind overrides besides its constructor and records (``spec``,
``__repr__``) and the paper's 3-RRR's documented paper-order methods; the
tests hold every shipped kind to that, so that a kind stays a kind like
the others and nothing outside :mod:`planar_pm.robots` needs to know which
one it has.

Who calls what:

* assembly and kinematics (:mod:`planar_pm.core.robot`): ``_assemble``,
  ``_fk_closed_form``, ``_ik_closed_form``, ``_pose_program`` (the compiled
  core's start from a task pose and its reference pass), ``_residual_and_pose``, ``_task_poses``
  (the plant's and the recorder's pose), ``home_configuration``,
  ``home_pose``;
* every solution, modes and maps (:mod:`planar_pm.core.analysis`,
  :mod:`planar_pm.core.maps`): ``_assembly_candidates``,
  ``_working_candidates``, ``_exact_method``, ``_mode_labels``,
  ``_assembly_labels``, ``_ik_batch``, ``characteristic_length``,
  ``singularity_margins`` (a kind adds its own measures to the record);
* the reference motion (:mod:`planar_pm.sim.trajectory`): ``joint_motion``,
  ``_checked_motion`` (a run's table and its path check's samples), ``_modes``;
* the plant and the views (:mod:`planar_pm.sim.plant`,
  :mod:`planar_pm.viz.visualization`, :mod:`planar_pm.core.constrained`):
  ``start_configuration``, ``to_pinocchio``, ``from_pinocchio``,
  ``_configuration_at``, ``_write_assets``;
* settings and reports (the command line, the controllers):
  ``defaults``, ``report``.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Hooks(Protocol):
    """The overridable part of :class:`planar_pm.ParallelRobot`, one line each."""

    # -- assembly and kinematics ------------------------------------------------------

    def _assemble(
        self, qa: np.ndarray, guess: object, q_guess: object, data: Any, tol: float, max_iter: int
    ) -> np.ndarray:
        """The assembled configuration at checked ``qa`` (default: Newton from the start)."""

    def _fk_closed_form(self, q_a: np.ndarray, q_guess: np.ndarray) -> np.ndarray | None:
        """A closed-form forward kinematics near ``q_guess``, or None (Newton runs)."""

    def _ik_closed_form(self, X: np.ndarray, modes: object) -> np.ndarray | None:
        """A closed-form inverse kinematics in working mode ``modes``, or None."""

    def _pose_program(self, modes: object = None) -> np.ndarray | None:
        """``_ik_closed_form`` in working mode ``modes`` for the compiled core, or None."""

    def _residual_and_pose(self, q: np.ndarray, data: Any) -> tuple[float, np.ndarray]:
        """The closure residual's max-norm and the task pose at ``q``."""

    def _task_poses(self, Q: np.ndarray, data: Any) -> np.ndarray:
        """The task poses of configurations ``Q`` (N, nq)."""

    @property
    def home_configuration(self) -> np.ndarray:
        """The start of Newton's methods without a guess."""

    @property
    def home_pose(self) -> np.ndarray:
        """A task pose inside the workspace."""

    # -- every solution, modes and maps -----------------------------------------------

    def _assembly_candidates(self, q_a: np.ndarray, data: Any) -> list[np.ndarray] | None:
        """Exact candidates for every assembly mode at ``q_a``, or None (multi-start)."""

    def _working_candidates(self, X: np.ndarray, data: Any) -> list[np.ndarray] | None:
        """Exact candidates for every working mode at ``X``, or None (multi-start)."""

    _exact_method: str

    def _mode_labels(self, q: np.ndarray, data: Any) -> tuple[tuple[int, ...], int]:
        """The working-mode and assembly-mode labels of ``q``."""

    def _assembly_labels(self, Q: np.ndarray, parallel_det: np.ndarray) -> np.ndarray:
        """The assembly-mode labels of configurations ``Q`` (the maps' colours)."""

    def singularity_margins(self, q: np.ndarray, *, data: Any = None) -> Any:
        """The generic margins at ``q``, a kind's own measures with them.

        Args:
            q: Full configuration (nq,), Pinocchio order.
            data: Per-user scratch.
        """

    def _ik_batch(self, X: np.ndarray, modes: object) -> np.ndarray | None:
        """Closed-form configurations of poses ``X`` (N, task_dim), NaN rows out of reach."""

    @property
    def characteristic_length(self) -> float:
        """A length that turns an angle of the task into metres (the maps' scale)."""

    # -- the reference motion, the plant and the views ---------------------------------

    def joint_motion(self, *args: Any, **kwargs: Any) -> Any:
        """The reference in the joints of a task trajectory, vectorised."""

    def _checked_motion(self, *args: Any) -> Any:
        """``joint_motion`` with ``check``, and the compiled pass's path samples or None."""

    def _modes(self, modes: object) -> object:
        """A working mode in the kind's own form, checked."""

    def start_configuration(self, X: object, modes: object = None) -> np.ndarray:
        """The checked configuration a run starts in at ``X``.

        Args:
            X: Task pose (task_dim,).
            modes: Working mode (``None``: the kind's default).
        """

    def to_pinocchio(self, q: np.ndarray) -> np.ndarray:
        """The robot's own coordinate order to Pinocchio's.

        Args:
            q: A configuration or velocity, the robot's order.
        """

    def from_pinocchio(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio's coordinate order to the robot's own.

        Args:
            q: A configuration or velocity, Pinocchio's order.
        """

    def _configuration_at(self, q_a: np.ndarray, X: np.ndarray) -> np.ndarray | None:
        """A closed-form configuration of an assembled ``(q_a, X)``, or None."""

    def _write_assets(self, directory: Any) -> None:
        """Write files the robot's visuals need (meshes) into ``directory``."""

    # -- settings and reports ----------------------------------------------------------

    @property
    def defaults(self) -> Any:
        """Gains, friction, RBF centres and a demo path that fit the robot."""

    def report(self, samples: int = 61) -> Iterator[str]:
        """The robot's summary for ``planar-pm info``, line by line.

        Args:
            samples: Points along the demo path.
        """


#: The hooks' names (what a kind may override), for the tests and the docs.
HOOK_NAMES = frozenset(
    name
    for name in (*Hooks.__dict__, *Hooks.__annotations__)
    if not name.startswith("__")
    and name not in {"_is_protocol", "_is_runtime_protocol", "_abc_impl"}
)
