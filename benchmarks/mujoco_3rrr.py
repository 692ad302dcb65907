"""The MuJoCo model of the benchmark: the library's MJCF export, plus helpers (extra ``bench``).

The model is :meth:`planar_pm.ParallelRobot.mjcf_text` (module
:mod:`planar_pm.core.mjcf`) of the paper's 3-RRR by default, or of any robot:
the library's open chain (one body per Pinocchio joint with its inertia,
the platform's massless ``x``/``y`` sliders merged into the platform body,
``qpos``/``qvel`` in Pinocchio's order), the loops as ``<connect site1
site2>`` equalities between explicit sites, motors on the actuated joints,
Pinocchio's gravity, 1 ms RK4. This file used to write a 3-RRR-only MJCF by
hand; the export is its generalisation (it adds the URDF's joint and effort
limits, the visuals as non-colliding massless geoms, and a root body for
the base), and :func:`build` checks the result against Pinocchio's order.

Unlike the export, :func:`build` is frictionless unless ``friction`` is given
(the accuracy checks need the plant's frictionless dynamics).

Constraint stiffness: ``solref = "0.002 1"`` (time constant 2 ms, the
smallest MuJoCo accepts at a 1 ms step, critically damped: the export's
``(2 timestep, 1)``) and ``solimp = "0.9999 0.9999 0.001"`` (the largest
impedance MuJoCo allows). What remains is MuJoCo's constraint regularisation
``R = (1 - d) / d * A_ii`` with ``d = 0.9999``: the constraint forces and so
the accelerations are off by about ``(1 - d) / d = 1e-4`` relative at an
assembled state (see :func:`acceleration_errors`, and its scan over ``d``).
"""

from __future__ import annotations

import numpy as np

import planar_pm as pp
from planar_pm.core import mjcf as export

#: Default equality-constraint parameters (see the module docstring).
SOLREF = (0.002, 1.0)
SOLIMP = export.SOLIMP


def mjcf(robot: pp.ParallelRobot | None = None, **options) -> str:
    """The MJCF text of ``robot`` (default: the paper's 3-RRR): the library's export.

    Args:
        robot: Any robot of the core.
        **options: As :meth:`planar_pm.ParallelRobot.mjcf_text`; ``friction``
            defaults to none here, ``solref`` to :data:`SOLREF`.
    """
    robot = robot if robot is not None else pp.RRR3Robot.paper()
    options.setdefault("friction", None)
    options.setdefault("solref", SOLREF)
    return robot.mjcf_text(**options)


def build(robot: pp.ParallelRobot | None = None, **kwargs):
    """``(MjModel, robot)``: the compiled :func:`mjcf`, joints checked against Pinocchio's order.

    Args:
        robot: Any robot of the core (default: the paper's 3-RRR).
        **kwargs: As :func:`mjcf` (e.g. ``friction``, ``integrator``, ``solimp``).
    """
    import mujoco

    robot = robot if robot is not None else pp.RRR3Robot.paper()
    m = mujoco.MjModel.from_xml_string(mjcf(robot, **kwargs))
    pm = robot.model
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(m.njnt)]
    if names != list(pm.names[1:]) or m.nq != pm.nq or m.nv != pm.nv:
        raise AssertionError(f"MuJoCo joints {names} are not Pinocchio's {list(pm.names[1:])}")
    for i in range(m.njnt):  # one coordinate per joint, in the same order
        assert m.jnt_qposadr[i] == pm.idx_qs[i + 1] and m.jnt_dofadr[i] == pm.idx_vs[i + 1]
    return m, robot


def set_state(m, d, q: np.ndarray, v: np.ndarray) -> None:
    """Pinocchio's ``(q, v)`` into MuJoCo's data (same order, see :func:`build`)."""
    import mujoco

    mujoco.mj_resetData(m, d)
    d.qpos[:] = q
    d.qvel[:] = v


def actuated_acceleration(m, d, q, v, tau_a) -> np.ndarray:
    """MuJoCo's ``qdd_a`` at ``(q, v)`` with ``tau_a`` on the motors (``mj_forward``)."""
    import mujoco

    set_state(m, d, q, v)
    d.ctrl[:] = tau_a
    mujoco.mj_forward(m, d)
    return d.qacc[[int(m.jnt_dofadr[m.actuator_trnid[k, 0]]) for k in range(m.nu)]].copy()


def random_states(robot: pp.ParallelRobot, n: int, seed: int = 2026) -> list[tuple]:
    """``n`` assembled states ``(q, v, tau_a)`` around the paper's start pose, seeded.

    Poses within 6 cm / 0.06 rad of the kind's start, inside the workspace
    (clear of singularities); ``qd_a ~ N(0, 0.5)`` rad/s, ``tau_a ~ N(0, 2)``
    N m; ``q``, ``v`` by the library's assembly (``robot.state_at``).
    """
    rng = np.random.default_rng(seed)
    X0 = np.array(robot.defaults.start)
    out = []
    while len(out) < n:
        X = X0 + rng.uniform(-0.06, 0.06, robot.task_dim)
        if not robot.in_workspace(X):
            continue
        q = robot.pose_configuration(X)
        st = robot.state_at(q, rng.normal(0.0, 0.5, robot.n_active))
        out.append((st.q.copy(), st.v.copy(), rng.normal(0.0, 2.0, robot.n_active)))
    return out


def acceleration_errors(m, robot: pp.ParallelRobot, states: list[tuple]) -> dict[str, float]:
    """MuJoCo's ``qdd_a`` against the library's, at assembled ``states`` (frictionless model).

    Returns the largest relative error (max-norm of the difference over the
    max-norm of the reference, per state) against ``State.forward_dynamics``
    against ``pin.constraintDynamics`` (:class:`planar_pm.ConstrainedDynamics`)
    and against the plant's ``"planar"`` engine, the largest loop residual
    MuJoCo sees there, and the largest relative difference of the library's
    paths (``constraintDynamics`` against each of the other two).
    """
    import mujoco

    d = mujoco.MjData(m)
    cd = pp.ConstrainedDynamics(robot)
    planar = pp.Plant(robot, engine="planar", baumgarte=(0.0, 0.0))  # the plant's own engine
    ia = robot.active_index
    e_fd = e_cd = e_lib = e_pl = res = 0.0
    for q, v, tau in states:
        st = robot.state_at(q, v[ia])
        lib = st.forward_dynamics(tau)
        ref = cd(q, v, robot.actuated_vector(tau))[ia]
        pl = planar.acceleration(q, v, np.asarray(tau, dtype=float), 0.0)[ia]
        mj = actuated_acceleration(m, d, q, v, tau)
        scale = float(np.abs(lib).max())
        e_fd = max(e_fd, float(np.abs(mj - lib).max()) / scale)
        e_cd = max(e_cd, float(np.abs(mj - ref).max()) / scale)
        e_pl = max(e_pl, float(np.abs(mj - pl).max()) / scale)
        e_lib = max(
            e_lib, float(np.abs(ref - lib).max()) / scale, float(np.abs(ref - pl).max()) / scale
        )
        eq = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        res = max(res, float(np.abs(d.efc_pos[eq]).max()))
    return {
        "vs_forward_dynamics": e_fd,
        "vs_constraint_dynamics": e_cd,
        "vs_planar_engine": e_pl,
        "library_paths": e_lib,
        "mujoco_loop_residual_m": res,
    }


def extrapolated_error(robot: pp.ParallelRobot, states: list[tuple]) -> float:
    """Max relative error of MuJoCo's ``qdd_a`` extrapolated to a hard constraint (``d -> 1``).

    The regularisation error is linear in ``r = (1 - d) / d`` to first order:
    from ``d = 0.999`` and ``0.9999``, Richardson's ``(a_2 r_1 - a_1 r_2) / (r_1 -
    r_2)`` removes it; what is left is second order in ``r`` plus any real
    difference of the two models.
    """
    import mujoco

    ds = (0.999, 0.9999)
    ms = [build(robot, solimp=(d, d, 0.001))[0] for d in ds]
    datas = [mujoco.MjData(m) for m in ms]
    r1, r2 = ((1 - d) / d for d in ds)
    ia = robot.active_index
    worst = 0.0
    for q, v, tau in states:
        lib = robot.state_at(q, v[ia]).forward_dynamics(tau)
        a1, a2 = (actuated_acceleration(m, d, q, v, tau) for m, d in zip(ms, datas))
        hard = (a2 * r1 - a1 * r2) / (r1 - r2)
        worst = max(worst, float(np.abs(hard - lib).max()) / float(np.abs(lib).max()))
    return worst
