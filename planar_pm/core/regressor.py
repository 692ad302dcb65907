r"""The closed chain's dynamics, linear in its inertial parameters: regressors and base parameters.

The open chain's inverse dynamics is linear in the standard parameters of
its bodies, ``tau_o = Y_o(q, v, a) theta`` (Pinocchio's
``computeJointTorqueRegressor``: 10 per body, ``m, m c_x, m c_y, m c_z,
I_xx, I_xy, I_yy, I_xz, I_yz, I_zz``, the inertia about the joint frame's
origin, in the joint's frame). Projected as the dynamics are (paper eq. 27,
``tau_a = W^T tau_o`` at ``v = W qd_a``, ``a = W qdd_a + Wdot qd_a``), the
closed chain's efforts are linear in the same parameters:

.. math::

    \tau_a = Y_a \theta,\qquad Y_a = W^T Y_o(q, W \dot q_a, W \ddot q_a + \dot W \dot q_a).

**The Slotine-Li form.** Adaptive laws need ``Y_a(q, qd_a, v_r, a_r) theta =
M_a a_r + C_a(q, qd_a) v_r + g_a`` with a reference rate ``v_r != qd_a``;
``C_a = W^T (M_o Wdot + C_o W)`` with ``Wdot`` and ``C_o`` at ``qd_a``
(eq. 27). So ``Y_o`` is needed at ``M_o (W a_r + Wdot v_r) + C_o(q, v) w +
g_o`` with ``w = W v_r``. Pinocchio's regressor gives ``C_o(q, v) v`` (one
velocity twice); the Christoffel form ``C_o(q, v) w = sum_jk Gamma_ijk w_j
v_k`` has ``Gamma_ijk`` symmetric in ``j, k``, so ``C_o(q, v) w = C_o(q, w)
v`` and polarisation gives it exactly:

.. math::

    C_o(q, v)\, w = \tfrac14 \big(Y_o(q, v + w, 0) - Y_o(q, v - w, 0)\big)\,\theta

(gravity cancels in the difference; Pinocchio's ``computeCoriolisMatrix``
is that Christoffel form: the polarisation equals ``C_o w`` to 3e-17 on the
five-bar, a test).

**Actuator columns** (optional, per actuated joint ``j``): viscous friction
``f_v qd_j``, Coulomb friction ``f_c s(qd_j)`` (``s`` the sign, or the
plant's saturation with a smoothing band), armature ``I_a qdd_j`` (a rotor's
inertia reflected to the joint) and an effort offset ``tau_0``.

**Base parameters.** Many parameters do not move the actuated efforts (a
planar chain's out-of-plane inertias and ``z`` moments) or only in fixed
combinations. :func:`base_parameters` finds the identifiable combinations
numerically: regressors stacked at random assembled states, their columns
kept in a preferred order while independent (QR updates).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from planar_pm._checks import finite_result
from planar_pm.core.state import State
from planar_pm.errors import AssemblyError, InvalidInputError, SingularConfigurationError

#: The ten standard parameters of a body, in Pinocchio's order.
BODY_PARAMETERS = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")

#: Parameters that cannot move a chain turning about ``z`` in its plane.
OUT_OF_PLANE = ("mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz")


def inertial_parameters(model: pin.Model) -> np.ndarray:
    """The open chain's standard parameters (10 nb,), Pinocchio's order (body by body).

    Args:
        model: The open chain.
    """
    return np.concatenate(
        [np.asarray(model.inertias[i].toDynamicParameters()) for i in range(1, model.njoints)]
    )


def parameter_names(
    robot: Any, *, friction: bool = False, armature: bool = False, offset: bool = False
) -> tuple[str, ...]:
    """Column names of :func:`regressor`: ``<joint>.<parameter>``, then the actuator columns.

    The bodies are named by the joints that carry them (Pinocchio's order);
    actuator columns are ``<joint>.fv``, ``.fc`` (``friction``), ``.Ia``
    (``armature``), ``.tau0`` (``offset``), per actuated joint.

    Args:
        robot: The robot.
        friction: Viscous and Coulomb columns.
        armature: Armature columns.
        offset: Effort offset columns.
    """
    m = robot.model
    names = [f"{m.names[i]}.{p}" for i in range(1, m.njoints) for p in BODY_PARAMETERS]
    act = list(robot.active_joints)
    if friction:
        names += [f"{j}.fv" for j in act] + [f"{j}.fc" for j in act]
    if armature:
        names += [f"{j}.Ia" for j in act]
    if offset:
        names += [f"{j}.tau0" for j in act]
    return tuple(names)


def _coulomb(qd: np.ndarray, smoothing: float) -> np.ndarray:
    if smoothing > 0.0:
        return np.clip(qd / smoothing, -1.0, 1.0)
    return np.sign(qd)


def actuator_columns(
    qd_a: np.ndarray,
    qdd_a: np.ndarray,
    *,
    friction: bool,
    armature: bool,
    offset: bool,
    smoothing: float = 0.0,
) -> np.ndarray:
    """The actuator block (n_a, k) of the regressor at one sample.

    Args:
        qd_a: Actuated rates (n_a,).
        qdd_a: Actuated accelerations (n_a,).
        friction: Viscous and Coulomb columns (``qd_j``, ``s(qd_j)``).
        armature: Armature columns (``qdd_j``).
        offset: Offset columns (ones).
        smoothing: Coulomb smoothing band [rad/s or m/s] (0: the sign).
    """
    blocks = []
    if friction:
        blocks += [np.diag(qd_a), np.diag(_coulomb(qd_a, smoothing))]
    if armature:
        blocks.append(np.diag(qdd_a))
    if offset:
        blocks.append(np.eye(len(qd_a)))
    return np.hstack(blocks) if blocks else np.zeros((len(qd_a), 0))


def regressor(robot: Any, st: State, qdd_a: np.ndarray) -> np.ndarray:
    """``Y_a`` (n_a, 10 nb) at an assembled state and actuated accelerations.

    Args:
        robot: The robot.
        st: The state (with its velocity).
        qdd_a: Actuated accelerations (n_a,), checked.
    """
    model, closure = robot.model, robot.closure
    d = st.data.pin
    v = st._need_v()
    a = np.zeros(model.nv)
    a[robot.active_index] = qdd_a
    a[robot.dependent_index] = st.factor.solve(-closure.drift(d, st.q, v, a))
    Y = pin.computeJointTorqueRegressor(model, d, st.q, v, a)
    return finite_result(st.W.T @ Y, "regressor", qd_a=st.qd_a, qdd_a=qdd_a)


def slotine_li_regressor(robot: Any, st: State, v_r: np.ndarray, a_r: np.ndarray) -> np.ndarray:
    """``Y_a(q, qd_a, v_r, a_r)`` (n_a, 10 nb): ``Y_a theta = M_a a_r + C_a v_r + g_a``.

    ``C_a`` the core's, at the state's ``qd_a`` (module docstring).

    Args:
        robot: The robot.
        st: The state (with its velocity ``qd_a``).
        v_r: Reference rates (n_a,), checked.
        a_r: Reference accelerations (n_a,), checked.
    """
    model = robot.model
    d = st.data.pin
    v = st._need_v()
    W = st.W
    w = W @ v_r
    acc = W @ a_r + st.Wdot @ v_r
    zero = np.zeros(model.nv)
    Y = np.array(pin.computeJointTorqueRegressor(model, d, st.q, zero, acc))
    Yp = np.array(pin.computeJointTorqueRegressor(model, d, st.q, v + w, zero))
    Ym = pin.computeJointTorqueRegressor(model, d, st.q, v - w, zero)
    Y += 0.25 * (Yp - Ym)
    return finite_result(W.T @ Y, "slotine_li_regressor", qd_a=st.qd_a, v_r=v_r, a_r=a_r)


@dataclass(frozen=True)
class BaseParameters:
    """The identifiable combinations of a robot's parameters (its base parameters).

    ``Y theta = Y[:, columns] (K theta)`` for every regressor ``Y`` of the
    robot: the base parameters are ``theta_b = K theta``, and ``Y_b =
    Y[:, columns]`` their regressor.

    Attributes:
        names: Each base parameter as a combination of standard ones
            (``"leg1_active.Izz + 0.0625 leg1_passive.m"``).
        columns: The regressor columns kept (r,), one per base parameter.
        K: The map from standard to base values (r, p).
        standard_names: The names of the ``p`` regressor columns.
        unidentifiable: Standard parameters that move no actuated effort,
            each with why.
        rank: ``r``, the number of base parameters.
        samples: How many random states were stacked.
        condition: Condition number of the stacked base regressor (columns
            scaled to unit norm).
    """

    names: tuple[str, ...]
    columns: np.ndarray
    K: np.ndarray
    standard_names: tuple[str, ...]
    unidentifiable: dict[str, str]
    rank: int
    samples: int
    condition: float

    def to_base(self, theta: np.ndarray) -> np.ndarray:
        """``K theta``: base values (r,) of standard values (p,).

        Args:
            theta: Standard parameters (p,), in the order of ``standard_names``.
        """
        theta = np.asarray(theta, dtype=float)
        if theta.shape != (self.K.shape[1],):
            raise InvalidInputError("theta", theta, f"expected {self.K.shape[1]} values")
        return self.K @ theta

    def base_regressor(self, Y: np.ndarray) -> np.ndarray:
        """``Y[..., columns]``: the base regressor of full regressors (..., p).

        Args:
            Y: Regressor rows with ``p`` columns.
        """
        return np.asarray(Y)[..., self.columns]


def _combination(names: tuple[str, ...], base: int, deps: list[tuple[int, float]]) -> str:
    text = names[base]
    for j, c in deps:
        sign = "-" if c < 0 else "+"
        mag = abs(c)
        coef = "" if abs(mag - 1.0) < 1e-9 else f"{mag:.6g} "
        text += f" {sign} {coef}{names[j]}"
    return text


#: The order in which a body's parameters are preferred as base parameters (the
#: in-plane ones first, as they are usually written: ``Izz + m l^2``).
PREFERENCE = ("Izz", "mx", "my", "m", "mz", "Ixx", "Iyy", "Ixy", "Ixz", "Iyz")


def _preferred_order(names: tuple[str, ...]) -> list[int]:
    rank = {p: k for k, p in enumerate(PREFERENCE)}

    def key(j: int) -> tuple[int, int, int]:
        body, _, par = names[j].rpartition(".")
        if par in rank:  # inertial: by body (Pinocchio's order), then preference
            return (0, j // 10, rank[par])
        return (1, j, 0)  # actuator columns after, in their order

    return sorted(range(len(names)), key=key)


def base_parameters(Y: np.ndarray, names: tuple[str, ...], samples: int) -> BaseParameters:
    """The base parameters of stacked regressor rows ``Y`` (rows, p).

    Columns are scaled to unit norm and taken in a preferred order (body by
    body; per body ``Izz, mx, my, m``, then the out-of-plane ones; the
    actuator columns last): a column is a base parameter when it is
    independent of those kept before it (its part orthogonal to them above
    ``1e-8``, by QR updates); every other nonzero column is a combination of
    the kept ones, coefficients by least squares (those below ``1e-9``
    dropped). So the names read as usual (``leg1_active.Izz + 0.04
    leg1_passive.m``).

    Args:
        Y: Stacked regressor rows (rows, p) at varied states.
        names: Names of the p columns.
        samples: The number of states stacked (recorded).
    """
    Y = np.asarray(Y, dtype=float)
    p = Y.shape[1]
    norms = np.linalg.norm(Y, axis=0)
    scale_ref = norms.max() if norms.size else 0.0
    zero = norms <= 1e-12 * max(scale_ref, 1e-300)
    Q = np.zeros((Y.shape[0], 0))
    kept = []
    for j in _preferred_order(tuple(names)):
        if zero[j]:
            continue
        c = Y[:, j] / norms[j]
        for _ in range(2):  # Gram-Schmidt, twice for round-off
            c = c - Q @ (Q.T @ c)
        nc = float(np.linalg.norm(c))
        if nc > 1e-8:
            Q = np.hstack((Q, (c / nc)[:, None]))
            kept.append(j)
    base_cols = np.sort(np.array(kept, dtype=int))
    r = base_cols.size
    dep_cols = np.setdiff1d(np.flatnonzero(~zero), base_cols)
    Yb = Y[:, base_cols]
    K = np.zeros((r, p))
    K[np.arange(r), base_cols] = 1.0
    combos: dict[int, list[tuple[int, float]]] = {i: [] for i in range(r)}
    if dep_cols.size:
        beta = np.linalg.lstsq(Yb, Y[:, dep_cols], rcond=None)[0]
        beta[np.abs(beta) < 1e-9] = 0.0
        K[:, dep_cols] = beta
        for jj, j in enumerate(dep_cols):
            for i in np.flatnonzero(beta[:, jj]):
                combos[int(i)].append((int(j), float(beta[i, jj])))
    base_names = tuple(_combination(names, int(c), combos[i]) for i, c in enumerate(base_cols))
    why = {}
    for z in np.flatnonzero(zero):
        name = names[int(z)]
        planar = name.rsplit(".", 1)[-1] in OUT_OF_PLANE
        why[name] = (
            "moves no actuated effort: out of the plane of motion (the chain turns about z)"
            if planar
            else "moves no actuated effort at any sampled state (for instance the mass "
            "and first moments of a body on a fixed axis, without gravity in the plane)"
        )
    for j in dep_cols:
        if not K[:, j].any():
            why[names[j]] = "its column vanishes against the others (no effect)"
    cond = float(np.linalg.cond(Yb / np.linalg.norm(Yb, axis=0))) if r else float("inf")
    return BaseParameters(base_names, base_cols, K, tuple(names), why, r, samples, cond)


def random_stack(
    robot: Any,
    samples: int,
    seed: int,
    spread: float,
    *,
    friction: bool = False,
    armature: bool = False,
    offset: bool = False,
) -> tuple[np.ndarray, int]:
    """Regressor rows stacked at ``samples`` random assembled states: (samples n_a, p), count.

    The actuated coordinates within ``spread`` of the home pose's (a
    prismatic joint ``spread / 5`` m), rates and accelerations standard
    normal, Coulomb columns as signs; a draw that does not assemble, or lies
    within 0.05 of a singularity, is drawn again (at most ``20 samples``
    draws).

    Args:
        robot: The robot.
        samples: The number of states.
        seed: The random generator's seed.
        spread: Half-width of the box [rad].
        friction: With the viscous and Coulomb columns.
        armature: With the armature columns.
        offset: With the offset columns.
    """
    rng = np.random.default_rng(seed)
    n = robot.n_active
    if robot.has_task:
        q0 = robot.pose_configuration(robot.home_pose)
    else:
        q0 = robot.home_configuration
    qa0 = q0[robot.active_index]
    half = np.where(np.asarray(robot.prismatic), spread / 5.0, spread)
    data = robot.create_data()
    rows: list[np.ndarray] = []
    tries = 0
    while len(rows) < samples and tries < 20 * samples:
        tries += 1
        qa = qa0 + rng.uniform(-1.0, 1.0, n) * half
        qd, qdd = rng.standard_normal(n), rng.standard_normal(n)
        try:
            st = robot.state(qa, qd, q_guess=q0, data=data)
            if robot.singularity_margins(st.q, data=data).parallel < 0.05:
                continue
        except (AssemblyError, SingularConfigurationError):
            continue
        Y = regressor(robot, st, qdd)
        extra = actuator_columns(qd, qdd, friction=friction, armature=armature, offset=offset)
        rows.append(np.hstack((Y, extra)))
    if len(rows) < samples:
        raise InvalidInputError(
            "samples", samples, f"only {len(rows)} of {tries} random states assembled"
        )
    return np.vstack(rows), len(rows)
