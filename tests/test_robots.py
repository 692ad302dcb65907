"""Every shipped robot kind on the generic core: dynamics, energy, kinematics, loader.

The same checks for the 3-RRR, the 3-RPR and the five-bar (gravity on), with
named tolerances; the five-bar's gravity is the one of ``shared/robots.md``.
"""

from __future__ import annotations

import numpy as np
import pytest

import planar_pm as pp
from planar_pm.core import LoopDeclaration, ParallelRobot
from planar_pm.robots import load_robot

KINDS = ["3-RRR", "3-RPR", "five-bar"]
REL_CONSTRAINED = 1e-10  # projection vs pin.constraintDynamics, relative
FK_IK_TOL = 1e-12  # FK(IK(X)) = X [m, rad]
FD_TOL = 1e-6  # central differences, relative to the largest entry
SKEW_TOL = 1e-6  # Mdot_a - 2 C_a skew, by central differences
ENERGY_REL = 1e-9  # free motion, relative drift of T + V


@pytest.fixture(scope="module", params=KINDS)
def robot(request) -> ParallelRobot:
    return load_robot(request.param)


def random_poses(robot: ParallelRobot, n: int, seed: int, spread: float = 0.06) -> np.ndarray:
    """``n`` task poses around the kind's demo start, reachable and clear of singularities."""
    rng = np.random.default_rng(seed)
    X0 = np.array(robot.defaults.start)
    out = []
    while len(out) < n:
        X = X0 + rng.uniform(-spread, spread, robot.task_dim)
        if robot.in_workspace(X):
            out.append(X)
    return np.array(out)


def rel(a, b) -> float:
    a, b = np.asarray(a), np.asarray(b)
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-12))


def test_load_robot_names_and_api():
    for name in KINDS:
        r = pp.load_robot(name)
        assert r.kind == name and r.n_active == len(r.active_joints)
        assert r.model.nq == r.nq
    assert pp.load_robot("five-bar").n_active == 2
    with pytest.raises(pp.InvalidInputError, match="unknown robot kind. Available: 3-RRR, 3-RPR"):
        pp.load_robot("4-RRR")


def test_projection_matches_constraint_dynamics(robot):
    """qdd_a from the W-projection and from Pinocchio's KKT solve, 100 states, gravity on."""
    cd = pp.ConstrainedDynamics(robot)
    rng = np.random.default_rng(7)
    worst = 0.0
    for X in random_poses(robot, 100, seed=11):
        q = robot.pose_configuration(X)
        qd_a = rng.normal(0.0, 0.5, robot.n_active)
        tau = rng.normal(0.0, 2.0, robot.n_active)
        st = robot.state_at(q, qd_a)
        qdd_a = st.forward_dynamics(tau)
        ref = cd(q, st.v, robot.actuated_vector(tau))
        worst = max(worst, rel(qdd_a, ref[robot.active_index]))
        assert rel(st.inverse_dynamics(qdd_a), tau) <= REL_CONSTRAINED
        assert rel(st.dynamics().torque(qdd_a), tau) <= REL_CONSTRAINED
        # the dependent accelerations too: qdd = W qdd_a + Wdot qd_a
        assert rel(st.W @ qdd_a + st.Wdot @ qd_a, ref) <= REL_CONSTRAINED
    assert worst <= REL_CONSTRAINED, f"{robot.kind}: worst relative error {worst:.2e}"


def test_fk_of_ik_and_assembly_mode_of_the_guess(robot):
    worst = 0.0
    rng = np.random.default_rng(3)
    for X in random_poses(robot, 40, seed=5):
        q = robot.pose_configuration(X)
        q_a = q[robot.active_index]
        start = q + rng.normal(0.0, 0.02, robot.nq)
        worst = max(worst, np.abs(robot.forward_kinematics(q_a, q_guess=start) - X).max())
        worst = max(worst, np.abs(robot.forward_kinematics(q_a, guess=X + 0.01) - X).max())
        # and Newton's inverse kinematics from a nearby configuration
        q2 = robot.pose_configuration(X, q_guess=start)
        assert np.abs(q2 - q).max() <= 1e-10
    assert worst <= FK_IK_TOL, f"{robot.kind}: FK(IK(X)) off by {worst:.2e}"


def test_W_task_map_and_Wdot_against_central_differences(robot):
    h = 1e-6
    rng = np.random.default_rng(9)
    for X in random_poses(robot, 5, seed=13):
        q = robot.pose_configuration(X)
        q_a = q[robot.active_index]
        qd_a = rng.normal(0.0, 1.0, robot.n_active)
        st = robot.state_at(q, qd_a)

        def conf(qa):
            return robot.full_configuration(qa, q_guess=q)

        def W_at(qa):
            return robot.state_at(conf(qa)).W

        fd_W = np.column_stack(
            [(conf(q_a + h * e) - conf(q_a - h * e)) / (2 * h) for e in np.eye(robot.n_active)]
        )
        assert rel(st.W, fd_W) <= FD_TOL
        fd_task = np.column_stack(
            [
                (robot.task_pose(conf(q_a + h * e)) - robot.task_pose(conf(q_a - h * e))) / (2 * h)
                for e in np.eye(robot.n_active)
            ]
        )
        assert rel(robot.actuated_task_jacobian(q), fd_task) <= FD_TOL
        fd_Wdot = (W_at(q_a + h * qd_a) - W_at(q_a - h * qd_a)) / (2 * h)
        assert rel(st.Wdot, fd_Wdot) <= FD_TOL


def test_Mdot_minus_2C_is_skew(robot):
    h = 1e-6
    rng = np.random.default_rng(21)
    for X in random_poses(robot, 5, seed=17):
        q = robot.pose_configuration(X)
        q_a = q[robot.active_index]
        qd_a = rng.normal(0.0, 1.0, robot.n_active)
        st = robot.state_at(q, qd_a)

        def M_at(qa):
            return robot.state(qa, q_guess=q).M

        Mdot = (M_at(q_a + h * qd_a) - M_at(q_a - h * qd_a)) / (2 * h)
        S = Mdot - 2.0 * st.C
        assert np.abs(S + S.T).max() <= SKEW_TOL * max(1.0, np.abs(Mdot).max())
        assert np.allclose(st.M, st.M.T, atol=1e-14)
        assert np.linalg.eigvalsh(st.M).min() > 0


def test_gravity_of_the_five_bar_and_none_for_the_horizontal_kinds():
    fb = load_robot("five-bar")
    st = fb.state(fb.inverse_kinematics(fb.home_pose), [0.0, 0.0], fb.home_pose)
    np.testing.assert_allclose(st.g, [-1.030606, 1.030606], atol=1e-6)
    # at rest the holding torque is the inverse dynamics at zero acceleration
    np.testing.assert_allclose(st.inverse_dynamics(np.zeros(2)), st.g, rtol=1e-12)
    for name in ("3-RRR", "3-RPR"):
        r = load_robot(name)
        X = r.defaults.start
        assert np.abs(r.state(r.inverse_kinematics(X), None, X).g).max() == 0.0


def _energy_run(
    robot: ParallelRobot, X0, qd_a0, duration: float, project_tol: float = 1e-11
) -> float:
    """Largest ``|E(t) - E(0)|`` over the largest kinetic energy of the run (1 ms RK4)."""
    plant = pp.Plant(robot, project_tol=project_tol)
    q0 = robot.pose_configuration(X0)
    plant.reset(q0=q0, qd_a0=qd_a0)
    E0 = plant.kinetic_energy() + plant.potential_energy()
    worst, T_max = 0.0, plant.kinetic_energy()
    zero = np.zeros(robot.n_active)
    for _ in range(int(round(duration / 1e-3))):
        plant.step(zero, 1e-3)
        T = plant.kinetic_energy()
        T_max = max(T_max, T)
        worst = max(worst, abs(T + plant.potential_energy() - E0))
    assert plant.projections == 0
    return worst / T_max


@pytest.mark.parametrize("name", ["3-RRR", "3-RPR"])
def test_energy_is_conserved_in_free_motion_horizontal(name):
    """2 s of free motion from the demo start with a small velocity (1 ms RK4)."""
    r = load_robot(name)
    drift = _energy_run(r, r.defaults.start, 0.05 * np.ones(r.n_active), 2.0)
    assert drift <= ENERGY_REL, f"{name}: relative energy drift {drift:.2e}"


def test_energy_is_conserved_in_free_fall_of_the_five_bar():
    """Released at rest from home it falls into a parallel singularity after about
    0.16 s: 0.12 s of free fall (kinetic energy 0.51 J at the end), kinetic +
    potential energy conserved. The fall is fast: the closure residual reaches
    2.5e-11 m, so the default projection (past 1e-11 m) would act three times
    and cost 1e-9 of energy; Baumgarte alone is used here."""
    r = load_robot("five-bar")
    drift = _energy_run(r, r.home_pose, np.zeros(2), 0.12, project_tol=np.inf)
    assert drift <= ENERGY_REL, f"five-bar: relative energy drift {drift:.2e}"


@pytest.mark.parametrize("name", KINDS)
def test_three_controllers_track_the_demo_path_with_friction(name):
    r = load_robot(name)
    d = r.defaults
    for ctl in (pp.CTC(r), pp.SCTC(r), pp.ASCTC(r)):
        plant = pp.Plant(load_robot(name), friction=pp.Friction(*d.friction))
        res = pp.simulate(plant, ctl, d.demo, 1.5, X0=d.start)
        assert res.status == "completed" and res.q_a.shape == (1501, r.n_active)
        assert res.X.shape == (1501, r.task_dim)
        late = res.t >= 1.0
        motion = np.ptp(res.q_ref, axis=0)  # range of the reference [rad or m]
        e_late = np.sqrt((res.e[late] ** 2).mean(axis=0))
        assert (e_late < 0.15 * motion).all(), f"{name} {ctl.name}: {e_late} vs {motion}"
        xy_late = np.sqrt((res.X_error[late, :2] ** 2).mean(axis=0))
        assert (xy_late < 0.2 * d.demo.radius).all(), f"{name} {ctl.name}: {xy_late}"
        assert res.robot().kind == name


# -- the loader's errors ---------------------------------------------------------------


def _five_bar_files(tmp_path, yaml_text: str):
    from planar_pm.robots import five_bar

    urdf = tmp_path / "fb.urdf"
    urdf.write_text(five_bar.generate_urdf_text(five_bar.FiveBarParams.default()))
    loops = tmp_path / "fb.yaml"
    loops.write_text(yaml_text)
    return urdf, loops


def test_loader_names_a_missing_frame(tmp_path):
    urdf, loops = _five_bar_files(
        tmp_path,
        "closed_loop: [[leg1_tip, leg2_tp]]\ntype: [3d]\nname_mot: [leg1_active, leg2_active]\n",
    )
    with pytest.raises(pp.MechanismError, match=r"frames not in the model; missing: leg2_tp\. "):
        pp.load_robot(urdf, loops=loops)


def test_loader_names_a_missing_joint(tmp_path):
    urdf, loops = _five_bar_files(
        tmp_path,
        "closed_loop: [[leg1_tip, leg2_tip]]\ntype: [3d]\nname_mot: [leg1_active, leg3_active]\n",
    )
    with pytest.raises(pp.MechanismError, match=r"missing: leg3_active\. Available: leg1_active"):
        pp.load_robot(urdf, loops=loops)


def test_loader_more_dof_than_actuators(tmp_path):
    urdf, loops = _five_bar_files(
        tmp_path, "closed_loop: [[leg1_tip, leg2_tip]]\ntype: [3d]\nname_mot: [leg1_active]\n"
    )
    with pytest.raises(pp.MechanismError, match=r"2 degrees of freedom .* but 1 actuated") as exc:
        pp.load_robot(urdf, loops=loops)
    assert exc.value.mobility == 2 and exc.value.n_actuated == 1


def test_loader_fewer_dof_than_actuators(tmp_path):
    urdf, loops = _five_bar_files(
        tmp_path,
        "closed_loop: [[leg1_tip, leg2_tip]]\ntype: [6d]\nname_mot: [leg1_active, leg2_active]\n",
    )
    with pytest.raises(pp.MechanismError, match=r"1 degrees of freedom .* but 2 actuated"):
        pp.load_robot(urdf, loops=loops)


def test_loader_bad_yaml_and_missing_file(tmp_path):
    urdf, loops = _five_bar_files(tmp_path, "closed_loop: [[a, b]\n")
    with pytest.raises(pp.MechanismError, match="not valid YAML"):
        pp.load_robot(urdf, loops=loops)
    with pytest.raises(pp.MechanismError, match="no such loop file"):
        pp.load_robot(urdf, loops=tmp_path / "none.yaml")
    loops.write_text("closed_loop: [[leg1_tip, leg2_tip]]\ntype: [4d]\nname_mot: [leg1_active]\n")
    with pytest.raises(pp.MechanismError, match="type '4d'"):
        pp.load_robot(urdf, loops=loops)


def test_a_user_urdf_plus_yaml_robot_equals_the_kind(tmp_path):
    """The five-bar as a user would bring it: its files, loaded by the generic core."""
    from planar_pm.robots import five_bar

    urdf, loops = _five_bar_files(
        tmp_path, five_bar.loops_yaml_text(five_bar.FiveBarParams.default())
    )
    user = pp.load_robot(urdf, loops=loops)
    kind = load_robot("five-bar")
    assert type(user) is ParallelRobot
    X = kind.home_pose
    q = kind.pose_configuration(X)
    qn = user.pose_configuration(X, q_guess=q + 0.01)  # Newton, no closed form
    np.testing.assert_allclose(qn, q, atol=1e-12)
    a = user.state_at(q, [0.3, -0.2])
    b = kind.state_at(q, [0.3, -0.2])
    np.testing.assert_allclose(a.inverse_dynamics([1.0, 2.0]), b.inverse_dynamics([1.0, 2.0]))


def test_six_d_loop_matches_constraint_dynamics(tmp_path):
    """A 6d cut through a rigid body: the five-bar with its second distal link split
    into two welded halves. Mobility 2, projection = constraintDynamics (CONTACT_6D)."""
    from planar_pm.robots import five_bar

    text = five_bar.generate_urdf_text(five_bar.FiveBarParams.default())
    # cut distal link 2 in the middle: a frame on leg 2 at x = 0.15 and a frame on an
    # extra body hanging from leg 1's tip by a revolute joint (E), 0.15 m long
    extra = """
  <link name="half"><inertial><origin xyz="0.075 0 0"/><mass value="0.1"/>
    <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.001"/></inertial></link>
  <joint name="e_joint" type="revolute"><parent link="leg1_tip"/><child link="half"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/><limit effort="1" velocity="1" lower="-12" upper="12"/>
  </joint>
  <link name="half_end"/>
  <joint name="half_end_joint" type="fixed"><parent link="half"/><child link="half_end"/>
    <origin xyz="0.15 0 0" rpy="0 0 0"/></joint>
  <link name="leg2_mid"/>
  <joint name="leg2_mid_joint" type="fixed"><parent link="leg2_distal"/><child link="leg2_mid"/>
    <origin xyz="0.15 0 0" rpy="0 0 3.141592653589793"/></joint>
</robot>"""
    urdf = tmp_path / "fb6.urdf"
    urdf.write_text(text.replace("</robot>", extra))
    decl = LoopDeclaration.from_yaml_text(
        "closed_loop: [[half_end, leg2_mid]]\ntype: [6d]\nname_mot: [leg1_active, leg2_active]\n"
        "planar_pm: {task_frame: leg1_tip, task_coordinates: [x, y], gravity: [0.0, -9.81, 0.0]}\n"
    )
    r = ParallelRobot.from_urdf(urdf, decl)
    assert r.mobility == 2 and r.closure.rank == 3
    kind = load_robot("five-bar")
    qk = kind.pose_configuration(kind.home_pose)
    # the extra joint angle: the half lies along distal 2, from E back towards B2
    q0 = np.zeros(r.nq)
    for name in ("leg1_active", "leg1_passive", "leg2_active", "leg2_passive"):
        q0[r.model.joints[r.model.getJointId(name)].idx_q] = qk[
            kind.model.joints[kind.model.getJointId(name)].idx_q
        ]
    q = r.full_configuration(q0[r.active_index], q_guess=q0 + 0.01)
    assert np.abs(r.loop_residual(q)).max() <= 1e-12
    cd = pp.ConstrainedDynamics(r)
    rng = np.random.default_rng(2)
    for _ in range(10):
        qd_a, tau = rng.normal(0, 0.5, 2), rng.normal(0, 0.5, 2)
        st = r.state_at(q, qd_a)
        qdd_a = st.forward_dynamics(tau)
        ref = cd(q, st.v, r.actuated_vector(tau))
        assert rel(qdd_a, ref[r.active_index]) <= 1e-9
        assert rel(st.W @ qdd_a + st.Wdot @ qd_a, ref) <= 1e-9


@pytest.mark.generated_numbers
def test_checked_in_3rrr_loop_file_and_loading_it_by_path():
    from pathlib import Path

    from planar_pm._generated import generated_text_differences
    from planar_pm.robots.rrr3 import urdf

    root = Path(__file__).resolve().parent.parent
    text = (root / "urdf" / "planar_3rrr.yaml").read_text()
    assert not generated_text_differences(text, urdf.loops_yaml_text())
    r = pp.load_robot(root / "urdf" / "planar_3rrr.urdf")  # the .yaml beside it
    assert isinstance(r, pp.RRR3Robot)
    for k, v in pp.RRR3Params.paper().__dict__.items():
        np.testing.assert_allclose(getattr(r.params, k), v, rtol=1e-12, atol=1e-15, err_msg=k)
    decl = LoopDeclaration.from_yaml(root / "urdf" / "planar_3rrr.yaml")
    assert decl == urdf.LOOPS.__class__(**{**urdf.LOOPS.__dict__, "source": decl.source})


def test_a_run_records_every_setting_and_per_joint_friction():
    r = load_robot("five-bar")
    d = r.defaults
    laws = [pp.Friction(0.01, 0.0, 0.0), pp.Friction(0.0, 0.02, 0.0)]
    plant = pp.Plant(r, friction=laws, disturbance=pp.StepDisturbance(0.01, (1e-3, 2e-3)))
    res = pp.simulate(plant, pp.ASCTC(r, Kp=60.0, width=0.3), d.demo, 0.05, X0=d.start)
    m = res.meta
    assert m["robot"]["kind"] == "five-bar" and m["robot"]["params"]["m1"] == 0.4
    c = m["controller_settings"]
    assert c["class"] == "ASCTC" and c["Kp"] == [60.0, 60.0] and c["width"] == 0.3
    assert len(c["centers"]) == 25 and c["Q"] == [[1.0, 0.0], [0.0, 1.0]]
    assert m["frictions"][1] == {"coulomb": 0.0, "viscous": 0.02, "smoothing": 0.0}
    assert m["plant"]["disturbance"] == {
        "type": "StepDisturbance",
        "t0": 0.01,
        "torque": [1e-3, 2e-3],
    }
    assert m["reference"]["type"] == "Circle" and m["reference"]["phi"] is None
    # the per-joint law acts: joint 2 feels viscous friction only
    np.testing.assert_allclose(
        plant.acceleration(plant.q, plant.v, np.zeros(2), 0.02),  # after the step at 0.01 s
        pp.ConstrainedDynamics(r, baumgarte=plant.baumgarte)(
            plant.q,
            plant.v,
            r.actuated_vector(
                [
                    -laws[0].scalar(plant.v[r.active_index[0]]) - 1e-3,
                    -laws[1].scalar(plant.v[r.active_index[1]]) - 2e-3,
                ]
            ),
        ),
        rtol=1e-12,
        atol=1e-12,
    )
    with pytest.raises(pp.InvalidInputError, match="expected a planar_pm.Friction or 2 of them"):
        pp.Plant(r, friction=[pp.Friction()])


def test_open_loop_defaults_to_zero_effort_for_any_robot():
    r = load_robot("five-bar")
    res = pp.simulate(pp.Plant(r), pp.OpenLoop(), None, 0.02, X0=r.home_pose)
    assert res.tau.shape == (21, 2) and not res.tau.any()
    assert res.meta["controller_settings"] == {"class": "OpenLoop", "dt": 1e-3, "torque": None}
    # released at rest from home it falls: the actuated joints move
    assert np.abs(res.q_a[-1] - res.q_a[0]).max() > 1e-4


def test_the_3rrr_helpers_take_q_guess_too():
    r = pp.RRR3Robot.paper()
    X = np.array([0.528, 0.368, np.pi / 2])
    q_a = r.inverse_kinematics(X)
    q_pin = r.pose_configuration(X)
    np.testing.assert_allclose(r.configuration(q_a, q_guess=q_pin), r.configuration(q_a, X))
    a = r.active_dynamics(q_a, [0.1, 0.0, 0.0], q_guess=q_pin)
    b = r.active_dynamics(q_a, [0.1, 0.0, 0.0], guess=X)
    np.testing.assert_allclose(a.M, b.M)
    assert r.kinetic_energy(q_a, [0.1, 0, 0], q_guess=q_pin) == pytest.approx(b.kinetic_energy)
    with pytest.raises(pp.InvalidInputError, match="give guess= or q_guess=, not both"):
        r.configuration(q_a, X, q_guess=q_pin)


@pytest.mark.generated_numbers
@pytest.mark.parametrize("name", list(pp.robots.KINDS))
def test_checked_in_files_of_every_kind_are_the_generated_ones(name, tmp_path):
    """``make urdf`` regenerates ``urdf/``; what is checked in must be what it writes
    (number by number to one last digit: the files are the same on every CPU)."""
    from pathlib import Path

    from planar_pm._generated import generated_text_differences

    root = Path(__file__).resolve().parent.parent / "urdf"
    file = pp.robots.kind_file_name(name)
    written = pp.robots.write_kind_files(name, tmp_path / file)
    assert written[0].name == file and written[1].suffix == ".yaml"
    for w in written:
        rel_path = w.relative_to(tmp_path)
        diffs = generated_text_differences((root / rel_path).read_text(), w.read_text())
        assert not diffs, f"{rel_path}: {diffs}"
    # and the kind loads from those files as a generic robot with the same dynamics
    generic = pp.load_robot(tmp_path / file)
    kind = pp.load_robot(name)
    q = kind.pose_configuration(kind.defaults.start)
    qd = np.linspace(0.1, 0.3, kind.n_active)
    np.testing.assert_allclose(
        generic.state_at(q, qd).inverse_dynamics(qd),
        kind.state_at(q, qd).inverse_dynamics(qd),
        rtol=1e-12,
        atol=1e-12,
    )


def test_a_partial_parameter_dict_is_a_library_error():
    with pytest.raises(pp.InvalidParametersError, match=r"needs every field: missing \['base'"):
        pp.load_robot("3-RPR", params={"l3": 0.2})


@pytest.mark.parametrize("name", ["3-RPR", "five-bar"])
def test_kind_fast_paths_equal_the_core_newton_methods(name):
    """The kinds' fast FK/IK against the generic core on the same files (no fast paths)."""
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent / "urdf"
    kind = pp.load_robot(name)
    generic = pp.load_robot(root / pp.robots.kind_file_name(name))
    assert type(generic) is ParallelRobot
    rng = np.random.default_rng(4)
    for X in random_poses(kind, 20, seed=23):
        q = kind.pose_configuration(X)
        q_a = q[kind.active_index]
        start = q + rng.normal(0.0, 0.03, kind.nq)
        np.testing.assert_allclose(
            generic.full_configuration(q_a, q_guess=start),
            kind.full_configuration(q_a, q_guess=start),
            atol=1e-12,
        )
        np.testing.assert_allclose(generic.pose_configuration(X, q_guess=start), q, atol=1e-12)


def test_reference_paths_into_a_singularity_or_out_of_reach_are_refused():
    """The 3-RPR at phi = 0 over the base centroid is parallel-singular (robots.md):
    a line there is refused at the time it gets too close; so is a leg past its stroke."""
    r = load_robot("3-RPR")
    x, y, _ = r.params.home
    line = pp.Line(start=(x, y, 0.6), end=(x, y, 0.0), duration=1.0)
    with pytest.raises(pp.ReferencePathError, match=r"fails at t = 0\.\d+ s: parallel singularity"):
        pp.JointReference(r, line).check(1.0)
    far = pp.Line(start=(x, y, np.pi / 2), end=(x + 0.6, y, np.pi / 2), duration=1.0)
    with pytest.raises(
        pp.ReferencePathError, match=r"unreachable: leg \d .*for its reach \[0\.2, 1\]"
    ):
        pp.JointReference(r, far).check(1.0)
    # the five-bar stretching leg 1 out: refused at the serial singularity first
    fb = load_robot("five-bar")
    stretch = pp.Line(start=(0.125, 0.30), end=(0.125, 0.50), duration=1.0)
    with pytest.raises(pp.ReferencePathError, match=r"t = 0\.9\d* s: serial singularity") as exc:
        pp.JointReference(fb, stretch).check(1.0)
    assert exc.value.pose[1] > 0.48


# -- from the review of the core: each a case that was wrong ---------------------------


def test_own_data_keeps_two_threads_apart():
    """Two threads on one robot, each with its own RobotData: the same answers as alone."""
    import threading

    r = load_robot("five-bar")
    poses = random_poses(r, 20, seed=31)
    qs = [r.pose_configuration(X) for X in poses]
    want = [
        r.inverse_dynamics(q[r.active_index], [0.1, -0.2], [1.0, 0.5], guess=X)
        for q, X in zip(qs, poses)
    ]
    wrong = []

    def work():
        data = r.create_data()
        for _ in range(15):
            for q, X, w in zip(qs, poses, want):
                st = r.state(q[r.active_index], [0.1, -0.2], guess=X, data=data)
                if np.abs(st.inverse_dynamics([1.0, 0.5]) - w).max() > 1e-12:
                    wrong.append(1)

    threads = [threading.Thread(target=work) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not wrong
    with pytest.raises(pp.InvalidInputError, match="a RobotData of another robot"):
        r.state(qs[0][r.active_index], data=load_robot("3-RPR").create_data())
    with pytest.raises(pp.InvalidInputError, match="expected a RobotData"):
        r.state(qs[0][r.active_index], data="x")


def test_newton_ik_accepts_its_own_tolerance_and_modes_need_a_closed_form(tmp_path):
    from planar_pm.robots import five_bar

    text = five_bar.loops_yaml_text(five_bar.FiveBarParams.default())
    urdf, loops = _five_bar_files(tmp_path, text)
    user = pp.load_robot(urdf, loops=loops)
    kind = load_robot("five-bar")
    q = kind.pose_configuration(kind.home_pose)
    got = user.pose_configuration(kind.home_pose, q_guess=q + 0.05, tol=1e-6)
    assert np.abs(got - q).max() < 1e-5
    with pytest.raises(
        pp.InvalidInputError, match="no closed-form inverse kinematics: give q_guess"
    ):
        user.pose_configuration(kind.home_pose, modes=(1, 1))
    with pytest.raises(pp.InvalidInputError, match="invalid tol"):
        user.pose_configuration(kind.home_pose, q_guess=q, tol="x")


def test_state_methods_check_their_input():
    r = load_robot("five-bar")
    st = r.state_at(r.pose_configuration(r.home_pose), [0.0, 0.0])
    with pytest.raises(pp.InvalidInputError, match=r"qdd_a: expected shape \(2,\)"):
        st.inverse_dynamics([1.0])
    with pytest.raises(pp.NonFiniteInputError, match="tau_a"):
        st.forward_dynamics([np.nan, 0.0])


def _bad_five_bar(tmp_path, yaml_text: str, extra_urdf: str = ""):
    from planar_pm.robots import five_bar

    text = five_bar.generate_urdf_text(five_bar.FiveBarParams.default())
    urdf = tmp_path / "fb.urdf"
    urdf.write_text(text.replace("</robot>", extra_urdf + "</robot>"))
    loops = tmp_path / "fb.yaml"
    loops.write_text(yaml_text)
    return urdf, loops


def test_loader_refuses_a_task_of_the_wrong_size_and_an_actuation_that_cannot_drive(tmp_path):
    head = "closed_loop: [[leg1_tip, leg2_tip]]\ntype: [3d]\n"
    urdf, loops = _bad_five_bar(
        tmp_path,
        head + "name_mot: [leg1_active, leg2_active]\n"
        "planar_pm: {task_frame: leg1_tip, task_coordinates: [x]}\n",
    )
    with pytest.raises(pp.MechanismError, match="1 task coordinates for 2 degrees of freedom"):
        pp.load_robot(urdf, loops=loops)
    pendulum = """
  <link name="bob"><inertial><origin xyz="0.05 0 0"/><mass value="0.1"/>
    <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="2e-4"/></inertial></link>
  <joint name="swing" type="revolute"><parent link="leg1_tip"/><child link="bob"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/><limit effort="1" velocity="1" lower="-9" upper="9"/>
  </joint>"""
    urdf, loops = _bad_five_bar(
        tmp_path, head + "name_mot: [leg1_active, leg2_active, leg1_passive]\n", pendulum
    )
    with pytest.raises(pp.MechanismError, match="joints in no loop and not actuated: swing"):
        pp.load_robot(urdf, loops=loops)


def test_a_changed_3rrr_declaration_loads_as_generic(tmp_path):
    from pathlib import Path

    from planar_pm.robots.rrr3 import urdf as rrr3_urdf

    root = Path(__file__).resolve().parent.parent / "urdf"
    text = rrr3_urdf.loops_yaml_text() + "  gravity: [0.0, -9.81, 0.0]\n"  # not the 3-RRR's
    (tmp_path / "l.yaml").write_text(text)
    r = pp.load_robot(root / "planar_3rrr.urdf", loops=tmp_path / "l.yaml")
    assert type(r) is ParallelRobot
    np.testing.assert_allclose(r.model.gravity.linear, [0.0, -9.81, 0.0])


def test_home_pose_of_a_robot_without_home_is_assembled(tmp_path):
    urdf, loops = _bad_five_bar(
        tmp_path,
        "closed_loop: [[leg1_tip, leg2_tip]]\ntype: [3d]\nname_mot: [leg1_active, leg2_active]\n"
        "planar_pm: {task_frame: leg1_tip, task_coordinates: [x, y]}\n",
    )
    r = pp.load_robot(urdf, loops=loops)  # home configuration all zero: both legs along +x
    with pytest.raises(pp.InvalidInputError, match="the home configuration does not assemble"):
        r.home_pose  # noqa: B018


def test_odd_loop_files_are_refused():
    base = "closed_loop: [[a, b]]\ntype: [3d]\nname_mot: [m]\n"
    for extra, msg in (
        ("planar_pm: []\n", "planar_pm: expected a mapping"),
        (
            "planar_pm: {home_configuration: {m: .nan}}\n",
            "home_configuration: expected joint: value",
        ),
        ("planar_pm: {task_frame: 5, task_coordinates: [x]}\n", "task_frame: expected a name"),
    ):
        with pytest.raises(pp.MechanismError, match=msg):
            LoopDeclaration.from_yaml_text(base + extra)
    with pytest.raises(pp.MechanismError, match="expected the loop file's text"):
        LoopDeclaration.from_yaml_text(5)  # type: ignore[arg-type]
