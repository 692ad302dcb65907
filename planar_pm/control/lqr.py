r"""Linear-quadratic regulation of the closed chain, on its exact linear model.

The gains come from python-control (``control.dlqr`` on the zero-order-hold
model of the controller's period, or ``control.lqr`` on the continuous one;
along a tracking schedule, the discrete Riccati equation of each knot after
the first by Newton-Kleinman from the previous knot's solution, see
:func:`riccati_step`) applied to :meth:`planar_pm.ParallelRobot.linearize`: exact ``A``, ``B`` of
``x = (q_a, qd_a)``, ``u = tau_a``, along the loops (not the paper's; the
paper has no LQR). Two uses:

* **regulation about a pose** (``pose=X``): one gain at the equilibrium
  ``x* = (q_a(X), 0)``, ``u* = g_a(q*)`` (the holding efforts),
  ``tau_a = u* - K (x - x*)``; no reference is needed;
* **tracking a reference** (``pose=None``): the feedforward of the nominal
  model along the reference, ``u_ff = M_a qdd_d + C_a qd_d + g_a`` at the
  reference's configuration (plus the nominal friction when one is given),
  and ``tau_a = u_ff - K(t) (x - x_d)`` with ``K`` scheduled along the path:
  the linear model and its gain are computed again at the reference sample
  every ``schedule`` seconds and held in between (``schedule=0``: every
  period).

Default weights: the ones for which LQR on the double integrator ``M_a
qdd_a = tau_a`` at the operating point gives CTC's PD gains (the kind's
``Kp``, ``Kv``): ``Q = diag(Kp^2 M_a^2, (Kv^2 - 2 Kp) M_a^2)``, ``R = I``
(each scalar gain; the proof: with ``u' = M_a^-1 u`` the problem is the unit
double integrator with ``R' = M_a^2``, whose gain is ``[Kp, Kv] I``). So
LQR and CTC start from the same bandwidth, and LQR adds what the linear
model knows beyond ``M_a``: the gravity stiffness, the rate terms and,
with ``friction``, the viscous damping. Needs the ``lin`` extra.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from planar_pm._checks import as_vector, gain, positive_parameter
from planar_pm.control.base import CompiledLaw, Controller, law_arrays
from planar_pm.control.iosys import _control
from planar_pm.core.derivatives import LinearModel, linear_model
from planar_pm.core.robot import ParallelRobot
from planar_pm.errors import InvalidInputError, InvalidParametersError
from planar_pm.sim.friction import Friction
from planar_pm.sim.trajectory import ReferenceSample


def _weight(name: str, value: object, n: int) -> np.ndarray | None:
    """A symmetric positive semidefinite weight: a number, ``n`` numbers (a diagonal) or (n, n)."""
    if value is None:
        return None
    if isinstance(value, bool):
        raise InvalidParametersError(name, value, f"expected a number, {n} numbers or ({n}, {n})")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParametersError(name, value, "not numeric") from None
    if arr.ndim == 0 or arr.shape == (n,):
        arr = np.diag(np.broadcast_to(arr, (n,)))
    if arr.shape != (n, n) or not np.isfinite(arr).all():
        raise InvalidParametersError(
            name, value, f"expected a finite number, {n} numbers or a ({n}, {n}) matrix"
        )
    if not np.allclose(arr, arr.T, rtol=1e-12, atol=0.0):
        raise InvalidParametersError(name, value, "must be symmetric")
    if np.linalg.eigvalsh(arr).min() < -1e-12 * max(1.0, np.abs(arr).max()):
        raise InvalidParametersError(name, value, "must be positive semidefinite")
    return arr


#: Newton-Kleinman iterations at most before :func:`riccati_step` gives up (then ``dlqr``).
NK_MAX_ITER = 12
#: The iteration stops when the largest change of ``P`` is below this much of ``P``'s
#: largest entry, after one step more (the convergence is quadratic, so that step reaches
#: the rounding floor, which the Stein solves leave at 1e-15 to 1e-13 of ``P``).
NK_TOL = 1e-10


def riccati_step(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, P0: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    r"""The discrete Riccati equation's solution from a nearby one: ``(K, P)``, or ``None``.

    Newton-Kleinman: with ``K_i = (R + B^T P_i B)^{-1} B^T P_i A`` and
    ``A_i = A - B K_i``, ``P_{i+1}`` solves the Stein equation

    .. math::

        P_{i+1} = A_i^T P_{i+1} A_i + Q + K_i^T R K_i

    (solved as ``(I - A_i^T \otimes A_i^T) vec P = vec W``, :func:`_stein`:
    ``scipy.linalg.solve_discrete_lyapunov``'s direct method without its
    checks, for these few states). From a stabilising ``K_0``
    the iterates fall monotonically to the stabilising solution ``P`` of
    ``P = A^T P A - A^T P B (R + B^T P B)^{-1} B^T P A + Q`` (Hewer 1971), and
    near it quadratically: from the previous knot of a schedule (a few ms of
    reference away) three steps reach :data:`NK_TOL` and one more the
    rounding floor, a fraction of the cost of ``control.dlqr``'s QZ-based
    solver, to the same ``K`` (tests/test_lqr.py holds them equal to 1e-10
    at every knot of a run; measured about 2e-13, as far as ``dlqr``'s own
    rounding).

    Args:
        A: State matrix (n, n) of the sampled system.
        B: Input matrix (n, m).
        Q: State weight (n, n), positive semidefinite.
        R: Effort weight (m, m), positive definite.
        P0: A nearby solution (n, n), e.g. the previous knot's.

    Returns:
        The gain ``K`` (m, n) and ``P``; ``None`` when ``K_0`` does not
        stabilise ``A`` or the iteration does not settle in
        :data:`NK_MAX_ITER` steps (the caller then solves from scratch).
    """

    def gain_of(P: np.ndarray) -> np.ndarray:
        BtP = B.T @ P
        return np.linalg.solve(R + BtP @ B, BtP @ A)

    P = P0
    K = gain_of(P)
    if np.abs(np.linalg.eigvals(A - B @ K)).max() >= 1.0:
        return None
    for _ in range(NK_MAX_ITER):
        Ac = A - B @ K
        Pn = _stein(Ac, Q + K.T @ R @ K)
        if not np.isfinite(Pn).all():
            return None
        close = np.abs(Pn - P).max() <= NK_TOL * np.abs(Pn).max()
        P = Pn
        K = gain_of(P)
        if close:  # one step more: quadratic convergence, to the rounding floor
            Ac = A - B @ K
            P = _stein(Ac, Q + K.T @ R @ K)
            return (gain_of(P), P) if np.isfinite(P).all() else None
    return None


def _stein(A: np.ndarray, W: np.ndarray) -> np.ndarray:
    """``P = A^T P A + W`` for a stable ``A`` (n, n): one (n^2, n^2) solve, symmetrised."""
    n = A.shape[0]
    At = A.T
    M = np.eye(n * n) - np.multiply.outer(At, At).transpose(0, 2, 1, 3).reshape(n * n, n * n)
    P = np.linalg.solve(M, W.reshape(-1)).reshape(n, n)
    return 0.5 * (P + P.T)


class LQR(Controller):
    r"""LQR on the exact linear model: regulation about a pose, or tracking with scheduled gains.

    .. math::

        \tau_a = u_{ff} - K\,(x - x_d),\qquad x = (q_a, \dot q_a),\qquad
        K = \mathrm{dlqr}(A_d, B_d, Q, R)

    with ``A_d``, ``B_d`` the zero-order-hold model of
    :meth:`planar_pm.ParallelRobot.linearize` over the controller period
    (``discrete=False``: ``control.lqr`` on the continuous model). See the
    module for the two modes and the default weights.

    Args:
        robot: The controller's nominal robot (any :class:`planar_pm.ParallelRobot`).
        Q: State weight on ``(q_a, qd_a)``: a number, ``2 n_a`` numbers (a
            diagonal) or a (2 n_a, 2 n_a) matrix; default: CTC's gains on the
            double integrator (module docstring).
        R: Effort weight: a number, ``n_a`` numbers or an (n_a, n_a)
            matrix, positive definite; default the identity (with the
            default ``Q``) or ``1``.
        pose: A task pose (task_dim,) to regulate about (no reference is
            read), or ``None`` to track the reference.
        schedule: Tracking: time between gain updates along the reference
            [s], ``0`` for every period (default 10 ms).
        discrete: Gains of the sampled system (``dlqr`` on the zero-order
            hold over ``dt``, default) or of the continuous one (``lqr``).
        friction: The nominal friction law (:class:`planar_pm.Friction`, or a
            dict of its fields as in a configuration file):
            its viscous part enters the linear model and the law is
            compensated in the feedforward; default none.
        dt: Sampling period [s].
    """

    name = "lqr"

    def __init__(
        self,
        robot: ParallelRobot,
        Q: object = None,
        R: object = None,
        pose: object = None,
        schedule: float = 0.01,
        discrete: bool = True,
        friction: Any = None,
        dt: float = 1e-3,
    ) -> None:
        super().__init__(dt)
        if not isinstance(robot, ParallelRobot):
            raise InvalidParametersError("robot", robot, "expected a planar_pm robot")
        _control()  # the lin extra: a clear error now rather than at t = 0
        self.robot = robot
        n = self.n = robot.n_active
        self.Q = _weight("Q", Q, 2 * n)
        self.R = _weight("R", R, n)
        if self.R is not None and np.linalg.eigvalsh(self.R).min() <= 0.0:
            raise InvalidParametersError("R", R, "must be positive definite")
        self.schedule = positive_parameter("schedule", schedule, allow_zero=True)
        if not isinstance(discrete, bool):
            raise InvalidParametersError("discrete", discrete, "expected True or False")
        self.discrete = discrete
        if isinstance(friction, dict):  # a configuration file's table
            try:
                friction = Friction(**friction)
            except TypeError as exc:
                raise InvalidParametersError("friction", friction, str(exc)) from None
        if friction is not None and not isinstance(friction, Friction):
            raise InvalidParametersError(
                "friction", friction, "expected a planar_pm.Friction or a table of its fields"
            )
        self.friction = friction
        d = robot.defaults
        self._Kp = gain("Kp", d.Kp, n)
        self._Kv = gain("Kv", d.Kv, n)
        if Q is None and (self._Kv**2 <= 2.0 * self._Kp).any():
            raise InvalidParametersError(
                "Q", Q, f"the default needs Kv^2 > 2 Kp, the kind's gains are {d.Kp}, {d.Kv}"
            )
        self._data = robot.create_data()
        self.pose = None if pose is None else as_vector(pose, robot.task_dim, "pose")
        self.needs_reference = self.pose is None
        #: The gain in use (n_a, 2 n_a), and the linear model it came from.
        self.K: np.ndarray | None = None
        self.model: LinearModel | None = None
        self._q: np.ndarray | None = None  # the last configuration of the operating point
        self._x_set: np.ndarray | None = None
        self._u_set: np.ndarray | None = None
        self._knot = -1
        self._P: np.ndarray | None = None  # the last knot's Riccati solution (tracking)
        self._e = np.zeros(n)
        if self.pose is not None:
            q = robot.pose_configuration(self.pose, data=self._data)
            qa = q.take(robot.active_index)
            zero = np.zeros(n)
            u, q = robot.inverse_dynamics_and_configuration(qa, zero, zero, q_guess=q)
            self._x_set = np.concatenate((qa, zero))
            self._u_set = u
            self._q = q
            self.K, self.model = self._gain(qa, zero, u, q)

    def _weights(self, Minv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self.n
        if self.Q is not None:
            return self.Q, self.R if self.R is not None else np.eye(n)
        M = np.linalg.inv(Minv)
        M = 0.5 * (M + M.T)
        M2 = M @ M
        kp, kv = np.diag(self._Kp), np.diag(self._Kv)
        Q = np.zeros((2 * n, 2 * n))
        # Kp, Kv per joint: a diagonal scaling of M_a^2 (exact for scalar gains)
        Q[:n, :n] = kp @ M2 @ kp
        Q[n:, n:] = np.sqrt(kv**2 - 2 * kp) @ M2 @ np.sqrt(kv**2 - 2 * kp)
        return Q, self.R if self.R is not None else np.eye(n)

    def _gain(
        self, q_a: np.ndarray, qd_a: np.ndarray, u: np.ndarray, q: np.ndarray
    ) -> tuple[np.ndarray, LinearModel]:
        """The gain at ``(q_a, qd_a)`` with efforts ``u`` (the friction included)."""
        r = self.robot
        net = u if self.friction is None else u - self.friction.torque(qd_a)
        fdd = r.forward_dynamics_derivatives(q_a, qd_a, net, q_guess=q, data=self._data)
        lm = linear_model(fdd, q_a, qd_a, u, self.friction, self.dt if self.discrete else None)
        Q, R = self._weights(fdd.dqdd_dtau)
        ct = _control()
        if not self.discrete:
            return np.asarray(ct.lqr(lm.A, lm.B, Q, R)[0], dtype=float), lm
        near = None
        if self.pose is None and self._P is not None and self._P.shape == Q.shape:
            near = riccati_step(lm.A, lm.B, Q, R, self._P)  # from the previous knot's
        if near is None:
            K, P, _ = ct.dlqr(lm.A, lm.B, Q, R)
            near = (np.asarray(K, dtype=float), np.asarray(P, dtype=float))
        self._P = near[1]
        return near[0], lm

    def reset(self) -> None:
        """Forget the schedule (a tracking LQR computes its gains again)."""
        if self.pose is None:
            self.K = self.model = self._q = self._P = None
            self._knot = -1

    def initialize(self, q0: np.ndarray) -> None:
        """Start the reference's configuration at the plant's (its assembly mode).

        Ignored when regulating (the pose fixes the configuration), or when
        ``q0`` does not fit the nominal robot.
        """
        q = np.asarray(q0, dtype=float)
        if self.pose is None and q.shape == (self.robot.nq,) and np.isfinite(q).all():
            self._q = q.copy()

    def step(
        self, t: float, q_a: np.ndarray, qd_a: np.ndarray, ref: ReferenceSample | None
    ) -> np.ndarray:
        """``u_ff - K (x - x_d)`` at the measured ``(q_a, qd_a)``.

        Args:
            t: Time [s] (the schedule's clock).
            q_a: Measured actuated coordinates (n_a,) [rad or m].
            qd_a: Measured actuated rates (n_a,) [rad/s or m/s].
            ref: The reference at ``t``; required when tracking (``None``
                raises :class:`planar_pm.InvalidInputError`), not read when
                regulating about a pose.
        """
        n = self.n
        if self.pose is not None:
            x_d, u = self._x_set, self._u_set
        else:
            if ref is None:
                raise InvalidInputError("ref", ref, "LQR without a pose tracks a reference")
            u, self._q = self.robot.inverse_dynamics_and_configuration(
                ref.q, ref.qd, ref.qdd, q_guess=self._q, data=self._data
            )
            if self.friction is not None:
                u = u + self.friction.torque(ref.qd)
            knot = 0 if self.schedule == 0.0 else math.floor(t / self.schedule + 1e-9)
            if self.schedule == 0.0 or knot != self._knot or self.K is None:
                self.K, self.model = self._gain(ref.q, ref.qd, u, self._q)
                self._knot = knot
            x_d = np.concatenate((ref.q, ref.qd))
        assert self.K is not None and x_d is not None and u is not None
        dx = np.concatenate((q_a, qd_a)) - x_d
        self._e = -dx[:n]
        return u - self.K @ dx

    def signals(self) -> dict[str, np.ndarray]:
        """``e``: the joint error ``x_d - x`` of the coordinates (n_a,)."""
        return {"e": self._e}

    def settings(self) -> dict[str, object]:
        """Class, ``dt``, the mode, the weights (``None``: the defaults) and the schedule."""

        def shown(w: np.ndarray | None) -> object:
            return None if w is None else w.tolist()

        return {
            **super().settings(),
            "mode": "tracking" if self.pose is None else "regulation",
            "pose": None if self.pose is None else self.pose.tolist(),
            "Q": shown(self.Q),
            "R": shown(self.R),
            "schedule": self.schedule,
            "discrete": self.discrete,
            "friction": None
            if self.friction is None
            else {
                "coulomb": self.friction.coulomb,
                "viscous": self.friction.viscous,
                "smoothing": self.friction.smoothing,
            },
        }

    def _compiled_law(self, table: Any) -> CompiledLaw | None:
        """``u_ff - K (x - x_d)`` in C++ (``csrc/closed_loop.hpp``), the schedule tabulated.

        Regulating: the set point's effort and gain. Tracking: what :meth:`step`
        computes from the reference alone, row by row before the run (the
        feedforward, the configuration it assembles, the gain at each knot of
        the schedule, by the same calls), so that the loop only applies them.
        """
        if not self._own(LQR, "step", "_gain", "signals"):
            return None
        n = self.n
        if self.pose is not None:
            assert self.K is not None and self._u_set is not None
            params = law_arrays(
                dt=self.dt,
                regulate=1.0,
                U=self._u_set[None, :],
                K=self.K.reshape(1, -1),
                knot=[0.0],
                xset=self._x_set,
            )
            return CompiledLaw(3, None, params, self._law_state(), (("e", (n,)),))
        if table is None:
            return None
        U = np.empty((len(table.t), n))
        knots = np.empty(len(table.t))
        gains: list[np.ndarray] = []
        rows: list[tuple[np.ndarray, int, int]] = []  # per row: the configuration, gain, knot
        q, K, knot_now = self._q, self.K, self._knot
        P_start = self._P
        models: list[LinearModel | None] = []
        riccati: list[np.ndarray | None] = []
        r = self.robot
        try:
            for k in range(len(table.t)):
                ref = table.sample(k)
                u, q = r.inverse_dynamics_and_configuration(
                    ref.q, ref.qd, ref.qdd, q_guess=q, data=self._data
                )
                if self.friction is not None:
                    u = u + self.friction.torque(ref.qd)
                knot = 0 if self.schedule == 0.0 else math.floor(ref.t / self.schedule + 1e-9)
                if self.schedule == 0.0 or knot != knot_now or K is None:
                    K, model = self._gain(ref.q, ref.qd, u, q)
                    knot_now = knot
                    gains.append(K)
                    models.append(model)
                    riccati.append(self._P)
                U[k] = u
                knots[k] = len(gains) - 1
                rows.append((q, len(gains) - 1, knot_now))
        except Exception:  # the Python steps reach the same error at its row, in the run
            self._P = P_start
            return None
        params = law_arrays(
            dt=self.dt,
            regulate=0.0,
            U=U,
            K=np.array([g.reshape(-1) for g in gains]),
            knot=knots,
        )
        self._P = P_start  # the run's steps (or _load_law_state) take it from here
        return CompiledLaw(
            3,
            None,
            params,
            self._law_state(),
            (("e", (n,)),),
            rows=(rows, gains, models, riccati),
        )

    def _law_state(self) -> dict[str, np.ndarray]:
        """The compiled law's state: ``e`` (the rest is tabulated)."""
        return law_arrays(e=self._e)

    def _load_law_state(self, state: dict[str, np.ndarray], law: CompiledLaw, row: int) -> None:
        """``e``, and a tracking LQR's schedule as :meth:`step` leaves it after ``row``."""
        self._e = state["e"].reshape(-1).copy()
        if law.rows is not None and row >= 0:
            rows, gains, models, riccati = law.rows
            q, g, knot = rows[row]
            self._q, self.K, self.model, self._knot = q, gains[g], models[g], knot
            self._P = riccati[g]
