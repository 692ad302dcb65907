"""A MuJoCo model of the paper's 3-RRR, for benchmarks only (``mujoco==3.17.0``, extra ``bench``).

The MJCF is written from the library's own Pinocchio model of the robot
(:attr:`planar_pm.ParallelRobot.model`, i.e. ``urdf/planar_3rrr.urdf`` /
:class:`planar_pm.RRR3Params`), joint by joint, so that it is the plant's
open chain and nothing else:

* one body per Pinocchio joint, at the joint's placement in its parent, with
  that joint's inertia (mass, centre of mass, full inertia matrix); hinges
  for ``RZ``, slides for ``PX``/``PY``. Massless intermediate bodies
  (the platform's ``x`` and ``y`` sliders, which MuJoCo refuses to move)
  are merged: the platform body carries the three joints ``slide x, slide y,
  hinge z`` in that order, which is Pinocchio's ``PX -> PY -> RZ`` chain since
  their placements are the identity. Bodies come in Pinocchio's (depth-first)
  order, so ``qpos``/``qvel`` are in Pinocchio's order too (checked on build).
* the platform is where the library's open chain has it: on its own planar
  joint from the base; all three loops are cut at ``C_i`` (the robot's loop
  declaration) and closed by ``<connect site1 site2>`` equalities between a
  site at ``leg{i}_tip`` and one at ``platform_c{i}``. With sites both points
  are explicit (with ``body1/anchor`` MuJoCo would infer the second point at
  ``qpos0``, which is not assembled).
* gravity as the Pinocchio model's ``(0, 0, -9.81)``: along the hinge axes,
  so it does no work (the 3-RRR is horizontal).
* ``motor`` actuators (gear 1, no limits) on the three actuated hinges;
  optional joint friction: viscous as joint ``damping`` (evaluated at every
  RK4 stage, as the plant's), Coulomb as ``frictionloss`` (a soft dry-friction
  constraint, not the exact ``sgn`` of eq. 63: close, not identical).
* 1 ms step, RK4 by default, no geoms (so no contacts).

Constraint stiffness: ``solref = "0.002 1"`` (time constant 2 ms, the
smallest MuJoCo accepts at a 1 ms step, critically damped) and ``solimp =
"0.9999 0.9999 0.001"`` (the largest impedance MuJoCo allows). What remains
is MuJoCo's constraint regularisation ``R = (1 - d) / d * A_ii`` with ``d =
0.9999``: the constraint forces and so the accelerations are off by about
``(1 - d) / d = 1e-4`` relative at an assembled state (see
:func:`acceleration_errors`, and its scan over ``d``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import planar_pm as pp

#: Default equality-constraint parameters (see the module docstring).
SOLREF = (0.002, 1.0)
SOLIMP = (0.9999, 0.9999, 0.001)
_AXES = {"RZ": ("hinge", "0 0 1"), "PX": ("slide", "1 0 0"), "PY": ("slide", "0 1 0")}


def _fmt(v) -> str:
    return " ".join(repr(float(x)) for x in np.asarray(v).ravel())


def _pose_attrs(M: pin.SE3) -> str:
    out = f'pos="{_fmt(M.translation)}"'
    if not np.allclose(M.rotation, np.eye(3), atol=0.0, rtol=0.0):
        qu = pin.Quaternion(M.rotation)
        out += f' quat="{_fmt([qu.w, qu.x, qu.y, qu.z])}"'
    return out


def _body_name(model: pin.Model, j: int) -> str:
    """The URDF link carried by joint ``j`` (its BODY frame), else the joint's name."""
    for f in model.frames:
        if f.type == pin.FrameType.BODY and f.parentJoint == j and f.placement.isIdentity():
            return f.name
    return model.names[j]


def mjcf(
    robot: pp.ParallelRobot | None = None,
    *,
    timestep: float = 1e-3,
    integrator: str = "RK4",
    friction: pp.Friction | None = None,
    solref: tuple[float, float] = SOLREF,
    solimp: tuple[float, ...] = SOLIMP,
    tolerance: float = 1e-10,
) -> str:
    """The MJCF text of ``robot`` (default: the paper's 3-RRR), see the module docstring.

    Args:
        robot: A robot whose joints are ``RZ``, ``PX`` or ``PY`` and whose loops are ``3d``.
        timestep: ``option/timestep`` [s].
        integrator: ``Euler``, ``RK4``, ``implicit`` or ``implicitfast``.
        friction: Actuated-joint friction (damping + frictionloss), or none.
        solref: ``(timeconst, dampratio)`` of the ``connect`` equalities.
        solimp: ``(dmin, dmax, width)`` of the ``connect`` equalities.
        tolerance: The constraint solver's tolerance.
    """
    robot = robot if robot is not None else pp.RRR3Robot.paper()
    model = robot.model
    g = model.gravity.linear
    # which joints merge into their child (massless, child placed at the identity)
    children: dict[int, list[int]] = {j: [] for j in range(model.njoints)}
    for j in range(1, model.njoints):
        children[model.parents[j]].append(j)
    merged_into: dict[int, int] = {}
    for j in range(1, model.njoints):
        kids = children[j]
        if (
            model.inertias[j].mass == 0.0
            and len(kids) == 1
            and model.jointPlacements[kids[0]].isIdentity()
        ):
            merged_into[j] = kids[0]
    active = set(robot.active_joints)
    damping = friction.viscous if friction is not None else 0.0
    frictionloss = friction.coulomb if friction is not None else 0.0
    sites: dict[int, list[str]] = {j: [] for j in range(model.njoints)}
    for loop in robot.declaration.loops:
        if loop.type != "3d":
            raise ValueError(f"loop {loop}: only 3d loops map to <connect>")
        for name in (loop.frame_a, loop.frame_b):
            f = model.frames[model.getFrameId(name)]
            if f.parentJoint in merged_into:
                raise ValueError(f"frame {name} sits on a merged massless joint")
            sites[f.parentJoint].append(f'<site name="{name}" {_pose_attrs(f.placement)}/>')

    def joint_xml(j: int) -> str:
        short = model.joints[j].shortname().replace("JointModel", "")
        if short not in _AXES:
            raise ValueError(f"joint {model.names[j]}: {short} has no MJCF mapping here")
        kind, axis = _AXES[short]
        extra = ""
        if model.names[j] in active and (damping or frictionloss):
            extra = f' damping="{damping!r}" frictionloss="{frictionloss!r}"'
        return f'<joint name="{model.names[j]}" type="{kind}" axis="{axis}"{extra}/>'

    def body_xml(j: int, indent: str) -> list[str]:
        chain = [j]
        while chain[-1] in merged_into:
            chain.append(merged_into[chain[-1]])
        last = chain[-1]
        Y = model.inertias[last]
        inertia = Y.inertia
        place = _pose_attrs(model.jointPlacements[j])
        lines = [f'{indent}<body name="{_body_name(model, last)}" {place}>']
        inner = indent + "  "
        full = [inertia[i, k] for i, k in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))]
        lines.append(
            f'{inner}<inertial pos="{_fmt(Y.lever)}" mass="{Y.mass!r}" fullinertia="{_fmt(full)}"/>'
        )
        lines += [inner + joint_xml(k) for k in chain]
        lines += [inner + s for s in sites[last]]
        for k in children[last]:
            lines += body_xml(k, inner)
        lines.append(f"{indent}</body>")
        return lines

    bodies: list[str] = []
    for j in children[0]:
        bodies += body_xml(j, "    ")
    equalities = [
        f'    <connect name="loop{i + 1}" site1="{lp.frame_a}" site2="{lp.frame_b}" '
        f'solref="{_fmt(solref)}" solimp="{_fmt(solimp)}"/>'
        for i, lp in enumerate(robot.declaration.loops)
    ]
    motors = [f'    <motor name="{n}" joint="{n}" gear="1"/>' for n in robot.active_joints]
    return "\n".join(
        [
            f'<mujoco model="{robot.kind}_planar_pm">',
            '  <compiler angle="radian" autolimits="true"/>',
            f'  <option timestep="{timestep!r}" integrator="{integrator}" gravity="{_fmt(g)}" '
            f'tolerance="{tolerance!r}" iterations="100"/>',
            "  <worldbody>",
            *bodies,
            "  </worldbody>",
            "  <equality>",
            *equalities,
            "  </equality>",
            "  <actuator>",
            *motors,
            "  </actuator>",
            "</mujoco>",
            "",
        ]
    )


def build(robot: pp.ParallelRobot | None = None, **kwargs):
    """``(MjModel, robot)``: the compiled :func:`mjcf`, joints checked against Pinocchio's order."""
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
