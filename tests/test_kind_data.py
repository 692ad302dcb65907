"""The data of the 3-RPR and five-bar kinds: parameters, files, kinematics, statics.

Checked against ``shared/robots.md`` and against Pinocchio loading the generated
URDFs; independent of the rest of the package's kinematics and dynamics code.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
import yaml
import yourdfpy

from planar_pm._generated import FILE_DIGITS, FILE_ZERO, generated_text_differences
from planar_pm.errors import InvalidInputError, InvalidParametersError, NonFiniteInputError
from planar_pm.robots import five_bar, rpr3

#: Loop frames must coincide to this [m].
CLOSURE_TOL = 1e-12
#: FK(IK(X)) must give X back to this [m].
FK_TOL = 1e-12
#: Numbers quoted in robots.md to 6 decimals.
QUOTED_TOL = 1e-6
#: Virtual work (numpy) and Pinocchio's gravity must agree to this [N m].
AGREE_TOL = 1e-9
#: The finite-difference derivative of the potential against its closed form [N m].
FD_TOL = 1e-8
#: Exactness of values that are plain data (masses, lengths).
DATA_TOL = 1e-12
N_RANDOM = 50

KINDS = {
    "3-RPR": (rpr3, rpr3.RPR3Params.default),
    "five-bar": (five_bar, five_bar.FiveBarParams.default),
}

# -- helpers ---------------------------------------------------------------------


def load_model(module) -> pin.Model:
    return pin.buildModelFromUrdf(str(module.URDF_PATH))


def to_q(model: pin.Model, config: dict[str, float]) -> np.ndarray:
    """A Pinocchio configuration from ``{joint name: value}``, every joint given."""
    assert sorted(config) == sorted(model.names[1:]), "joint_configuration misses joints"
    q = pin.neutral(model)
    for name, value in config.items():
        jid = model.getJointId(name)
        assert model.joints[jid].nq == 1
        q[model.joints[jid].idx_q] = value
    return q


def frame_position(model, data, name: str) -> np.ndarray:
    return data.oMf[model.getFrameId(name)].translation.copy()


def closure_residual(module, model, config) -> float:
    data = model.createData()
    pin.framesForwardKinematics(model, data, to_q(model, config))
    return max(
        float(np.abs(frame_position(model, data, a) - frame_position(model, data, b)).max())
        for a, b in module.LOOPS
    )


def rpr3_poses(params: rpr3.RPR3Params, n: int, seed: int) -> np.ndarray:
    """``n`` poses every leg reaches within its stroke, seeded."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        X = np.array([rng.uniform(0.1, 0.9), rng.uniform(0.0, 0.8), rng.uniform(-np.pi, np.pi)])
        if np.isfinite(rpr3.inverse_kinematics(params, X)).all():
            out.append(X)
    return np.array(out)


def five_bar_samples(params, n: int, seed: int, margin: float = 0.0):
    """``n`` reachable end points with random working modes, seeded.

    With ``margin`` > 0, keeps only configurations away from the serial
    (leg stretched or folded) and parallel (distal links aligned) singularities.
    """
    rng = np.random.default_rng(seed)
    A = np.array(params.base)
    out = []
    while len(out) < n:
        E = np.array([rng.uniform(-0.3, 0.55), rng.uniform(-0.45, 0.5)])
        modes = tuple(int(m) for m in rng.choice([-1, 1], size=2))
        q_a = five_bar.inverse_kinematics(params, E, modes)
        if not np.isfinite(q_a).all():
            continue
        B = A + params.l1 * np.column_stack([np.cos(q_a), np.sin(q_a)])
        sines = [abs(cross2(E - A[i], B[i] - A[i])) / np.hypot(*(E - A[i])) for i in range(2)]
        flat = abs(cross2(E - B[0], E - B[1])) / params.l2**2
        if margin and (min(sines) < margin * params.l1 or flat < margin):
            continue
        out.append((E, modes, q_a))
    return out


def cross2(u, v) -> float:
    return float(u[0] * v[1] - u[1] * v[0])


# -- files -----------------------------------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.generated_numbers
def test_checked_in_files_equal_generated(kind):
    """Number by number to one last digit (the files are the same on every CPU)."""
    module, default = KINDS[kind]
    params = default()
    for path, text in (
        (module.URDF_PATH, module.generate_urdf_text(params)),
        (module.YAML_PATH, module.loops_yaml_text(params)),
    ):
        diffs = generated_text_differences(path.read_text(), text)
        assert not diffs, f"{path.name} is stale: regenerate with make urdf: {diffs}"


@pytest.mark.parametrize("kind", KINDS)
def test_write_files_puts_the_yaml_beside_the_urdf(kind, tmp_path):
    module, default = KINDS[kind]
    params = default()
    urdf_path, yaml_path = module.write_files(params, tmp_path / "sub" / "robot.urdf")
    assert yaml_path == tmp_path / "sub" / "robot.yaml"
    assert urdf_path.read_text() == module.generate_urdf_text(params)
    assert yaml_path.read_text() == module.loops_yaml_text(params)
    assert sorted(p.name for p in (tmp_path / "sub").iterdir()) == ["robot.urdf", "robot.yaml"]


def _written(value):
    """``value`` as a generated file holds it: FILE_DIGITS digits, a zero's noise 0."""
    return pytest.approx(value, rel=10.0 ** (1 - FILE_DIGITS), abs=FILE_ZERO)


@pytest.mark.generated_numbers
def test_rpr3_yaml_contents():
    text = rpr3.YAML_PATH.read_text()
    assert text.startswith("# ")
    assert yaml.safe_load(text) == {
        "closed_loop": [
            ["leg1_tip", "platform_c1"],
            ["leg2_tip", "platform_c2"],
            ["leg3_tip", "platform_c3"],
        ],
        "type": ["3d", "3d", "3d"],
        "name_mot": ["leg1_slider", "leg2_slider", "leg3_slider"],
        "joint_name": [],
        "joint_type": [],
        "planar_pm": {
            "kind": "3-RPR",
            "task_frame": "platform",
            "task_coordinates": ["x", "y", "phi"],
            "home": _written([0.5, math.sqrt(3.0) / 6.0, math.pi / 2.0]),
            "home_configuration": _written(
                rpr3.joint_configuration(rpr3.RPR3Params.default(), rpr3.HOME)
            ),
        },
    }
    assert list(yaml.safe_load(text)) == [
        "closed_loop",
        "type",
        "name_mot",
        "joint_name",
        "joint_type",
        "planar_pm",
    ]


@pytest.mark.generated_numbers
def test_five_bar_yaml_contents():
    text = five_bar.YAML_PATH.read_text()
    assert text.startswith("# ")
    data = yaml.safe_load(text)
    written = data["planar_pm"].pop("home_configuration")
    computed = five_bar.joint_configuration(five_bar.FiveBarParams.default(), five_bar.HOME)
    assert written.keys() == computed.keys()
    for name, value in computed.items():  # FILE_DIGITS significant digits, one last digit
        assert written[name] == pytest.approx(value, rel=10.0 ** (1 - FILE_DIGITS)), name
    assert data == {
        "closed_loop": [["leg1_tip", "leg2_tip"]],
        "type": ["3d"],
        "name_mot": ["leg1_active", "leg2_active"],
        "joint_name": [],
        "joint_type": [],
        "planar_pm": {
            "kind": "five-bar",
            "task_frame": "leg1_tip",
            "task_coordinates": ["x", "y"],
            "home": [0.125, 0.3],
            "gravity": [0.0, -9.81, 0.0],
        },
    }


@pytest.mark.parametrize("kind", ["3-RPR", "five-bar"])
def test_kind_files_loaded_by_path_start_in_the_kinds_mode(kind):
    """The generic robot of a kind's files: its Newton methods start at the
    file's home configuration and reach the kind's own branch (from zero the
    3-RPR's inverse kinematics found legs of negative length)."""
    import planar_pm as pp

    own = pp.load_robot(kind)
    generic = pp.load_robot({"3-RPR": rpr3, "five-bar": five_bar}[kind].URDF_PATH)
    assert type(generic) is pp.ParallelRobot
    # the file's home configuration is written to FILE_DIGITS significant digits
    np.testing.assert_allclose(
        generic.home_configuration, own.home_configuration, atol=10.0 ** (1 - FILE_DIGITS)
    )
    for dX in ([0.0, 0.0, 0.0], [0.02, -0.01, 0.05]):
        X = own.home_pose + np.array(dX[: own.task_dim])
        np.testing.assert_allclose(
            generic.inverse_kinematics(X), own.inverse_kinematics(X), atol=1e-12
        )


def test_yaml_floats_read_back_as_written():
    """FILE_DIGITS significant digits, floats (YAML 1.1 reads 1e-05 as a string), a zero's
    noise 0."""
    params = rpr3.RPR3Params.default().replace(home=(1e-5, -2.5e-17, 1e20 / 3.0))
    assert yaml.safe_load(rpr3.loops_yaml_text(params))["planar_pm"]["home"] == [
        1e-5,
        0.0,
        float(f"{1e20 / 3.0:.{FILE_DIGITS}g}"),
    ]


def test_constants():
    assert rpr3.ACTIVE_JOINTS == ("leg1_slider", "leg2_slider", "leg3_slider")
    assert rpr3.TASK_FRAME == "platform" and rpr3.TASK_COORDINATES == ("x", "y", "phi")
    assert rpr3.HOME == (0.5, math.sqrt(3) / 6, math.pi / 2)
    assert five_bar.ACTIVE_JOINTS == ("leg1_active", "leg2_active")
    assert five_bar.TASK_FRAME == "leg1_tip" and five_bar.TASK_COORDINATES == ("x", "y")
    assert five_bar.HOME == (0.125, 0.30)


# -- the URDFs in Pinocchio --------------------------------------------------------

RPR3_JOINTS = {
    **{f"leg{i}_base": "JointModelRZ" for i in (1, 2, 3)},
    **{f"leg{i}_slider": "JointModelPX" for i in (1, 2, 3)},
    "platform_x": "JointModelPX",
    "platform_y": "JointModelPY",
    "platform_phi": "JointModelRZ",
}
FIVE_BAR_JOINTS = {
    **{f"leg{i}_active": "JointModelRZ" for i in (1, 2)},
    **{f"leg{i}_passive": "JointModelRZ" for i in (1, 2)},
}
#: Total masses from robots.md [kg]: 3 x (2.0 + 1.0) + 3.84; 2 x (0.40 + 0.30).
TOTAL_MASS = {"3-RPR": 12.84, "five-bar": 1.4}


@pytest.mark.parametrize(
    ("kind", "n", "joints"), [("3-RPR", 9, RPR3_JOINTS), ("five-bar", 4, FIVE_BAR_JOINTS)]
)
def test_pinocchio_loads_the_urdf(kind, n, joints):
    module, default = KINDS[kind]
    model = load_model(module)
    assert (model.nq, model.nv) == (n, n)
    assert {name: model.joints[model.getJointId(name)].shortname() for name in joints} == joints
    assert sorted(model.names[1:]) == sorted(module.JOINT_NAMES)
    assert sum(Y.mass for Y in model.inertias) == pytest.approx(TOTAL_MASS[kind], abs=DATA_TOL)
    assert default().total_mass == pytest.approx(TOTAL_MASS[kind], abs=DATA_TOL)
    for frame in [f for loop in module.LOOPS for f in loop] + [module.TASK_FRAME]:
        assert model.existFrame(frame), frame


@pytest.mark.parametrize("kind", KINDS)
def test_joint_origins_lie_in_the_plane_and_do_not_tilt(kind):
    module, _ = KINDS[kind]
    robot = yourdfpy.URDF.load(
        str(module.URDF_PATH), build_scene_graph=False, load_meshes=False
    ).robot
    for joint in robot.joints:
        assert joint.type in ("revolute", "prismatic", "fixed"), joint.name
        T = np.eye(4) if joint.origin is None else joint.origin
        assert abs(T[2, 3]) < DATA_TOL, joint.name
        np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=DATA_TOL, rtol=0, err_msg=joint.name)
        if joint.type == "revolute":
            np.testing.assert_array_equal(joint.axis, [0.0, 0.0, 1.0])
            assert (joint.limit.lower, joint.limit.upper) == _written((-4 * math.pi, 4 * math.pi))


def test_rpr3_stroke_limits_in_the_urdf():
    robot = yourdfpy.URDF.load(
        str(rpr3.URDF_PATH), build_scene_graph=False, load_meshes=False
    ).robot
    joints = {j.name: j for j in robot.joints}
    for name in rpr3.ACTIVE_JOINTS:
        assert joints[name].parent == name.replace("slider", "cylinder")
        assert (joints[name].limit.lower, joints[name].limit.upper) == (0.2, 1.0)
        np.testing.assert_array_equal(joints[name].axis, [1.0, 0.0, 0.0])


# -- loop closure --------------------------------------------------------------------


def test_rpr3_loops_close():
    params, model = rpr3.RPR3Params.default(), load_model(rpr3)
    worst = closure_residual(rpr3, model, rpr3.joint_configuration(params, rpr3.HOME))
    for X in rpr3_poses(params, N_RANDOM, seed=31):
        worst = max(worst, closure_residual(rpr3, model, rpr3.joint_configuration(params, X)))
    assert worst < CLOSURE_TOL


def test_five_bar_loop_closes():
    params, model = five_bar.FiveBarParams.default(), load_model(five_bar)
    worst = closure_residual(five_bar, model, five_bar.joint_configuration(params, five_bar.HOME))
    for E, modes, _ in five_bar_samples(params, N_RANDOM, seed=32):
        config = five_bar.joint_configuration(params, E, modes)
        worst = max(worst, closure_residual(five_bar, model, config))
        data = model.createData()
        pin.framesForwardKinematics(model, data, to_q(model, config))
        np.testing.assert_allclose(
            frame_position(model, data, five_bar.TASK_FRAME), [*E, 0.0], atol=CLOSURE_TOL, rtol=0
        )
    assert worst < CLOSURE_TOL


# -- 3-RPR -----------------------------------------------------------------------------


def test_rpr3_default_is_robots_md():
    p = rpr3.RPR3Params.default()
    assert p.base == ((0.0, 0.0), (1.0, 0.0), (0.5, math.sqrt(3) / 2))
    assert p.psi == (7 * math.pi / 6, 11 * math.pi / 6, math.pi / 2)
    assert (p.l3, p.mp, p.Ip) == (0.2, 3.84, 0.065)
    assert (p.cylinder_mass, p.cylinder_com, p.cylinder_inertia) == (2.0, 0.15, 0.02)
    assert (p.piston_mass, p.piston_com, p.piston_inertia) == (1.0, 0.25, 0.01)
    assert (p.stroke_min, p.stroke_max) == (0.2, 1.0)
    assert p.home == rpr3.HOME
    centroid = np.mean(p.base, axis=0)
    np.testing.assert_allclose(p.home[:2], centroid, atol=DATA_TOL, rtol=0)


def test_rpr3_rho_at_home():
    rho = rpr3.inverse_kinematics(rpr3.RPR3Params.default(), rpr3.HOME)
    np.testing.assert_allclose(rho, [0.611010] * 3, atol=QUOTED_TOL, rtol=0)


def test_rpr3_bodies_sit_where_robots_md_says():
    """Cylinder COM 0.15 m from A_i, piston COM 0.25 m behind C_i, on the leg axis."""
    params, model = rpr3.RPR3Params.default(), load_model(rpr3)
    data = model.createData()
    A = np.array(params.base)
    for X in [np.array(rpr3.HOME), *rpr3_poses(params, 10, seed=33)]:
        pin.forwardKinematics(model, data, to_q(model, rpr3.joint_configuration(params, X)))
        C = rpr3.attachment_points(params, X)
        for i in range(3):
            axis = (C[i] - A[i]) / np.linalg.norm(C[i] - A[i])
            for joint, want, mass, izz in (
                (f"leg{i + 1}_base", A[i] + 0.15 * axis, 2.0, 0.02),
                (f"leg{i + 1}_slider", C[i] - 0.25 * axis, 1.0, 0.01),
            ):
                jid = model.getJointId(joint)
                com = data.oMi[jid].act(model.inertias[jid].lever)
                np.testing.assert_allclose(com, [*want, 0.0], atol=DATA_TOL, rtol=0, err_msg=joint)
                assert model.inertias[jid].mass == mass
                assert model.inertias[jid].inertia[2, 2] == pytest.approx(izz, abs=DATA_TOL)
        jid = model.getJointId("platform_phi")
        np.testing.assert_allclose(model.inertias[jid].lever, 0.0, atol=DATA_TOL, rtol=0)
        assert (model.inertias[jid].mass, model.inertias[jid].inertia[2, 2]) == pytest.approx(
            (3.84, 0.065), abs=DATA_TOL
        )


def test_rpr3_ik_is_the_leg_length_and_direction():
    params = rpr3.RPR3Params.default()
    X = rpr3_poses(params, 20, seed=34)
    rho = rpr3.inverse_kinematics_batch(params, X)
    alpha = rpr3.passive_coordinates_batch(params, X)
    A = np.array(params.base)
    for k in range(len(X)):
        for i in range(3):
            a = X[k, 2] + params.psi[i]
            C = X[k, :2] + 0.2 * np.array([np.cos(a), np.sin(a)])
            assert rho[k, i] == pytest.approx(np.linalg.norm(C - A[i]), abs=DATA_TOL)
            np.testing.assert_allclose(
                A[i] + rho[k, i] * np.array([np.cos(alpha[k, i]), np.sin(alpha[k, i])]),
                C,
                atol=DATA_TOL,
                rtol=0,
            )
        np.testing.assert_array_equal(rho[k], rpr3.inverse_kinematics(params, X[k]))


def test_rpr3_ik_of_unreachable_poses_is_nan():
    params = rpr3.RPR3Params.default()
    far = rpr3.inverse_kinematics(params, [3.0, 3.0, 0.3])  # every leg longer than 1 m
    assert np.isnan(far).all()
    # C_1 on A_1 (rho_1 = 0 < 0.2): leg 1 only.
    phi = 0.4
    P = -0.2 * np.array([np.cos(phi + params.psi[0]), np.sin(phi + params.psi[0])])
    rho = rpr3.inverse_kinematics(params, [*P, phi])
    assert np.isnan(rho[0]) and np.isfinite(rho[1:]).all()
    config = rpr3.joint_configuration(params, [*P, phi])
    assert math.isnan(config["leg1_slider"]) and math.isnan(config["leg1_base"])
    batch = rpr3.inverse_kinematics_batch(params, [[3.0, 3.0, 0.3], rpr3.HOME])
    assert np.isnan(batch[0]).all() and np.isfinite(batch[1]).all()


def test_rpr3_plane_is_horizontal():
    """Pinocchio's default gravity (-z) does no work on the 3-RPR."""
    params, model = rpr3.RPR3Params.default(), load_model(rpr3)
    data = model.createData()
    for X in rpr3_poses(params, 5, seed=35):
        q = to_q(model, rpr3.joint_configuration(params, X))
        np.testing.assert_allclose(
            pin.computeGeneralizedGravity(model, data, q), 0.0, atol=DATA_TOL, rtol=0
        )


def test_rpr3_modes_single_branch():
    params = rpr3.RPR3Params.default()
    np.testing.assert_array_equal(
        rpr3.inverse_kinematics(params, rpr3.HOME, (1, 1, 1)),
        rpr3.inverse_kinematics(params, rpr3.HOME),
    )
    with pytest.raises(InvalidInputError, match="single branch"):
        rpr3.inverse_kinematics(params, rpr3.HOME, (1, -1, 1))


# -- five-bar ----------------------------------------------------------------------------


def test_five_bar_default_is_robots_md():
    p = five_bar.FiveBarParams.default()
    assert p.base == ((0.0, 0.0), (0.25, 0.0))
    assert (p.l1, p.lc1, p.m1, p.I1) == (0.20, 0.10, 0.40, 0.002)
    assert (p.l2, p.lc2, p.m2, p.I2) == (0.30, 0.15, 0.30, 0.003)
    assert p.gravity == (0.0, -9.81, 0.0)
    assert p.home == (0.125, 0.30)


def test_five_bar_home_is_elbows_out_and_assembled_above():
    params = five_bar.FiveBarParams.default()
    E = np.array(five_bar.HOME)
    q_a = five_bar.inverse_kinematics(params, E)
    A = np.array(params.base)
    B = A + 0.20 * np.column_stack([np.cos(q_a), np.sin(q_a)])
    np.testing.assert_allclose(np.linalg.norm(E - B, axis=1), [0.30, 0.30], atol=DATA_TOL, rtol=0)
    assert cross2(E - A[0], B[0] - A[0]) > 0.0  # B1 left of A1 -> E
    assert cross2(E - A[1], B[1] - A[1]) < 0.0  # B2 right of A2 -> E
    assert cross2(E - B[0], E - B[1]) > 0.0  # E above B1 B2
    np.testing.assert_array_equal(five_bar.working_modes(params, E, q_a), [1, 1])
    assert five_bar.assembly_mode(params, E, q_a) == 1
    np.testing.assert_allclose(five_bar.forward_kinematics(params, q_a, +1), E, atol=FK_TOL, rtol=0)


def test_five_bar_modes_mean_what_they_say():
    params = five_bar.FiveBarParams.default()
    for E, modes, q_a in five_bar_samples(params, N_RANDOM, seed=36, margin=0.05):
        np.testing.assert_array_equal(five_bar.working_modes(params, E, q_a), modes)


def test_five_bar_fk_inverts_ik_in_both_assembly_modes():
    params = five_bar.FiveBarParams.default()
    seen, worst = set(), 0.0
    samples = five_bar_samples(params, 2 * N_RANDOM, seed=37, margin=0.05)
    for E, _, q_a in samples:
        assembly = five_bar.assembly_mode(params, E, q_a)
        seen.add(assembly)
        worst = max(worst, np.abs(five_bar.forward_kinematics(params, q_a, assembly) - E).max())
        other = five_bar.forward_kinematics(params, q_a, -assembly)
        assert np.linalg.norm(other - E) > 1e-3  # the mirror is a different point
        assert five_bar.assembly_mode(params, other, q_a) == -assembly
    assert seen == {1, -1}
    assert worst < FK_TOL
    Es = np.array([E for E, _, _ in samples])
    q_as = np.array([q for _, _, q in samples])
    up = five_bar.forward_kinematics_batch(params, q_as, +1)
    down = five_bar.forward_kinematics_batch(params, q_as, -1)
    best = np.minimum(np.abs(up - Es).max(axis=1), np.abs(down - Es).max(axis=1))
    assert best.max() < FK_TOL


def test_five_bar_fk_without_assembly_is_nan():
    params = five_bar.FiveBarParams.default()
    # Elbows 0.2 + 0.25 + 0.2 = 0.65 m apart > 2 x 0.30 m.
    assert np.isnan(five_bar.forward_kinematics(params, [np.pi, 0.0])).all()
    assert np.isnan(five_bar.inverse_kinematics(params, [0.125, 0.6])).all()  # > 0.5 m away
    q = five_bar.inverse_kinematics(params, [-0.45, 0.1])  # leg 1 reaches, leg 2 not
    assert np.isfinite(q[0]) and np.isnan(q[1])


# Independent statics of the five-bar: robots.md's numbers, numpy only.
_A = np.array([[0.0, 0.0], [0.25, 0.0]])
_L1, _L2, _LC1, _LC2, _M1, _M2 = 0.20, 0.30, 0.10, 0.15, 0.40, 0.30
_G = np.array([0.0, -9.81])


def _end_point(theta: np.ndarray) -> np.ndarray:
    """E from the actuated angles, E above B1 B2 (law of cosines at B1)."""
    B = _A + _L1 * np.column_stack([np.cos(theta), np.sin(theta)])
    u = B[1] - B[0]
    d = math.hypot(*u)
    angle = math.atan2(u[1], u[0]) + math.acos(d / (2.0 * _L2))
    return B[0] + _L2 * np.array([math.cos(angle), math.sin(angle)])


def _potential(theta: np.ndarray) -> float:
    """Gravity potential [J] of the four links: V = -sum m g . r_com."""
    E = _end_point(theta)
    V = 0.0
    for i in range(2):
        e = np.array([math.cos(theta[i]), math.sin(theta[i])])
        B = _A[i] + _L1 * e
        V -= _M1 * _G @ (_A[i] + _LC1 * e)
        V -= _M2 * _G @ (B + _LC2 * (E - B) / _L2)
    return V


def _holding_torque_finite_differences(theta: np.ndarray, h: float = 1e-5) -> np.ndarray:
    """tau_a = dV/dq_a by a fourth-order central finite difference."""
    tau = np.zeros(2)
    for k in range(2):
        dk = np.zeros(2)
        dk[k] = h
        tau[k] = (
            -_potential(theta + 2 * dk)
            + 8 * _potential(theta + dk)
            - 8 * _potential(theta - dk)
            + _potential(theta - 2 * dk)
        ) / (12.0 * h)
    return tau


def _holding_torque_virtual_work(theta: np.ndarray) -> np.ndarray:
    """tau_a = dV/dq_a in closed form: E follows theta through |E - B_i| = l2.

    ``dV/dtheta_k = (dV/dtheta_k at fixed E) + (dV/dE) . dE/dtheta_k``, with
    ``(E - B_i) . (dE - dB_i) = 0`` giving ``dE/dtheta``.
    """
    E = _end_point(theta)
    de = np.column_stack([-np.sin(theta), np.cos(theta)])  # d e_i / d theta_i
    B = _A + _L1 * np.column_stack([np.cos(theta), np.sin(theta)])
    D = E - B  # rows (E - B_i)
    dE = np.linalg.solve(D, np.diag(np.einsum("ij,ij->i", D, _L1 * de)))  # columns dE/dtheta_k
    explicit = np.array([-(_M1 * _LC1 + _M2 * (1 - _LC2 / _L2) * _L1) * _G @ de[k] for k in (0, 1)])
    dV_dE = -2.0 * _M2 * (_LC2 / _L2) * _G
    return explicit + dV_dE @ dE


def _holding_torque_pinocchio(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """tau_a = W^T g_o, W the velocity map of the closed loop (x, y rows)."""
    data = model.createData()
    model.gravity = pin.Motion(np.array([0.0, -9.81, 0.0]), np.zeros(3))
    g = pin.computeGeneralizedGravity(model, data, q)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    a, b = five_bar.LOOPS[0]
    J = [
        pin.getFrameJacobian(model, data, model.getFrameId(f), pin.LOCAL_WORLD_ALIGNED)[:2]
        for f in (a, b)
    ]
    G = J[0] - J[1]
    idx_a = [model.joints[model.getJointId(n)].idx_v for n in five_bar.ACTIVE_JOINTS]
    idx_u = [model.joints[model.getJointId(n)].idx_v for n in five_bar.PASSIVE_JOINTS]
    W = np.zeros((model.nv, 2))
    W[idx_a] = np.eye(2)
    W[idx_u] = -np.linalg.solve(G[:, idx_u], G[:, idx_a])
    np.testing.assert_allclose(G @ W, 0.0, atol=1e-12, rtol=0)
    return W.T @ g


def test_five_bar_holding_torque_at_home():
    params, model = five_bar.FiveBarParams.default(), load_model(five_bar)
    theta = five_bar.inverse_kinematics(params, five_bar.HOME)
    np.testing.assert_allclose(_end_point(theta), five_bar.HOME, atol=FK_TOL, rtol=0)
    tau_vw = _holding_torque_virtual_work(theta)
    np.testing.assert_allclose(tau_vw, [-1.030606, 1.030606], atol=QUOTED_TOL, rtol=0)
    np.testing.assert_allclose(
        _holding_torque_finite_differences(theta), tau_vw, atol=FD_TOL, rtol=0
    )
    q = to_q(model, five_bar.joint_configuration(params, five_bar.HOME))
    tau_pin = _holding_torque_pinocchio(model, q)
    np.testing.assert_allclose(tau_pin, tau_vw, atol=AGREE_TOL, rtol=0)


def test_five_bar_holding_torque_agrees_at_random_poses():
    params, model = five_bar.FiveBarParams.default(), load_model(five_bar)
    tested = 0
    for E, modes, q_a in five_bar_samples(params, 40, seed=38, margin=0.1):
        if five_bar.assembly_mode(params, E, q_a) != 1:
            continue  # _end_point assembles E left of B1 -> B2
        q = to_q(model, five_bar.joint_configuration(params, E, modes))
        tau = _holding_torque_virtual_work(q_a)
        np.testing.assert_allclose(_holding_torque_pinocchio(model, q), tau, atol=AGREE_TOL, rtol=0)
        np.testing.assert_allclose(
            _holding_torque_finite_differences(q_a), tau, atol=FD_TOL, rtol=0
        )
        tested += 1
    assert tested >= 10


def test_five_bar_default_gravity_does_no_work():
    """Without the YAML's gravity, Pinocchio's default (-z) does nothing in the plane."""
    params, model = five_bar.FiveBarParams.default(), load_model(five_bar)
    q = to_q(model, five_bar.joint_configuration(params, five_bar.HOME))
    np.testing.assert_allclose(
        pin.computeGeneralizedGravity(model, model.createData(), q), 0.0, atol=DATA_TOL, rtol=0
    )


def test_five_bar_batch_equals_single():
    params = five_bar.FiveBarParams.default()
    samples = five_bar_samples(params, 10, seed=39)
    for E, modes, q_a in samples:
        np.testing.assert_array_equal(
            five_bar.inverse_kinematics_batch(params, E[None], modes)[0], q_a
        )
        np.testing.assert_array_equal(
            five_bar.passive_coordinates_batch(params, E[None], modes)[0],
            five_bar.passive_coordinates(params, E, modes),
        )


# -- validation -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("base", ((0.0, 0.0), (1.0, 0.0))),
        ("base", ((0.0, 0.0), (1.0, 0.0), (0.5, math.nan))),
        ("psi", (0.0, 1.0)),
        ("l3", 0.0),
        ("mp", -3.84),
        ("Ip", math.inf),
        ("cylinder_mass", 0.0),
        ("cylinder_com", -0.1),
        ("cylinder_inertia", math.nan),
        ("piston_mass", -1.0),
        ("piston_com", math.nan),
        ("piston_inertia", 0.0),
        ("stroke_min", 0.0),
        ("stroke_max", 0.1),
        ("home", (0.5, 0.3)),
        ("mp", "heavy"),
    ],
)
def test_rpr3_params_validation_names_the_field(field, value):
    with pytest.raises(InvalidParametersError, match=f"'{field}'") as info:
        rpr3.RPR3Params.default().replace(**{field: value})
    assert info.value.field == field


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("base", ((0.0, 0.0),)),
        ("base", ((0.0, 0.0), (0.0, 0.0))),
        ("l1", 0.0),
        ("l2", -0.3),
        ("lc1", 0.25),
        ("lc2", -0.01),
        ("m1", math.nan),
        ("m2", 0.0),
        ("I1", -0.002),
        ("I2", math.inf),
        ("gravity", (0.0, -9.81)),
        ("gravity", (0.0, math.nan, 0.0)),
        ("home", (0.1, 0.2, 0.3)),
    ],
)
def test_five_bar_params_validation_names_the_field(field, value):
    with pytest.raises(InvalidParametersError, match=f"'{field}'") as info:
        five_bar.FiveBarParams.default().replace(**{field: value})
    assert info.value.field == field


@pytest.mark.parametrize("module", [rpr3, five_bar])
def test_replace_unknown_field(module):
    default = KINDS["3-RPR" if module is rpr3 else "five-bar"][1]
    with pytest.raises(InvalidParametersError, match="Available"):
        default().replace(mass=1.0)


def test_input_validation():
    rp, fp = rpr3.RPR3Params.default(), five_bar.FiveBarParams.default()
    with pytest.raises(InvalidInputError, match=r"expected shape \(3,\)"):
        rpr3.inverse_kinematics(rp, [0.5, 0.3])
    with pytest.raises(NonFiniteInputError, match="non-finite"):
        rpr3.joint_configuration(rp, [0.5, math.nan, 0.0])
    with pytest.raises(InvalidInputError, match=r"expected shape \(N, 3\)"):
        rpr3.inverse_kinematics_batch(rp, [0.5, 0.3, 0.0])
    with pytest.raises(InvalidInputError, match=r"expected shape \(2,\)"):
        five_bar.forward_kinematics(fp, [0.1, 0.2, 0.3])
    with pytest.raises(InvalidInputError, match="assembly"):
        five_bar.forward_kinematics(fp, [2.3, 0.8], assembly=0)
    with pytest.raises(InvalidInputError, match="modes"):
        five_bar.inverse_kinematics(fp, five_bar.HOME, modes=(1, 0))
    with pytest.raises(NonFiniteInputError, match="non-finite"):
        five_bar.inverse_kinematics_batch(fp, [[0.1, math.inf]])
