"""The MJCF export (``planar_pm.core.mjcf``): MuJoCo and Pinocchio read the same robot back.

On every kind, a robot from files and the 6d-loop robot of
``examples/data/two_rpr_6d``: MuJoCo 3.17 (the ``bench`` extra) loads the
text, its joints in Pinocchio's order; its forward dynamics at seeded
assembled states agree with the library's to the constraint softness; a
frictionless open-loop run agrees with the plant; Pinocchio reads the file
back into the same open chain and loops. Then the options, the bad inputs
and the CLI.

Tolerances (named below, measured on the shipped robots):

* ``ACC_REL``: MuJoCo's soft equalities (``solimp`` ``d = 0.9999``) leave
  the constraint forces regularised by ``(1 - d) / d = 1e-4``; MuJoCo's
  ``qdd_a`` is off by 5e-5 (five-bar) to 2.5e-4 (3-RPR from files) relative
  (max-norm over max-norm) at 20 states; 1e-3 leaves margin, and 10 times less softness
  (``d = 0.999``) gives 10 times the error (checked).
* ``RUN_REL``: a 0.3 s open-loop run with sinusoidal torques, 1 ms RK4 in
  both: ``q_a`` apart by 1.5e-8 (3-RRR) to 4e-7 (the 6d loop) of how far it
  moved (about 0.03 rad or m) (the softness
  acts mostly across the loops, where MuJoCo's stiff constraint holds it).
* ``READ_BACK``: Pinocchio's read-back model, rounding only (1e-15 measured).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco  # the bench extra
import numpy as np
import pinocchio as pin
import pytest

import planar_pm as pp
from planar_pm.app import cli
from planar_pm.core import mjcf
from planar_pm.robots import write_kind_files

DATA = Path(__file__).resolve().parent.parent / "examples" / "data"
URDF = Path(__file__).resolve().parent.parent / "urdf"
ACC_REL = 1e-3  # MuJoCo's qdd_a vs State.forward_dynamics (see the module docstring)
RUN_REL = 1e-5  # open-loop q_a difference / motion over 0.3 s
READ_BACK = 1e-12  # Pinocchio's read-back: crba, rnea, gravity (absolute)
CD_REL = 1e-10  # constraintDynamics on the read-back constraints vs the library's


def _robots() -> dict[str, pp.ParallelRobot]:
    return {
        "3-RRR": pp.load_robot("3-RRR"),
        "3-RPR": pp.load_robot("3-RPR"),
        "five-bar": pp.load_robot("five-bar"),
        "files": pp.load_robot(URDF / "planar_3rpr.urdf", loops=URDF / "planar_3rpr.yaml"),
        "6d": pp.load_robot(DATA / "two_rpr_6d.urdf", loops=DATA / "two_rpr_6d.yaml"),
    }


ROBOTS = _robots()
NAMES = list(ROBOTS)


def _load(text: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(text)


def _states(robot: pp.ParallelRobot, n: int = 5, seed: int = 11) -> list[tuple]:
    """``n`` assembled ``(q, v, tau_a)`` within 4 cm / 0.04 rad of the start, seeded."""
    rng = np.random.default_rng(seed)
    start = robot.defaults.start
    X0 = np.array(start if start is not None else robot.home_pose)
    out = []
    while len(out) < n:
        X = X0 + rng.uniform(-0.04, 0.04, robot.task_dim)
        if not robot.in_workspace(X):
            continue
        st = robot.state_at(robot.pose_configuration(X), rng.normal(0.0, 0.5, robot.n_active))
        out.append((st.q.copy(), st.v.copy(), rng.normal(0.0, 2.0, robot.n_active)))
    return out


def _qacc_a(m, d, q, v, tau) -> np.ndarray:
    mujoco.mj_resetData(m, d)
    d.qpos[:] = q
    d.qvel[:] = v
    d.ctrl[:] = tau
    mujoco.mj_forward(m, d)
    return d.qacc[[int(m.jnt_dofadr[m.actuator_trnid[k, 0]]) for k in range(m.nu)]].copy()


def _acc_error(m, robot, states) -> tuple[float, float]:
    """Max relative error of MuJoCo's qdd_a, and MuJoCo's largest loop residual there."""
    d = mujoco.MjData(m)
    worst = residual = 0.0
    ia = robot.active_index
    for q, v, tau in states:
        lib = robot.state_at(q, v[ia]).forward_dynamics(tau)
        mj = _qacc_a(m, d, q, v, tau)
        worst = max(worst, float(np.abs(mj - lib).max() / np.abs(lib).max()))
        eq = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        residual = max(residual, float(np.abs(d.efc_pos[eq]).max()))
    return worst, residual


@pytest.mark.parametrize("name", NAMES)
def test_mujoco_loads_the_open_chain_in_pinocchio_order(name):
    robot = ROBOTS[name]
    m = _load(robot.mjcf_text())
    pm = robot.model
    joints = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(m.njnt)]
    assert joints == list(pm.names[1:]) and (m.nq, m.nv) == (pm.nq, pm.nv)
    assert list(m.jnt_qposadr) == list(pm.idx_qs[1:]) == list(m.jnt_dofadr)
    motors = [int(m.jnt_dofadr[m.actuator_trnid[k, 0]]) for k in range(m.nu)]
    assert motors == list(robot.active_index)  # ctrl is tau_a, in q_a order
    assert np.allclose(m.opt.gravity, pm.gravity.linear, rtol=0, atol=1e-15)
    assert m.opt.timestep == 1e-3 and m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    kinds = {"3d": mujoco.mjtEq.mjEQ_CONNECT, "6d": mujoco.mjtEq.mjEQ_WELD}
    loops = robot.declaration.loops
    assert [m.eq_type[k] for k in range(m.neq)] == [kinds[lp.type] for lp in loops]
    assert np.allclose(m.eq_solref, [0.002, 1.0]) and np.allclose(m.eq_solimp[:, :3], mjcf.SOLIMP)
    # total mass of the moving bodies: the open chain's
    moving = sum(float(m.body_mass[b]) for b in range(m.nbody) if m.body_weldid[b] != 0)
    assert moving == pytest.approx(sum(Y.mass for Y in pm.inertias[1:]), rel=1e-14)
    # no geom collides or weighs
    assert m.ngeom > 0 and not np.any(m.geom_contype) and not np.any(m.geom_conaffinity)
    assert set(m.geom_group) == {2}


@pytest.mark.parametrize("name", NAMES)
def test_forward_dynamics_agree_to_the_softness(name):
    robot = ROBOTS[name]
    states = _states(robot)
    err, residual = _acc_error(_load(robot.mjcf_text(friction=None)), robot, states)
    assert residual < 1e-12, residual  # the sites are where the library's frames are
    assert err < ACC_REL, (name, err)
    softer = _load(robot.mjcf_text(friction=None, solimp=(0.999, 0.999, 0.001)))
    ratio = _acc_error(softer, robot, states)[0] / err
    assert 8.0 < ratio < 12.0, (name, ratio)  # the error is the softness (1 - d) / d


@pytest.mark.parametrize("name", NAMES)
def test_open_loop_run_agrees_with_the_plant(name):
    robot = ROBOTS[name]
    m = _load(robot.mjcf_text(friction=None))
    d = mujoco.MjData(m)
    plant = pp.Plant(robot)
    start = robot.defaults.start
    plant.reset(np.array(start if start is not None else robot.home_pose))
    mujoco.mj_resetData(m, d)
    d.qpos[:], d.qvel[:] = plant.q, plant.v
    ia = robot.active_index
    q0 = plant.q[ia].copy()
    st = robot.state_at(plant.q, np.zeros(robot.n_active))
    dt, n = 1e-3, 300
    phase = np.arange(robot.n_active)
    apart = 0.0
    for k in range(n):  # gravity held, plus 1 rad/s^2 (or m/s^2) sinusoids through M_a
        tau = st.g + st.M @ np.sin(2.0 * np.pi * 2.0 * k * dt + phase)
        d.ctrl[:] = tau
        mujoco.mj_step(m, d)
        plant.step(tau, dt)
        apart = max(apart, float(np.abs(d.qpos[ia] - plant.q[ia]).max()))
    moved = float(np.abs(plant.q[ia] - q0).max())
    assert moved > 1e-3, moved
    assert apart < RUN_REL * moved, (name, apart, moved)


def _gravity(text: str) -> np.ndarray:
    return np.array([float(x) for x in ET.fromstring(text).find("option").get("gravity").split()])


def _read_back(robot, tmp_path, builder: str):
    path = tmp_path / f"{robot.name}.xml"
    robot.write_mjcf(path)
    if builder == "legacy":
        pm, constraints = pin.buildModelAndLegacyConstraintsFromMJCF(str(path))
    else:  # the anchor constraints, converted to RigidConstraintModels
        pm, points, frames = pin.buildModelAndConstraintsFromMJCF(str(path))
        constraints = pin.StdVec_RigidConstraintModel()
        for c in [*points, *frames]:
            constraints.append(pin.convertToRigidConstraintModel(pm, c))
    # Pinocchio's MJCF reader leaves option/gravity: set it from the file
    pm.gravity = pin.Motion(_gravity(path.read_text()), np.zeros(3))
    return pm, constraints


@pytest.mark.parametrize("builder", ["legacy", "anchor"])
@pytest.mark.parametrize("name", NAMES)
def test_pinocchio_reads_back_the_chain_and_its_loops(name, builder, tmp_path):
    robot = ROBOTS[name]
    pm, constraints = _read_back(robot, tmp_path, builder)
    model = robot.model
    assert (pm.nq, pm.nv) == (model.nq, model.nv)
    # the same joints in the same order; a merged body's joints as one composite joint
    names = []
    for j in range(1, pm.njoints):
        jm = pm.joints[j]
        if jm.shortname() == "JointModelComposite":
            first = pm.names[j].removeprefix("Composite_")
            k = model.getJointId(first)
            names += list(model.names[k : k + jm.nq])
        else:
            names.append(pm.names[j])
        assert jm.idx_q == model.joints[model.getJointId(names[-jm.nq])].idx_q
    assert names == list(model.names[1:])
    rng = np.random.default_rng(3)
    d, dr = model.createData(), pm.createData()
    for _ in range(4):
        q, v, a = (
            rng.uniform(-1.0, 1.0, model.nq),
            rng.normal(size=model.nv),
            rng.normal(size=model.nv),
        )
        assert np.abs(pin.crba(pm, dr, q) - pin.crba(model, d, q)).max() < READ_BACK
        assert np.abs(pin.rnea(pm, dr, q, v, a) - pin.rnea(model, d, q, v, a)).max() < READ_BACK
        g = pin.computeGeneralizedGravity(model, d, q)
        assert np.abs(pin.computeGeneralizedGravity(pm, dr, q) - g).max() < READ_BACK
    assert len(constraints) == len(robot.declaration.loops)
    sizes = {"3d": pin.ContactType.CONTACT_3D, "6d": pin.ContactType.CONTACT_6D}
    assert [c.type for c in constraints] == [sizes[lp.type] for lp in robot.declaration.loops]
    datas = pin.StdVec_RigidConstraintData()
    for c in constraints:
        datas.append(c.createData())
    pin.initConstraintDynamics(pm, dr, constraints, datas)
    prox = pin.ProximalSettings(1e-15, 1e-10, 100)
    reference = pp.ConstrainedDynamics(robot)
    for q, v, tau_a in _states(robot, 3):
        tau = robot.actuated_vector(tau_a)
        qdd = pin.constraintDynamics(pm, dr, q, v, tau, constraints, datas, prox).copy()
        ref = reference(q, v, tau)
        assert np.abs(qdd - ref).max() < CD_REL * np.abs(ref).max(), (name, builder)


# -- what is written ------------------------------------------------------------------------


def _joint_attrs(text: str, name: str) -> dict[str, str]:
    el = ET.fromstring(text).find(f".//joint[@name='{name}']")
    assert el is not None
    return dict(el.attrib)


def test_friction_limits_and_visuals():
    robot = ROBOTS["3-RPR"]
    coulomb, viscous, _ = robot.defaults.friction
    m = _load(robot.mjcf_text())  # default: the kind's friction on the actuated joints only
    for j in range(m.njnt):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
        active = name in robot.active_joints
        assert m.dof_damping[j] == (viscous if active else 0.0)
        assert m.dof_frictionloss[j] == (coulomb if active else 0.0)
        k = robot.model.joints[robot.model.getJointId(name)].idx_q
        lo, hi = robot.model.lowerPositionLimit[k], robot.model.upperPositionLimit[k]
        assert m.jnt_limited[j] and tuple(m.jnt_range[j]) == (lo, hi)
    effort = robot.model.effortLimit[robot.active_index]
    assert np.array_equal(m.actuator_ctrlrange, np.c_[-effort, effort])
    assert np.array_equal(m.actuator_forcerange, np.c_[-effort, effort])
    assert m.actuator_ctrllimited.all() and m.actuator_forcelimited.all()
    m2 = _load(robot.mjcf_text(friction=pp.Friction(0.2, 0.1), limits=False, visuals=False))
    assert set(m2.dof_damping[robot.active_index]) == {0.1}
    assert set(m2.dof_frictionloss[robot.active_index]) == {0.2}
    assert not m2.jnt_limited.any() and not m2.actuator_ctrllimited.any() and m2.ngeom == 0
    per_joint = robot.mjcf_text(friction=[(0.1, 0.2, 0.0), (0.3, 0.4), pp.Friction.none()])
    assert _joint_attrs(per_joint, "leg2_slider")["damping"] == "0.4"
    assert "damping" not in _joint_attrs(per_joint, "leg3_slider")
    off = _load(robot.mjcf_text(friction=None))
    assert not off.dof_damping.any() and not off.dof_frictionloss.any()
    # the visuals change no dynamics
    assert np.array_equal(m.body_mass, m2.body_mass)
    assert np.array_equal(m.body_inertia, m2.body_inertia)


def test_meshes_inline_or_by_file(tmp_path):
    robot = ROBOTS["3-RRR"]  # its platform mesh is an ASCII STL: MuJoCo reads binary only
    text = robot.mjcf_text()
    mesh = ET.fromstring(text).find("asset/mesh")
    assert mesh is not None and mesh.get("vertex") and mesh.get("file") is None
    assert _load(text).nmesh == 1
    # the same robot from files, its mesh a binary STL: referred to by its absolute path
    write_kind_files("3-RRR", tmp_path / "r.urdf")
    stl = tmp_path / "meshes" / "platform.stl"
    vertices = robot.visual_model.geometryObjects[-1].geometry
    tris = [vertices.tri_indices(i) for i in range(vertices.num_tris)]
    pts = np.asarray(vertices.vertices(), dtype="<f4")
    body = bytearray(80) + len(tris).to_bytes(4, "little")
    for t in tris:
        body += np.zeros(3, "<f4").tobytes() + pts[[t[0], t[1], t[2]]].tobytes() + bytes(2)
    stl.write_bytes(bytes(body))
    from_files = pp.load_robot(tmp_path / "r.urdf", loops=tmp_path / "r.yaml")
    text = from_files.mjcf_text()
    mesh = ET.fromstring(text).find("asset/mesh")
    assert mesh is not None and mesh.get("file") == str(stl.resolve())
    m = _load(text)
    assert m.nmesh == 1 and m.mesh_vertnum[0] == 6


def test_options_are_written():
    robot = ROBOTS["five-bar"]
    m = _load(robot.mjcf_text(timestep=0.002, integrator="implicitfast", solver="CG", name="fb"))
    assert m.opt.timestep == 0.002 and m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.solver == mujoco.mjtSolver.mjSOL_CG and np.allclose(m.eq_solref, [0.004, 1.0])
    assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, 0) == "world"
    assert ET.fromstring(robot.mjcf_text(name="fb")).get("model") == "fb"
    m = _load(robot.mjcf_text(solref=(0.01, 0.5), solimp=(0.9, 0.95, 0.002, 0.5, 2.0)))
    assert np.allclose(m.eq_solref, [0.01, 0.5])
    assert np.allclose(m.eq_solimp, [0.9, 0.95, 0.002, 0.5, 2.0])
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, robot.declaration.task_frame)
    assert site >= 0  # the task frame has a site


def test_write_mjcf(tmp_path):
    path = ROBOTS["6d"].write_mjcf(tmp_path / "sub" / "r.xml", visuals=False)
    assert path == tmp_path / "sub" / "r.xml"
    m = mujoco.MjModel.from_xml_path(str(path))
    assert m.neq == 1 and m.eq_type[0] == mujoco.mjtEq.mjEQ_WELD


# -- bad input ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"stiffness": 1.0}, r"unknown MJCF option 'stiffness'\. Available: friction, visuals"),
        ({"timestep": 0.0}, r"invalid timestep: expected a finite number > 0"),
        ({"timestep": "1"}, r"invalid timestep: expected a number"),
        ({"integrator": "rk4"}, r"invalid integrator: expected one of Euler, RK4"),
        ({"solver": "LU"}, r"invalid solver: expected one of PGS, CG, Newton"),
        ({"iterations": 0}, r"invalid iterations: expected an integer >= 1"),
        ({"solimp": (1.0, 0.9, 0.001)}, r"invalid solimp: expected 0 < dmin < 1"),
        ({"solimp": (0.9, 0.9)}, r"invalid solimp: expected 3 or 5 finite numbers"),
        ({"solref": (0.0, 1.0)}, r"invalid solref: expected \(timeconst > 0"),
        ({"visuals": 1}, r"invalid visuals: expected True or False"),
        ({"visual_group": 6}, r"invalid visual_group: expected an integer in \[0, 5\]"),
        ({"bound_mass": -1.0}, r"invalid bound_mass: expected a finite number >= 0"),
        ({"friction": (0.1, -0.2)}, r"invalid friction: .*one per actuated joint"),
        ({"friction": [(0.1, 0.2)]}, r"invalid friction: .*2 of them"),
        ({"friction": "paper"}, r"invalid friction"),
        ({"name": ""}, r"invalid name: expected a non-empty string"),
    ],
)
def test_bad_options(options, match):
    with pytest.raises(pp.InvalidInputError, match=match):
        ROBOTS["five-bar"].mjcf_text(**options)


def _five_bar_with(passive: pin.JointModel | None = None, massless: str | None = None):
    """The five-bar's open chain rebuilt, one passive joint replaced or one link massless."""
    src = ROBOTS["five-bar"]
    old = src.model
    model = pin.Model()
    for j in range(1, old.njoints):
        jm = passive if passive is not None and old.names[j] == "leg2_passive" else old.joints[j]
        k = model.addJoint(old.parents[j], jm, old.jointPlacements[j], old.names[j])
        Y = pin.Inertia.Zero() if old.names[j] == massless else old.inertias[j]
        model.appendBodyToJoint(k, Y, pin.SE3.Identity())
    for f in old.frames[1:]:
        if not model.existFrame(f.name):
            model.addFrame(pin.Frame(f.name, f.parentJoint, 0, f.placement, f.type))
    return pp.ParallelRobot(model, src.declaration, name="five-bar rebuilt")


def test_a_joint_with_no_mapping_is_refused():
    robot = _five_bar_with(passive=pin.JointModelHZ(0.0))  # helical, pitch 0: the core takes it
    match = r"'leg2_passive' is a JointModelHZ, which has no MJCF mapping"
    with pytest.raises(pp.InvalidInputError, match=match):
        robot.mjcf_text()
    unaligned = _five_bar_with(passive=pin.JointModelRevoluteUnaligned(np.array([0.0, 0.0, 1.0])))
    m = _load(unaligned.mjcf_text(visuals=False))  # an unaligned axis is a hinge with its axis
    assert m.jnt_type[2] == mujoco.mjtJoint.mjJNT_HINGE and np.allclose(m.jnt_axis[2], [0, 0, 1])
    free = _load(unaligned.mjcf_text(friction=None))
    assert _acc_error(free, unaligned, _states(unaligned, 2))[0] < ACC_REL


def test_a_massless_body_needs_bounds():
    robot = _five_bar_with(massless="leg2_passive")  # its site leg2_tip keeps it from merging
    with pytest.raises(pp.InvalidInputError, match=r"body 'leg2_distal' moves but has no mass"):
        robot.mjcf_text()
    m = _load(robot.mjcf_text(bound_mass=1e-6, bound_inertia=1e-9))
    assert m.body_mass[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "leg2_distal")] == 1e-6


def test_an_unphysical_inertia_is_refused():
    src = ROBOTS["five-bar"]
    model = src.model.copy()
    j = model.getJointId("leg1_active")
    Y = model.inertias[j]
    # izz alone matters in the plane, but MuJoCo asks for a physical body
    model.inertias[j] = pin.Inertia(Y.mass, Y.lever, np.diag([5e-4, 5e-4, 0.002]))
    robot = pp.ParallelRobot(model, src.declaration)
    with pytest.raises(pp.InvalidInputError, match=r"break the triangle inequality A \+ B >= C"):
        robot.mjcf_text()


def test_write_mjcf_refuses_a_bad_path():
    with pytest.raises(pp.InvalidInputError, match="invalid path"):
        ROBOTS["five-bar"].write_mjcf(3)


# -- the CLI --------------------------------------------------------------------------------


def test_cli_writes_a_file_mujoco_loads(tmp_path, capsys):
    out = tmp_path / "fb.xml"
    assert cli.main(["mjcf", "--robot", "five-bar", "--out", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    m = mujoco.MjModel.from_xml_path(str(out))
    assert m.nq == 4 and m.dof_damping.any()
    out = tmp_path / "r.xml"
    argv = ["mjcf", "--robot", str(URDF / "planar_3rpr.urdf")]
    argv += [
        "--loops",
        str(URDF / "planar_3rpr.yaml"),
        "--out",
        str(out),
        "--no-friction",
        "--no-visuals",
        "--timestep",
        "0.002",
    ]
    assert cli.main(argv) == 0
    m = mujoco.MjModel.from_xml_path(str(out))
    assert m.nq == 9 and not m.dof_damping.any() and m.ngeom == 0 and m.opt.timestep == 0.002
    assert cli.main(["mjcf", "--robot", "3-RRR", "--out", str(tmp_path), "--no-friction"]) == 2


@pytest.mark.parametrize("name", NAMES)
def test_the_home_keyframe_is_assembled_and_steps_closed(name):
    """``mj_resetDataKeyframe(m, d, 0)`` starts assembled: 0.2 s unforced keeps the loops shut."""
    robot = ROBOTS[name]
    m = mujoco.MjModel.from_xml_string(robot.mjcf_text(friction=None))
    assert m.nkey == 1 and mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_KEY, 0) == "home"
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    residual, _ = robot._residual_and_pose(d.qpos.copy(), robot.create_data())
    assert residual < 1e-9
    for _ in range(200):
        mujoco.mj_step(m, d)
    eq = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    assert np.isfinite(d.qpos).all() and np.abs(d.efc_pos[eq]).max() < 1e-6
    assert "<keyframe" not in robot.mjcf_text(keyframe=False)


def test_write_mjcf_refuses_a_folder(tmp_path):
    """A folder for the file: the library's error, nothing written."""
    with pytest.raises(pp.InvalidInputError, match="folder"):
        ROBOTS["3-RRR"].write_mjcf(tmp_path)


def test_cli_without_out_prints_the_mjcf(capsys):
    """No ``--out``: the MJCF on standard output (as ``planar-pm urdf``), which MuJoCo loads."""
    assert cli.main(["mjcf", "--robot", "five-bar"]) == 0
    text = capsys.readouterr().out
    assert mujoco.MjModel.from_xml_string(text).nkey == 1
