"""Kinematic analysis: every assembly and working mode, workspace and singularity maps.

Each claim against an independent computation: the batched planar kinematics
against Pinocchio's frames, Jacobians and CRBA; the exact direct kinematics
against a brute-force Newton search from hundreds of random starts at >= 200
random ``q_a`` per robot; the maps against the pointwise methods; the
singularity curves against the pointwise determinants on both of their sides.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import planar_pm as pp
from planar_pm.core import analysis
from planar_pm.core.planar import PlanarChain

ROOT = __import__("pathlib").Path(__file__).resolve().parent.parent
KINDS = ("3-RRR", "3-RPR", "five-bar")
FILES = {"3-RRR": "planar_3rrr", "3-RPR": "planar_3rpr", "five-bar": "five_bar"}


@pytest.fixture(scope="module", params=KINDS)
def kind(request):
    return pp.load_robot(request.param)


def _generic(name: str) -> pp.ParallelRobot:
    stem = ROOT / "urdf" / FILES[name]
    return pp.ParallelRobot.from_urdf(f"{stem}.urdf", f"{stem}.yaml")


def _wrapped(robot, q1, q2):
    return analysis._wrapped_gap(robot, np.asarray(q1, float), np.asarray(q2, float))


def _random_qa(robot, n, seed):
    """``q_a`` of random poses in random working modes (the 3-RPR: lengths in the strokes)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        if robot.kind == "3-RPR":
            out.append(rng.uniform(0.2, 1.0, 3))
            continue
        X = np.array(robot.home_pose) + rng.normal(0.0, 0.08, robot.task_dim)
        if robot.task_dim == 3:
            X[2] = rng.uniform(-math.pi, math.pi)
        modes = tuple(int(m) for m in rng.choice([-1, 1], robot.n_active))
        try:
            out.append(robot.inverse_kinematics(X, modes))
        except pp.PlanarPMError:
            out.append(rng.uniform(-math.pi, math.pi, robot.n_active))
    return np.array(out)


# -- batched planar kinematics ------------------------------------------------------------


@pytest.mark.parametrize("name", KINDS)
def test_planar_chain_matches_pinocchio_frames_jacobians_and_crba(name):
    robot = pp.load_robot(name)
    m, d = robot.model, robot.model.createData()
    chain = PlanarChain.of(m)
    assert chain is not None
    Q = np.random.default_rng(3).uniform(-2.0, 2.0, (6, m.nq))
    ids = list(range(len(m.frames)))
    pos, yaw, J = chain.jacobians(Q, ids)
    M = chain.mass_matrix(Q)
    for n in range(len(Q)):
        pin.computeJointJacobians(m, d, Q[n])
        pin.updateFramePlacements(m, d)
        for i, f in enumerate(ids):
            oMf = d.oMf[f]
            assert np.abs(oMf.translation[:2] - pos[n, i]).max() < 1e-14
            assert (
                abs(
                    math.remainder(
                        math.atan2(oMf.rotation[1, 0], oMf.rotation[0, 0]) - yaw[n, i], 2 * math.pi
                    )
                )
                < 1e-14
            )
            Jp = pin.getFrameJacobian(m, d, f, pin.LOCAL_WORLD_ALIGNED)[[0, 1, 5]]
            assert np.abs(Jp - J[n, i]).max() < 1e-14
        assert np.abs(pin.crba(m, d, Q[n]) - M[n]).max() < 1e-12


def test_planar_chain_refuses_a_chain_out_of_the_plane():
    m = pin.Model()
    j = m.addJoint(0, pin.JointModelRX(), pin.SE3.Identity(), "tilt")
    m.appendBodyToJoint(j, pin.Inertia.Random(), pin.SE3.Identity())
    assert PlanarChain.of(m) is None
    m2 = pin.Model()
    R = pin.utils.rotate("x", 0.3)
    m2.addJoint(0, pin.JointModelRZ(), pin.SE3(R, np.zeros(3)), "tilted_axis")
    assert PlanarChain.of(m2) is None


# -- the eliminant of the direct problem ------------------------------------------------------


def test_the_eliminant_is_a_trigonometric_polynomial_of_degree_5():
    """16 samples determine it: its Fourier series reproduces it at random angles."""
    rng = np.random.default_rng(0)
    for _ in range(20):
        b, c, L = rng.normal(size=(3, 2)), rng.normal(size=(3, 2)) * 0.3, rng.uniform(0.2, 1, 3)
        F = analysis._eliminant(b, c, L, np.arange(16) * (2 * math.pi / 16))[0]
        f = np.fft.fft(F) / 16
        assert np.abs(f[6:11]).max() <= 1e-12 * np.abs(f).max()  # no harmonics 6..10
        phi = rng.uniform(-math.pi, math.pi, 50)
        series = sum(f[n % 16] * np.exp(1j * n * phi) for n in range(-5, 6)).real
        exact = analysis._eliminant(b, c, L, phi)[0]
        assert np.abs(series - exact).max() <= 1e-11 * np.abs(exact).max()


# -- assembly modes -----------------------------------------------------------------------------


def _brute_force(robot, QA, starts, seed):
    """Newton from ``starts`` random dependent coordinates at every q_a, one batch."""
    rng = np.random.default_rng(seed)
    iu = robot.dependent_index
    lo, hi = analysis._dependent_ranges(robot, iu)
    n = len(QA)
    Q = np.zeros((n * starts, robot.nq))
    Q[:, robot.active_index] = np.repeat(QA, starts, axis=0)
    Q[:, iu] = rng.uniform(lo, hi, (n * starts, len(iu)))
    chain = analysis.planar_chain(robot)
    Qn, res = analysis.batched_newton(robot, chain, Q, iu, None, iterations=30)
    found = []
    for k in range(n):
        sols = []
        for q, r in zip(Qn[k * starts : (k + 1) * starts], res[k * starts : (k + 1) * starts]):
            if r <= 1e-10 and not any(_wrapped(robot, q, s) < 1e-6 for s in sols):
                sols.append(q)
        found.append(sols)
    return found


@pytest.mark.parametrize("name", KINDS)
def test_assembly_modes_close_the_loops_and_none_is_missed(name):
    """At 200 random q_a: every mode closes every loop to 1e-12 and keeps q_a; the count
    with multiplicity is even; a 150-start brute force finds no solution the exact
    method lacks."""
    robot = pp.load_robot(name)
    d = robot.create_data()
    QA = _random_qa(robot, 200, seed=11)
    brute = _brute_force(robot, QA, 150, seed=12)
    counts = []
    for qa, bf in zip(QA, brute):
        sols = robot.assembly_modes(qa, data=d)
        counts.append(sols.count)
        assert sols.count % 2 == 0, sols
        for s in sols:
            assert np.abs(robot.loop_residual(s.q, data=d)).max() <= 1e-12
            assert np.array_equal(s.q_a, qa)
            assert np.abs(robot.task_pose(s.q, data=d) - s.X).max() == 0.0
        missed = [q for q in bf if not any(_wrapped(robot, q, s.q) < 1e-6 for s in sols)]
        assert not missed, (qa, robot.task_pose(missed[0]), sols)
    most = max(counts)
    assert most == {"3-RRR": 6, "3-RPR": 4, "five-bar": 2}[name], counts
    assert min(counts) == (0 if name == "3-RPR" else 2)


def test_six_assembly_modes_of_the_3rrr():
    robot = pp.load_robot("3-RRR")
    sols = robot.assembly_modes([-0.2582809, 1.60597346, -0.59985742])
    assert len(sols) == 6 and not sols.merged and sols.method == "polynomial"
    phi = sols.X[:, 2]
    assert np.all(np.diff(phi) > 0)  # sorted by orientation
    assert {s.assembly_mode for s in sols} == {-1, 1}
    assert all(
        s.working_mode
        in {
            (1, 1, 1),
            (1, 1, -1),
            (1, -1, 1),
            (1, -1, -1),
            (-1, 1, 1),
            (-1, 1, -1),
            (-1, -1, 1),
            (-1, -1, -1),
        }
        for s in sols
    )


def test_the_five_bar_assembly_labels_are_its_own():
    robot = pp.load_robot("five-bar")
    qa = robot.inverse_kinematics(robot.home_pose)
    sols = robot.assembly_modes(qa)
    assert [s.assembly_mode for s in sols] == [-1, 1]  # sorted by x, then y
    up = [s for s in sols if s.assembly_mode == 1][0]
    assert np.allclose(up.X, robot.home_pose, atol=1e-12)
    assert up.working_mode == (1, 1)


@pytest.mark.parametrize("name", KINDS)
def test_the_generic_method_finds_the_exact_solutions(name):
    """A robot loaded from its files (no kind) by multi-start Newton: the same set."""
    robot, generic = pp.load_robot(name), _generic(name)
    for qa in _random_qa(robot, 6, seed=5):
        exact, ms = robot.assembly_modes(qa), generic.assembly_modes(qa)
        assert ms.method == "multi-start"
        assert len(ms) == len(exact)
        for s in exact:
            assert any(_wrapped(robot, s.q, g.q) < 1e-9 for g in ms)


def _bisect_singular(robot, X0, X1, modes, det):
    """A pose on the segment X0-X1 where ``det`` (of the configuration) changes sign."""
    f0 = det(robot.pose_configuration(X0, modes, check=False))
    for _ in range(200):
        Xm = 0.5 * (X0 + X1)
        fm = det(robot.pose_configuration(Xm, modes, check=False))
        if np.sign(fm) == np.sign(f0):
            X0, f0 = Xm, fm
        else:
            X1 = Xm
        if np.abs(X1 - X0).max() < 1e-15:
            break
    return 0.5 * (X0 + X1)


def test_modes_merging_at_a_parallel_singularity_are_one_double_solution():
    """On a Type 2 curve of the 3-RRR (bisected to 1e-15), two modes meet: one solution x2."""
    name = "3-RRR"
    robot = pp.load_robot(name)
    d = robot.create_data()
    wmap = robot.workspace(resolution=60, phi=0.0 if robot.task_dim == 3 else None)
    line = max(wmap.curves("parallel"), key=len)
    P = line[len(line) // 2]
    t = line[len(line) // 2 + 1] - line[len(line) // 2 - 1]
    nrm = np.array([-t[1], t[0]]) / np.hypot(*t) * 2 * wmap.step

    def pose(p):
        return np.array([p[0], p[1], 0.0]) if robot.task_dim == 3 else np.array(p)

    Xs = _bisect_singular(
        robot,
        pose(P - nrm),
        pose(P + nrm),
        None,
        lambda q: analysis.parallel_determinant(robot, q, d),
    )
    qa = robot.inverse_kinematics(Xs)
    sols = robot.assembly_modes(qa)
    near = [s for s in sols if np.abs(s.X - Xs).max() < 1e-5]
    assert len(near) == 1, sols
    assert near[0].multiplicity == 2 and sols.merged
    assert near[0].parallel < 1e-6
    assert sols.count % 2 == 0


def test_the_five_bar_tangent_and_coincident_elbows():
    """Circles that touch: one double solution (also when rounding puts them 1e-17 apart);
    coincident elbows: a continuum, said as such."""
    robot = pp.load_robot("five-bar")
    p = robot.params
    c = ((0.6**2) - (0.25 + 0.2) ** 2 - 0.2**2) / (2 * 0.2 * 0.45)  # |B1 B2| = 2 l2 = 0.6
    sols = robot.assembly_modes([math.pi, -math.acos(c)])
    assert len(sols) == 1 and sols[0].multiplicity == 2 and sols.count == 2
    assert sols[0].parallel < 1e-6
    # elbows on one point: theta_1 and theta_2 with A1 + l1 e1 = A2 + l1 e2
    a = math.acos(0.125 / p.l1)
    cont = robot.assembly_modes([a, math.pi - a])
    assert cont.continuum and len(cont) == 0 and "circle" in repr(cont)


def test_working_modes_of_a_leg_at_its_serial_singularity_merge():
    """A 3-RRR pose where leg 1 is stretched: its two branches are one (4 x 2 = 8)."""
    robot = pp.load_robot("3-RRR")
    g = robot.geometry
    phi = 0.3
    C1 = g.A[0] + (g.l1[0] + g.l2[0]) * np.array([math.cos(0.9), math.sin(0.9)])
    X = np.array(
        [*(C1 - g.l3[0] * np.array([math.cos(phi + g.psi[0]), math.sin(phi + g.psi[0])])), phi]
    )
    sols = robot.working_modes(X)
    assert len(sols) == 4 and sols.count == 8
    assert all(s.multiplicity == 2 and s.working_mode[0] == 0 for s in sols)


# -- working modes ---------------------------------------------------------------------------


@pytest.mark.parametrize(("name", "n"), (("3-RRR", 8), ("3-RPR", 1), ("five-bar", 4)))
def test_working_modes_are_every_branch_of_the_inverse_kinematics(name, n):
    robot = pp.load_robot(name)
    X = np.array(robot.defaults.start)
    sols = robot.working_modes(X)
    assert len(sols) == n and sols.count == n and sols.method == "closed form"
    assert len({s.working_mode for s in sols}) == n
    for s in sols:
        assert np.abs(robot.loop_residual(s.q)).max() <= 1e-12
        assert np.abs(robot.task_pose(s.q) - X).max() <= 1e-12
        modes = None if name == "3-RPR" else s.working_mode
        assert _wrapped(robot, robot.pose_configuration(X, modes, check=False), s.q) < 1e-12
        assert s.serial is not None and s.serial > 0
    generic = _generic(name).working_modes(X)
    assert generic.method == "multi-start"
    if name != "3-RPR":  # the generic robot knows no stroke: it finds the same one
        assert len(generic) == n
    for s in sols:
        assert any(_wrapped(robot, s.q, g.q) < 1e-9 for g in generic)


def test_an_unreachable_pose_has_no_working_mode():
    robot = pp.load_robot("five-bar")
    assert len(robot.working_modes([2.0, 2.0])) == 0
    assert len(robot.assembly_modes([0.0, math.pi])) == 2  # a valid q_a: two modes
    assert robot.assembly_modes([1.5, -1.5]).count in (0, 2)


# -- maps ---------------------------------------------------------------------------------------


def _map(robot, res=120, **kw):
    phi = float(robot.defaults.start[2]) if robot.task_dim == 3 else None
    return robot.workspace(phi, resolution=res, dynamic=True, **kw)


def test_maps_agree_with_pointwise_methods_at_random_grid_points(kind):
    robot = kind
    wmap = _map(robot)
    d = robot.create_data()
    rng = np.random.default_rng(7)
    L = robot.characteristic_length
    scale = np.array([L if c == "phi" else 1.0 for c in robot.task_coordinates])
    checked = unreachable = 0
    for _ in range(60):
        i, j = rng.integers(0, len(wmap.y)), rng.integers(0, len(wmap.x))
        X = np.array([wmap.x[j], wmap.y[i]] + ([wmap.phi] if wmap.phi is not None else []))
        if not wmap.reachable[i, j]:
            with pytest.raises(pp.UnreachablePoseError):
                robot.pose_configuration(X, check=False)
            unreachable += 1
            continue
        q = robot.pose_configuration(X, check=False)
        assert _wrapped(robot, q, wmap.q[i, j]) < 1e-12
        assert wmap.parallel[i, j] == pytest.approx(
            analysis.parallel_determinant(robot, q, d), abs=1e-12
        )
        assert wmap.serial[i, j] == pytest.approx(
            analysis.serial_determinant(robot, q, d), abs=1e-12
        )
        st = robot.state_at(q, data=d)
        K = np.linalg.inv(robot.actuated_task_jacobian(q, data=d)) / scale  # dq_a / d(x, y, L phi)
        s = np.linalg.svd(K, compute_uv=False)
        assert wmap.condition[i, j] == pytest.approx(s[-1] / s[0], rel=1e-9)
        effort = np.linalg.svd(st.M @ K, compute_uv=False)[0]  # tau = M_a qdd_a at rest
        assert wmap.effort[i, j] == pytest.approx(effort, rel=1e-9)
        checked += 1
    assert checked >= 20 and unreachable >= 5


def test_singularity_curves_separate_the_signs_of_the_pointwise_determinant():
    for name, phi in (("3-RRR", 0.0), ("five-bar", None)):
        robot = pp.load_robot(name)
        d = robot.create_data()
        wmap = robot.workspace(phi, resolution=150)
        lines = wmap.curves("parallel")
        assert lines
        h = 2 * wmap.step

        def pose(p, phi=phi):
            return np.array([*p, phi]) if phi is not None else np.array(p)

        tested = 0
        for line in lines:
            for k in range(1, len(line) - 1, max(1, len(line) // 8)):
                t = line[k + 1] - line[k - 1]
                n = np.array([-t[1], t[0]]) / np.hypot(*t)
                try:
                    qp = robot.pose_configuration(pose(line[k] + h * n), check=False)
                    qm = robot.pose_configuration(pose(line[k] - h * n), check=False)
                    q0 = robot.pose_configuration(pose(line[k]), check=False)
                except pp.UnreachablePoseError:
                    continue  # a curve's end at the boundary
                dp = analysis.parallel_determinant(robot, qp, d)
                dm = analysis.parallel_determinant(robot, qm, d)
                d0 = analysis.parallel_determinant(robot, q0, d)
                assert np.sign(dp) == -np.sign(dm), (name, line[k])
                assert abs(d0) < 0.25 * min(abs(dp), abs(dm))
                m0 = robot.singularity_margins(q0, data=d).parallel
                assert m0 < 0.25 * min(
                    robot.singularity_margins(qp, data=d).parallel,
                    robot.singularity_margins(qm, data=d).parallel,
                )
                tested += 1
        assert tested >= 10, name


def test_the_free_region_and_its_disc(kind):
    wmap = _map(kind, res=100)
    gx, gy = np.meshgrid(wmap.x, wmap.y)
    inside = np.hypot(gx - wmap.home[0], gy - wmap.home[1]) < wmap.free_radius
    assert wmap.free_radius > 0.05 and wmap.free[inside].all()
    assert not (wmap.free & ~wmap.reachable).any()
    assert 0 < wmap.free_area <= wmap.reachable_area


def test_generic_maps_match_the_kinds_closed_forms():
    """Batched Newton by continuation (a robot from files) gives the kind's map."""
    for name in KINDS:
        robot, generic = pp.load_robot(name), _generic(name)
        X = np.array(robot.defaults.start)
        phi = X[2] if len(X) == 3 else None
        g = generic.workspace(phi, robot.pose_configuration(X), resolution=50)
        k = robot.workspace(phi, resolution=50, bounds=(g.x[0], g.x[-1], g.y[0], g.y[-1]))
        # continuation reaches every point joined to the start by grid edges: at this
        # coarse grid a few cells of the five-bar's thin necks are joined by corners only
        assert not (g.reachable & ~k.reachable).any(), name
        assert (k.reachable & ~g.reachable).sum() <= 0.005 * k.reachable.sum(), name
        both = g.reachable
        assert np.nanmax(np.abs(g.parallel - k.parallel)[both]) < 1e-10


def test_orientation_workspace_total_and_maximal():
    robot = pp.load_robot("3-RRR")
    ows = robot.orientation_workspace((1.2, 1.9), n_phi=5, resolution=40)
    assert (ows.total <= ows.maximal).all() and ows.total.any() and (ows.maximal & ~ows.total).any()
    rng = np.random.default_rng(1)
    for _ in range(10):
        i, j = rng.integers(0, 40, 2)
        hits = sum(
            robot.in_workspace([ows.x[j], ows.y[i], p], serial_threshold=0, parallel_threshold=0)
            for p in ows.phis
        )
        assert ows.fraction[i, j] == pytest.approx(hits / len(ows.phis))


def test_a_map_saves_its_arrays(tmp_path):
    robot = pp.load_robot("five-bar")
    wmap = robot.workspace(resolution=20)
    with np.load(wmap.save(tmp_path / "m.npz")) as z:
        assert np.array_equal(z["reachable"], wmap.reachable)
        assert np.array_equal(z["parallel"], wmap.parallel, equal_nan=True)
        assert str(z["robot"]) == robot.name


# -- the path check -------------------------------------------------------------------------------


def test_the_paper_path_stays_in_one_mode_with_the_pointwise_margins():
    robot = pp.load_robot("3-RRR")
    t = np.linspace(0.0, 20.0, 201)
    chk = robot.check_path(pp.Circle.paper(), t)
    assert chk.ok and chk.stays_in_mode and chk.reachable.all()
    assert chk.n_assembly_modes == 2 and chk.start_mode in (0, 1)
    X = pp.Circle.paper().position(t)
    for k in (0, 57, 200):
        m = robot.singularity_margins(robot.pose_configuration(X[k], check=False))
        assert chk.parallel[k] == pytest.approx(m.parallel, rel=1e-9)
        assert chk.serial[k] == pytest.approx(m.serial, rel=1e-9)
    assert "stays in it" in chk.summary()


def test_a_path_across_a_parallel_singularity_changes_mode():
    robot = pp.load_robot("five-bar")
    X = np.column_stack((np.full(101, 0.125), np.linspace(0.02, -0.25, 101)))
    chk = robot.check_path(X)
    assert chk.reachable.all() and not chk.stays_in_mode and not chk.ok
    assert chk.worst("parallel")[0] < 0.02
    assert "CHANGES" in chk.summary()
    far = robot.check_path(np.array([[0.125, 0.3], [2.0, 2.0]]))
    assert not far.reachable[1] and not far.ok


def test_simulate_records_the_path_check():
    robot = pp.load_robot("3-RRR")
    res = pp.simulate(pp.Plant(robot), pp.CTC(robot), pp.Circle.paper(), 0.01)
    pc = res.meta["path_check"]
    assert pc["ok"] and pc["stays_in_mode"] and pc["parallel_min"] > 0.02


# -- the command line ------------------------------------------------------------------------------


def test_cli_workspace_writes_the_maps(tmp_path, capsys):
    from planar_pm.app import cli

    out = tmp_path / "fb"
    assert (
        cli.main(["workspace", "--robot", "five-bar", "--resolution", "40", "--out", str(out)]) == 0
    )
    text = capsys.readouterr().out
    assert "reachable area" in text and "stays in it" in text
    for name in ("maps.npz", "workspace.png", "performance.png"):
        assert (out / name).stat().st_size > 1000
    with np.load(out / "maps.npz") as z:
        assert z["reachable"].shape == (40, 40) and "effort" in z
    out = tmp_path / "rrr"
    argv = [
        "workspace",
        "--phi",
        "0",
        "--phi-range",
        "-0.2",
        "0.2",
        "--n-phi",
        "3",
        "--resolution",
        "30",
        "--mode",
        "++-",
        "--no-dynamic",
        "--out",
        str(out),
    ]
    assert cli.main(argv) == 0
    assert (out / "orientation.png").is_file() and (out / "orientation.npz").is_file()
    with np.load(out / "maps.npz") as z:
        assert z["modes"].tolist() == [1, 1, -1] and "effort" not in z


def test_cli_check_path_exit_status(capsys):
    from planar_pm.app import cli

    assert cli.main(["check-path", "--samples", "101"]) == 0
    assert "stays in it" in capsys.readouterr().out
    assert cli.main(["check-path", "--samples", "101", "--set", "trajectory.radius=0.7"]) == 1
    assert "NOT ok" in capsys.readouterr().out


# -- found in review: continua, limits, robots from files, exact singular inputs -------------------


def _congruent_3rrr_qa(robot):
    """q_a where the elbow triangle is the platform's, translated: distal links parallel."""
    from scipy.optimize import fsolve

    g = robot.geometry
    c = np.column_stack((g.l3 * np.cos(g.psi), g.l3 * np.sin(g.psi)))
    t = g.l2[0] * np.array([1.0, 0.0])  # every distal link along +x

    def closure(v):
        R = np.array([[math.cos(v[2]), -math.sin(v[2])], [math.sin(v[2]), math.cos(v[2])]])
        B = v[:2] + c @ R.T - t
        return np.hypot(*(B - g.A).T) - g.l1

    v = fsolve(closure, [0.5, 0.29, 0.0], xtol=1e-15)
    assert np.abs(closure(v)).max() < 1e-14
    R = np.array([[math.cos(v[2]), -math.sin(v[2])], [math.sin(v[2]), math.cos(v[2])]])
    B = v[:2] + c @ R.T - t
    return np.arctan2(B[:, 1] - g.A[:, 1], B[:, 0] - g.A[:, 0]), v


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_a_translational_continuum_is_said_not_lost():
    robot = pp.load_robot("3-RRR")
    qa, X = _congruent_3rrr_qa(robot)
    sols = robot.assembly_modes(qa)
    assert sols.continuum and "curve of solutions" in sols.continuum
    # every pose of the family closes: the platform translated along the circle
    for a in (0.7, 2.0):
        Xs = X + np.r_[robot.geometry.l2[0] * np.array([math.cos(a) - 1.0, math.sin(a)]), 0.0]
        q = robot.to_pinocchio(np.concatenate((qa, robot.passive_angles(qa, Xs), Xs)))
        assert np.abs(robot.loop_residual(q)).max() < 1e-12
    # one step away from it: isolated solutions again, no continuum
    assert not robot.assembly_modes(qa + np.array([1e-3, 0.0, 0.0])).continuum


def test_solutions_outside_the_strokes_are_left_out():
    robot = pp.load_robot("3-RPR")
    assert len(robot.assembly_modes([-0.5, 0.6, 0.6])) == 0  # a leg of negative length
    generic = _generic("3-RPR")
    assert all(0.2 <= r <= 1.0 for s in generic.working_modes(robot.home_pose) for r in s.q_a)


def test_robots_from_files_map_from_their_home_pose():
    for name in ("3-RPR", "five-bar"):  # their loop files declare a home pose
        k, g = pp.load_robot(name), _generic(name)
        gm = g.workspace(resolution=40)
        km = k.workspace(resolution=40, bounds=(gm.x[0], gm.x[-1], gm.y[0], gm.y[-1]))
        assert gm.reachable.sum() >= 0.99 * km.reachable.sum() > 0, name
    with pytest.raises(pp.InvalidInputError, match="start configuration"):
        _generic("3-RRR").workspace(resolution=16)  # no home declared in its file


def test_the_five_bar_stretched_leg_has_its_two_branches_merged():
    robot = pp.load_robot("five-bar")
    p = robot.params
    E = np.array(p.base[0]) + (p.l1 + p.l2) * np.array([math.cos(1.2), math.sin(1.2)])
    sols = robot.working_modes(E)
    assert len(sols) == 2 and sols.count == 4
    assert all(s.working_mode[0] == 0 and s.multiplicity == 2 for s in sols)


def test_check_path_labels_are_the_assembly_modes_labels():
    robot = pp.load_robot("five-bar")
    qa = robot.inverse_kinematics(robot.home_pose)
    up = [s for s in robot.assembly_modes(qa) if np.allclose(s.X, robot.home_pose)][0]
    chk = robot.check_path([robot.home_pose])
    assert chk.assembly[0] == up.assembly_mode == 1
