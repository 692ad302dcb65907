r"""Identification of a robot's dynamic parameters from its encoder and effort logs.

The standard method (Gautier's base parameters, Swevers' excitation, the
weighted least squares of Gautier and Khalil; physical consistency by LMIs
after Sousa and Cortesao and Wensing, Kim and Slotine), for any robot the
core loads, from arrays as a user has them:

1. **Filtering and differentiation.** The encoder angles go through a
   zero-phase Butterworth low-pass (``scipy.signal.filtfilt``, order 4,
   ``cutoff``), rates and accelerations are central differences of the
   filtered angles, filtered again; the efforts go through the same filter
   ("parallel filtering": the same band on both sides of ``tau = Y theta``).
   The ends, where the zero-phase filter has transients, are trimmed, and
   the rest decimated to about five samples per period of the cutoff.
2. **The base regressor** (:meth:`planar_pm.ParallelRobot.base_parameters`,
   the regressor of :mod:`planar_pm.core.regressor` with its friction,
   armature and offset columns on request) at every kept sample, stacked.
3. **Least squares.** ``ols``: ``min ||Y_b beta - tau||``; ``wls``: each
   joint's rows weighted by ``1 / sigma_j``, ``sigma_j`` the RMS of that
   joint's ordinary residuals (its noise estimate); the covariance
   ``s^2 (A^T A)^-1`` of the weighted problem ``A`` gives each estimate's
   standard deviation. ``physical``: the full standard parameters with every
   body's pseudo-inertia ``[[tr(I)/2 1 - I, h], [h^T, m]]`` positive
   definite with a margin (a thousandth of the nominal body's smallest
   eigenvalue, so that the identified ``M_o`` stays invertible), the
   friction and armature non-negative; the weighted residual plus a small
   pull ``lambda ||theta - theta_0||^2`` to the nominal values (which fixes
   the unidentifiable directions), solved by cvxpy with Clarabel (the
   ``ident`` extra); its standard deviations are the weighted problem's.

:class:`Identification` holds the estimates, their standard deviations and
relative standard deviations, the condition number, the residual RMS per
joint, and :meth:`Identification.robot`: the robot with the identified
model, which every controller, plant and study takes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planar_pm._checks import as_number, positive_parameter
from planar_pm.core.regressor import BaseParameters
from planar_pm.core.robot import ParallelRobot
from planar_pm.errors import InvalidInputError, InvalidParametersError

#: The identification methods.
METHODS = ("ols", "wls", "physical")


@dataclass(frozen=True)
class Samples:
    """Filtered, differentiated and decimated log samples.

    Attributes:
        t: Times (M,) [s].
        q_a: Filtered actuated coordinates (M, n_a).
        qd_a: Their rates (M, n_a).
        qdd_a: Their accelerations (M, n_a).
        tau_a: Filtered efforts (M, n_a).
    """

    t: np.ndarray
    q_a: np.ndarray
    qd_a: np.ndarray
    qdd_a: np.ndarray
    tau_a: np.ndarray


def _rows(name: str, value: object, n: int, count: int | None) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError(name, value, "not numeric") from None
    if arr.ndim == 1 and n == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[1] != n:
        raise InvalidInputError(name, value, f"expected (N, {n}) samples, got {arr.shape}")
    if count is not None and arr.shape[0] != count:
        raise InvalidInputError(name, value, f"expected {count} rows (one per time)")
    if not np.isfinite(arr).all():
        raise InvalidInputError(name, value, "must be finite")
    return arr


def _resample_positions(t: np.ndarray, Q: np.ndarray, grid: np.ndarray) -> np.ndarray:
    from scipy.interpolate import CubicSpline

    return CubicSpline(t, Q, axis=0)(grid)


def _resample_efforts(
    t: np.ndarray, T: np.ndarray, grid: np.ndarray, dt: float, held: bool
) -> np.ndarray:
    """Efforts on ``grid``: held ones averaged over each grid period, sampled ones interpolated."""
    if not held:
        return np.stack([np.interp(grid, t, T[:, j]) for j in range(T.shape[1])], axis=1)
    # the integral of the held signal is piecewise linear through its breakpoints
    F = np.vstack((np.zeros((1, T.shape[1])), np.cumsum(T[:-1] * np.diff(t)[:, None], axis=0)))
    lo = np.clip(grid - 0.5 * dt, t[0], t[-1])
    hi = np.clip(grid + 0.5 * dt, t[0], t[-1])
    out = np.empty((grid.size, T.shape[1]))
    for j in range(T.shape[1]):
        a, b = np.interp(lo, t, F[:, j]), np.interp(hi, t, F[:, j])
        out[:, j] = (b - a) / np.maximum(hi - lo, 1e-300)
    return out


def prepare(
    t: object,
    q_a: object,
    tau_a: object,
    n: int,
    *,
    cutoff: float | None = None,
    decimate: int | None = None,
    held: bool = True,
) -> Samples:
    """Filter, differentiate, trim and decimate a log (the module's step 1).

    Args:
        t: Times (N,) [s], increasing; when their steps differ by more than
            1 %, the log goes onto a uniform grid of the median step first
            (positions by cubic splines, held efforts averaged over each
            grid period, sampled ones interpolated).
        q_a: Encoder readings (N, n).
        tau_a: Commanded or measured efforts (N, n).
        n: The number of actuated joints.
        cutoff: Low-pass cutoff [Hz] (default: a fiftieth of the sampling
            rate, 20 Hz for a 1 kHz log; lower it for noisier logs, raise it
            for cleaner ones: it also smooths the efforts' jumps at a
            Coulomb reversal, which biases the estimates).
        decimate: Keep every ``decimate``-th sample (default: about five per
            period of the cutoff).
        held: The efforts were held from their sample to the next, ``tau_k``
            over ``[t_k, t_k+1)`` (a controller's zero-order hold, the log
            convention): the effort acting at sample ``k`` is then its mean
            over ``[t_k - dt/2, t_k + dt/2]``, on a uniform log the mean of
            ``tau[k-1]`` and ``tau[k]`` (the hold delays it half a period,
            which would bias the estimates). ``False``: efforts measured at
            their times.
    """
    from scipy import signal

    ts = np.asarray(t, dtype=float).reshape(-1)
    if ts.size < 50 or not np.isfinite(ts).all():
        raise InvalidInputError("t", t, "expected at least 50 finite times")
    steps = np.diff(ts)
    if (steps <= 0).any():
        raise InvalidInputError("t", t, "times must increase")
    Q = _rows("q_a", q_a, n, ts.size)
    T = _rows("tau_a", tau_a, n, ts.size)
    dt = float(np.median(steps))
    if np.abs(steps - dt).max() > 0.01 * dt:  # non-uniform: onto a uniform grid
        grid = ts[0] + dt * np.arange(int(np.floor((ts[-1] - ts[0]) / dt)) + 1)
        Q = _resample_positions(ts, Q, grid)
        T = _resample_efforts(ts, T, grid, dt, held)
        ts = grid
    elif held:
        T = np.vstack((T[:1], 0.5 * (T[1:] + T[:-1])))
    fs = 1.0 / dt
    fc = fs / 50.0 if cutoff is None else positive_parameter("cutoff", cutoff)
    if fc >= 0.5 * fs:
        raise InvalidParametersError(
            "cutoff", cutoff, f"must be below half the rate ({fs / 2:g} Hz)"
        )
    b, a = signal.butter(4, fc / (0.5 * fs))

    def low(x: np.ndarray) -> np.ndarray:
        return signal.filtfilt(b, a, x, axis=0)

    qf = low(Q)
    qd = low(np.gradient(qf, dt, axis=0))
    qdd = low(np.gradient(qd, dt, axis=0))
    tf = low(T)
    trim = int(np.ceil(3.0 * fs / fc))
    k = max(1, int(round(fs / (5.0 * fc)))) if decimate is None else int(decimate)
    if k < 1:
        raise InvalidParametersError("decimate", decimate, "expected a positive integer")
    keep = np.arange(trim, ts.size - trim, k)
    if keep.size < 10:
        raise InvalidInputError(
            "t", t, f"too short a log for a {fc:g} Hz filter: {keep.size} samples left"
        )
    return Samples(ts[keep], qf[keep], qd[keep], qdd[keep], tf[keep])


def measured(
    robot: ParallelRobot,
    q_a: object,
    tau_a: object,
    *,
    noise: float = 0.01,
    quantise: bool = True,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """What sensors report of a true motion: quantised encoders and noisy efforts.

    Encoders rounded to ``2^-16`` of a turn (a revolute actuator) or 1 um (a
    prismatic one); efforts with Gaussian noise of ``noise`` times each
    joint's RMS effort (seeded). For validating an identification against
    a known truth (a plant's run).

    Args:
        robot: The robot (which joints are prismatic).
        q_a: True actuated coordinates (N, n_a).
        tau_a: True efforts (N, n_a).
        noise: The efforts' noise, a fraction of each joint's RMS (0.01: 1 %).
        quantise: Round the encoders.
        seed: The noise's seed.
    """
    n = robot.n_active
    Q = _rows("q_a", q_a, n, None)
    T = _rows("tau_a", tau_a, n, Q.shape[0])
    noise = float(as_number(noise, "noise", minimum=0.0))
    if quantise:
        step = np.where(np.asarray(robot.prismatic), 1e-6, 2.0 * np.pi / 2**16)
        Q = np.round(Q / step) * step
    rng = np.random.default_rng(seed)
    rms = np.sqrt((T**2).mean(axis=0))
    return Q, T + noise * rms * rng.standard_normal(T.shape)


@dataclass(frozen=True)
class Identification:
    """The identified base parameters, their uncertainty, and the identified robot.

    Attributes:
        method: ``"ols"``, ``"wls"`` or ``"physical"``.
        base: The base parameters (:class:`planar_pm.core.regressor.BaseParameters`).
        estimate: Base values (r,).
        std: Their standard deviations (r,).
        relative_std: ``100 std / |estimate|`` (r,) [%].
        condition: Condition number of the stacked base regressor.
        residual_rms: RMS of the effort residuals per joint (n_a,) [N m or N].
        sigma: The per-joint noise estimates used as weights (n_a,).
        samples: The number of samples used.
        standard: Full standard values (p,): the solution for ``physical``;
            for least squares, the nominal values moved the least (minimum
            norm) to give the estimated base values.
        friction: Flags of the model: ``friction``, ``armature``, ``offset``
            columns, and the Coulomb ``smoothing``.
        nominal: The robot identified (its nominal parameters the start).
    """

    method: str
    base: BaseParameters
    estimate: np.ndarray
    std: np.ndarray
    relative_std: np.ndarray
    condition: float
    residual_rms: np.ndarray
    sigma: np.ndarray
    samples: int
    standard: np.ndarray
    friction: dict[str, Any]
    nominal: ParallelRobot = field(repr=False)

    @property
    def names(self) -> tuple[str, ...]:
        """The base parameters' names."""
        return self.base.names

    def actuator_parameters(self) -> dict[str, float]:
        """The identified actuator parameters by name (``<joint>.fv``, ``.fc``, ...)."""
        nb = 10 * (self.nominal.model.njoints - 1)
        names = self.base.standard_names[nb:]
        return {nm: float(v) for nm, v in zip(names, self.standard[nb:])}

    def predict(
        self, q_a: object, qd_a: object, qdd_a: object, q_guess: object = None
    ) -> np.ndarray:
        """Efforts (N, n_a) of the identified model along a trajectory (actuator terms included).

        Args:
            q_a: Actuated coordinates (N, n_a).
            qd_a: Rates (N, n_a).
            qdd_a: Accelerations (N, n_a).
            q_guess: Where the first sample assembles from (nq,).
        """
        Y, _ = self.nominal.regressor_batch(q_a, qd_a, qdd_a, q_guess=q_guess, **self.friction)
        return self.base.base_regressor(Y) @ self.estimate

    def robot(self) -> ParallelRobot:
        """The robot with the identified inertias (a robot from files, its URDF rewritten).

        Each moving body's identified inertia goes into the URDF link its
        joint carries (links fixed to it lose theirs: Pinocchio merges them
        into the same body); the loops, the task and the visuals are the
        nominal robot's. Every controller, plant, ``simulate`` and study
        takes it. The actuator parameters are not part of a robot: see
        :meth:`actuator_parameters` (a :class:`planar_pm.Friction` per joint
        for the plant).

        Raises:
            InvalidInputError: A body's identified inertia is not physical
                (least squares can give one: use ``method="physical"``), or
                the nominal robot has no URDF text.
        """
        r = self.nominal
        nb = r.model.njoints - 1
        theta = self.standard[: 10 * nb]
        bad = [
            r.model.names[i + 1] for i in range(nb) if not _physical(theta[10 * i : 10 * i + 10])
        ]
        if bad:
            raise InvalidInputError(
                "standard",
                None,
                f"the inertias of {', '.join(bad)} are not physical (a {self.method} estimate): "
                "identify with method='physical' (planar-pm identify --method physical)",
            )
        return r.with_inertial_parameters(theta, name=f"{r.name} (identified)")

    def table(self) -> str:
        """The estimates as a Markdown table (name, value, std, relative std)."""
        lines = ["| base parameter | estimate | std | rel. std [%] |", "|---|---|---|---|"]
        for nm, v, s, rs in zip(self.names, self.estimate, self.std, self.relative_std):
            lines.append(f"| {nm} | {v:.6g} | {s:.3g} | {rs:.3g} |")
        return "\n".join(lines)


def pseudo_inertia(theta: np.ndarray) -> np.ndarray:
    """The 4x4 pseudo-inertia of a body's ten parameters (PSD iff physically consistent).

    Args:
        theta: ``m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz``.
    """
    m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = (float(x) for x in theta)
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    S = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    J = np.zeros((4, 4))
    J[:3, :3] = S
    J[:3, 3] = J[3, :3] = (hx, hy, hz)
    J[3, 3] = m
    return J


def _physical(theta: np.ndarray) -> bool:
    J = pseudo_inertia(theta)
    return bool(np.linalg.eigvalsh(J).min() >= -1e-12 * max(1.0, np.abs(J).max()))


def _stack(
    robot: ParallelRobot, s: Samples, base: BaseParameters, flags: dict[str, Any], q_guess: object
) -> tuple[np.ndarray, np.ndarray]:
    Y, _ = robot.regressor_batch(s.q_a, s.qd_a, s.qdd_a, q_guess=q_guess, **flags)
    return Y, s.tau_a


def _physical_fit(
    Y: np.ndarray,
    tau: np.ndarray,
    weights: np.ndarray,
    theta0: np.ndarray,
    nb: int,
    regularization: float,
    nonnegative: np.ndarray,
) -> np.ndarray:
    import cvxpy as cp

    M, n, p = Y.shape
    A = (Y * weights[None, :, None]).reshape(M * n, p)
    b = (tau * weights[None, :]).reshape(M * n)
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0.0] = 1.0
    # each pseudo-inertia positive definite with a margin (M_o stays invertible): a
    # thousandth of the nominal body's smallest eigenvalue
    margins = [
        max(
            1e-3 * float(np.linalg.eigvalsh(pseudo_inertia(theta0[10 * i : 10 * i + 10])).min()),
            0.0,
        )
        for i in range(nb)
    ]
    x = cp.Variable(p)  # scaled parameters: theta = x / scale
    theta = cp.multiply(x, 1.0 / scale)
    cons = []
    for i in range(nb):
        t = theta[10 * i : 10 * i + 10]
        m_, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = (t[k] for k in range(10))
        tr = 0.5 * (ixx + iyy + izz)
        J = cp.bmat(
            [
                [tr - ixx, -ixy, -ixz, hx],
                [-ixy, tr - iyy, -iyz, hy],
                [-ixz, -iyz, tr - izz, hz],
                [hx, hy, hz, m_],
            ]
        )
        cons.append(0.5 * (J + J.T) >> margins[i] * np.eye(4))
    if nonnegative.size:
        cons.append(theta[nonnegative] >= 0)  # friction and armature (not the offsets)
    fit = cp.sum_squares((A / scale) @ x - b)
    pull = cp.sum_squares(cp.multiply(scale, theta - theta0))
    prob = cp.Problem(cp.Minimize(fit + regularization * pull), cons)
    prob.solve(solver=cp.CLARABEL)
    if prob.status not in ("optimal", "optimal_inaccurate") or x.value is None:
        raise InvalidInputError("method", "physical", f"the LMI problem ended {prob.status}")
    return np.asarray(x.value) / scale


def identify(
    robot: ParallelRobot,
    t: object,
    q_a: object,
    tau_a: object,
    *,
    method: str = "wls",
    friction: bool = True,
    armature: bool = False,
    offset: bool = False,
    smoothing: float = 0.0,
    cutoff: float | None = None,
    decimate: int | None = None,
    held: bool = True,
    slow: float | None = None,
    q_guess: object = None,
    regularization: float = 1e-6,
    seed: int = 0,
) -> Identification:
    """Identify ``robot``'s base parameters from a log of times, encoder angles and efforts.

    See the module for the steps.

    Args:
        robot: The nominal robot (its structure; its parameters are the
            start of ``physical`` and what unidentifiable directions keep).
        t: Times (N,) [s], increasing (non-uniform ones are resampled, see
            :func:`prepare`).
        q_a: Encoder readings of the actuated joints (N, n_a) [rad or m].
        tau_a: Commanded or measured efforts (N, n_a) [N m or N].
        method: ``"ols"``, ``"wls"`` (default) or ``"physical"``.
        friction: Identify viscous and Coulomb friction per joint.
        armature: Identify an armature per joint.
        offset: Identify an effort offset per joint.
        smoothing: The Coulomb law's band [rad/s or m/s] (0: the sign).
        cutoff: Low-pass cutoff [Hz] (default a fiftieth of the rate).
        decimate: Keep every k-th sample (default about five per cutoff period).
        held: The efforts were held over each period (zero-order hold; see
            :func:`prepare`).
        slow: With friction, a joint's rows where its filtered rate is below
            ``slow`` [rad/s or m/s] are left out: around a reversal the
            Coulomb law is not linear in the filtered signals and biases the
            estimates (default a fifth of each joint's RMS rate; 0 keeps
            every row).
        q_guess: Where the log's first sample assembles from (nq,)
            (default: the robot's home configuration).
        regularization: ``physical``: weight of the pull to the nominal
            values, relative to the scaled fit.
        seed: Seed of the random states that find the base parameters.

    Raises:
        InvalidInputError: Bad arrays (shapes, non-finite, non-uniform
            times, too short a log) or a failed LMI solve.
        InvalidParametersError: An unknown method or a bad setting.
    """
    if not isinstance(robot, ParallelRobot):
        raise InvalidInputError("robot", robot, "expected a planar_pm robot")
    if method not in METHODS:
        raise InvalidParametersError("method", method, f"expected one of {', '.join(METHODS)}")
    n = robot.n_active
    regularization = float(as_number(regularization, "regularization", minimum=0.0))
    flags: dict[str, Any] = {
        "friction": bool(friction),
        "armature": bool(armature),
        "offset": bool(offset),
        "smoothing": positive_parameter("smoothing", smoothing, allow_zero=True),
    }
    s = prepare(t, q_a, tau_a, n, cutoff=cutoff, decimate=decimate, held=held)
    base = robot.base_parameters(
        friction=flags["friction"], armature=flags["armature"], offset=flags["offset"], seed=seed
    )
    Y, tau = _stack(robot, s, base, flags, q_guess)
    M = Y.shape[0]
    Yb = base.base_regressor(Y)  # (M, n, r)
    r = base.rank
    if slow is None:  # a fifth of each joint's RMS rate
        slow_ = 0.2 * np.sqrt((s.qd_a**2).mean(axis=0))
    else:
        slow_ = np.full(n, positive_parameter("slow", slow, allow_zero=True))
    keep = (np.abs(s.qd_a) >= slow_) if flags["friction"] else np.ones((M, n), dtype=bool)
    Y = np.where(keep[:, :, None], Y, 0.0)  # a left-out row: zero on both sides
    Yb = np.where(keep[:, :, None], Yb, 0.0)
    tau = np.where(keep, tau, 0.0)
    rows = keep.sum(axis=0)  # kept rows per joint
    A = Yb.reshape(M * n, r)
    b = tau.reshape(M * n)
    if rows.sum() <= r:
        raise InvalidInputError(
            "t", t, f"{int(rows.sum())} kept rows of {n} joints cannot fix {r} parameters"
        )
    beta, *_ = np.linalg.lstsq(A, b, rcond=None)
    res = (b - A @ beta).reshape(M, n)
    dof = np.maximum(rows - r / n, 1.0)
    sigma = np.sqrt((res**2).sum(axis=0) / dof)
    sigma = np.where(sigma > 0, sigma, 1.0)
    if method == "ols":
        weights = np.ones(n)
    else:
        weights = 1.0 / sigma
    Aw = (Yb * weights[None, :, None]).reshape(M * n, r)
    bw = (tau * weights[None, :]).reshape(M * n)
    if method != "ols":
        beta, *_ = np.linalg.lstsq(Aw, bw, rcond=None)
    theta0 = np.concatenate(
        (robot.inertial_parameters(), np.zeros(Y.shape[2] - 10 * (robot.model.njoints - 1)))
    )
    nb = robot.model.njoints - 1
    if method == "physical":
        signed = [
            k
            for k, nm in enumerate(base.standard_names)
            if k >= 10 * nb and not nm.endswith(".tau0")
        ]
        standard = _physical_fit(
            Y, tau, weights, theta0, nb, regularization, np.array(signed, dtype=int)
        )
        beta = base.to_base(standard)
    else:  # the nominal values, moved the least to the estimated base values
        K = base.K
        standard = theta0 + np.linalg.pinv(K) @ (beta - K @ theta0)
    resid = (bw - Aw @ beta).reshape(M, n) / weights[None, :]
    s2 = float(((bw - Aw @ beta) ** 2).sum() / (rows.sum() - r))
    cov = s2 * np.linalg.inv(Aw.T @ Aw)
    std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    with np.errstate(divide="ignore"):
        rel = 100.0 * std / np.abs(beta)
    return Identification(
        method=method,
        base=base,
        estimate=beta,
        std=std,
        relative_std=rel,
        condition=float(np.linalg.cond(A)),
        residual_rms=np.sqrt((resid**2).sum(axis=0) / np.maximum(rows, 1)),
        sigma=sigma,
        samples=M,
        standard=standard,
        friction=flags,
        nominal=robot,
    )
