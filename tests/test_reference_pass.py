"""The compiled reference pass: a run's reference table and path check in one call.

``ClosedChain.reference_batch`` makes every sample's configuration by the kind's
program (its closed form in C++, :meth:`planar_pm.ParallelRobot._pose_program`
in the run's working mode), unwraps the revolute coordinates along the path,
and solves ``[G; J_X]`` block by block in its block lower-triangular form
(``motion_blocks``). These tests hold it to the Python path: the kinds'
programs to their batched closed forms in every working mode, the table to
the reference loop, the path check's samples to :func:`planar_pm.core.maps.check_path`,
the errors to the reference's, and a run's record to the table it would get
without the pass.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import planar_pm as pp
from planar_pm.core import compiled, maps, motion
from planar_pm.core.numerics import SINGULAR_THRESHOLD, TWO_PI, inverse_condition_batch
from planar_pm.robots import KINDS
from planar_pm.sim import simulation

needs_compiled = pytest.mark.skipif(
    compiled.BACKEND != "compiled", reason=f"compiled core not in use: {compiled.REASON}"
)

#: The compiled pass against the Python path, relative to each array's largest entry.
TOL = 1e-12


def _rel(a, b):
    return float(np.nanmax(np.abs(a - b)) / max(float(np.nanmax(np.abs(b))), 1e-300))


def _modes(kind: str) -> list[object]:
    """Every working mode of a shipped kind, in its own form."""
    n = {"3-RRR": 3, "five-bar": 2}.get(kind)
    if n is None:
        return [None]
    return [tuple(m) for m in itertools.product((1, -1), repeat=n)]


def _demo(robot, n: int):
    t = 1e-3 * np.arange(n)
    demo = robot.defaults.demo
    return t, demo.position(t), demo.velocity(t), demo.acceleration(t)


def _args(robot):
    return int(robot._task_id), [int(r) for r in robot._task_rows]


def _wrapped(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % TWO_PI - np.pi


@needs_compiled
@pytest.mark.parametrize("kind", KINDS)
def test_the_programs_are_the_closed_forms_in_every_mode(kind):
    """Random poses in and out of reach: where the batched closed form reaches a pose the
    program gives its configuration (revolute coordinates up to whole turns); where it
    does not, the program refuses the sample."""
    robot = pp.load_robot(kind)
    cc = robot._compiled_chain(robot._data)
    rng = np.random.default_rng(7)
    home = np.asarray(robot.home_pose, dtype=float)
    size = robot.characteristic_length if robot.task_dim == 3 else 0.2
    N = 400
    X = (
        home
        + rng.uniform(-1.0, 1.0, (N, robot.task_dim))
        * np.r_[[3 * size] * 2, [1.5]][: robot.task_dim]
    )
    zero = np.zeros_like(X)
    rev = [int(i) for i in robot._revolute_indices]
    reached = 0
    for modes in _modes(kind):
        m = robot._modes(modes)
        want = robot._ik_batch(X, m)
        prog = np.asarray(robot._pose_program(m), dtype=float)
        Q, _, _, _, _, status = cc.reference_batch(
            X, zero, zero, prog, *_args(robot), False, rev, -1.0, N, 1
        )
        ok = np.isfinite(want).all(axis=1)
        assert ((status == 9) == ~ok).all()  # out of reach: refused, nothing else
        got = Q[ok & (status == 0)]
        exp = want[ok & (status == 0)]
        reached += len(got)
        d = got - exp
        d[:, rev] = _wrapped(d[:, rev])
        assert np.abs(d).max(initial=0.0) <= 1e-12 * max(1.0, np.abs(exp).max())
    assert reached > N // 4


@needs_compiled
@pytest.mark.parametrize("kind", KINDS)
def test_the_blocks_of_the_shipped_chains(kind):
    """The task's rows first on the joints that carry the task frame, then one square
    block per loop on its own leg's joints, coupled only to the earlier blocks."""
    robot = pp.load_robot(kind)
    cc = robot._compiled_chain(robot._data)
    blocks = cc.motion_blocks(*_args(robot))
    rows = [r for b in blocks for r in b[0]]
    cols = [c for b in blocks for c in b[1]]
    assert sorted(rows) == list(range(robot.nv)) and sorted(cols) == list(range(robot.nv))
    assert len(blocks) == 1 + len(robot.loop_frames)
    nu = robot.nv - robot.task_dim
    assert blocks[0][0] == list(range(nu, robot.nv)) and blocks[0][2] == []
    seen = set(blocks[0][1])
    for r, c, coupled in blocks[1:]:
        assert len(r) == len(c) == 2 and set(coupled) <= seen
        seen |= set(c)


@needs_compiled
def test_a_chain_whose_rows_do_not_split_is_one_block():
    """A 6d loop (rows out of the plane): no planar kernel, the whole J one block."""
    from pathlib import Path

    base = Path(__file__).resolve().parent.parent / "examples" / "data" / "two_rpr_6d"
    robot = pp.ParallelRobot.from_urdf(f"{base}.urdf", f"{base}.yaml")
    cc = robot._compiled_chain(robot._data)
    blocks = cc.motion_blocks(*_args(robot))
    assert len(blocks) == 1 and blocks[0][0] == blocks[0][1] == list(range(robot.nv))


@needs_compiled
@pytest.mark.parametrize("kind", KINDS)
def test_the_pass_equals_the_python_path(kind):
    """The table of a run (``tabulate(check=True, path_stride=...)``) against the reference
    loop of the Python path, and its path samples against check_path's margins,
    determinants and configurations."""
    robot, ref = pp.load_robot(kind), pp.load_robot(kind)
    ref._data.compiled = False
    t, X, Xd, Xdd = _demo(robot, 1201)
    got = robot._checked_motion(t, X, Xd, Xdd, robot._modes(None), 7)
    want = ref.joint_motion(t, X, Xd, Xdd, check=True)
    for a, b in zip(got[:3], want, strict=True):
        assert np.isfinite(a).all() and _rel(a, b) <= TOL
    ps = got[3]
    assert isinstance(ps, motion.PathSamples)
    np.testing.assert_array_equal(ps.rows, np.arange(0, 1201, 7))
    chk = ref.check_path(X[ps.rows], t[ps.rows])
    det, par, ser = maps._path_margins(ref, ps.Q)
    assert np.abs(ps.parallel - chk.parallel).max() <= TOL
    assert np.abs(ps.serial - chk.serial).max() <= TOL
    assert np.abs(ps.parallel - par).max() <= TOL and np.abs(ps.det - det).max() <= TOL
    Qc = maps._path_configurations(ref, X[ps.rows], robot._modes(None))
    d = ps.Q - Qc
    rev = list(robot._revolute_indices)
    d[:, rev] = _wrapped(d[:, rev])
    assert np.abs(d).max() <= 1e-12


@needs_compiled
@pytest.mark.parametrize("kind", KINDS)
def test_a_runs_path_check_is_check_paths(kind):
    """The record of a run: its path check from the pass's samples equals
    :meth:`planar_pm.ParallelRobot.check_path` on the same samples (margins to
    1e-12, their times, the modes), and the table the run tracked is the plain
    tabulation's."""
    robot = pp.load_robot(kind)
    d = robot.defaults
    plant = pp.Plant(robot, friction=pp.Friction(*d.friction))
    calls = []
    real = robot.check_path
    robot.check_path = lambda *a, **k: calls.append(1) or real(*a, **k)
    res = pp.simulate(plant, pp.CTC(robot), d.demo, duration=1.2, X0=d.start)
    del robot.check_path
    assert not calls  # the pass's samples, not check_path
    info = res.meta["path_check"]
    n = int(round(1.2 / 1e-3)) + 1
    stride = simulation._path_stride(n)
    t = 1e-3 * np.arange(n)
    X = d.demo.position(t)
    chk = robot.check_path(X[::stride], t[::stride], pp.JointReference(robot, d.demo).modes)
    par, _ = chk.worst("parallel")
    ser, _ = chk.worst("serial")
    assert abs(info["parallel_min"] - par) <= TOL and abs(info["serial_min"] - ser) <= TOL
    for key, values in (("parallel_min_t", chk.parallel), ("serial_min_t", chk.serial)):
        k = int(np.argmin(np.abs(chk.times - info[key])))  # a minimum there (ties: any)
        assert abs(chk.times[k] - info[key]) < 1e-9 and values[k] <= values.min() + TOL
    assert info["samples"] == len(chk.times) and info["ok"] == chk.ok
    assert info["stays_in_mode"] == chk.stays_in_mode
    assert info["assembly_mode"] == chk.start_mode
    assert info["assembly_modes"] == chk.n_assembly_modes
    tab = pp.JointReference(robot, d.demo).tabulate(t, check=True)
    np.testing.assert_allclose(res.q_ref, tab.q, rtol=0, atol=TOL * np.abs(tab.q).max())
    np.testing.assert_allclose(res.qdd_ref, tab.qdd, rtol=0, atol=TOL * np.abs(tab.qdd).max())


@needs_compiled
@pytest.mark.parametrize(
    ("kind", "line", "match"),
    [
        ("3-RPR", ((0.0, 0.0, 0.6), (0.0, 0.0, 0.0)), r"parallel singularity"),
        ("3-RPR", ((0.0, 0.0, np.pi / 2), (0.6, 0.0, np.pi / 2)), r"unreachable: leg \d"),
        ("five-bar", ((0.125, 0.30), (0.125, 0.50)), r"serial singularity"),
        ("five-bar", ((0.125, 0.30), (0.125, 0.90)), r"reference path fails at t = 0\.\d+ s"),
        ("3-RRR", ((0.5, 0.3, 0.0), (2.0, 0.3, 0.0)), r"leg 2: serial"),
        ("3-RRR", ((0.5, 0.3, -0.7), (0.5, 0.3, -0.45)), r"parallel singularity"),
    ],
)
def test_a_runs_table_fails_as_the_python_path(kind, line, match):
    """A path out of reach or too near a singularity: the run's table (the pass, or its
    fallback where it refuses a sample) raises the Python path's error, to the bit."""
    robot, ref = pp.load_robot(kind), pp.load_robot(kind)
    ref._data.compiled = False
    start, end = (np.array(p, dtype=float) for p in line)
    if kind == "3-RPR":
        x, y, _ = robot.params.home
        start[:2] += (x, y)
        end[:2] += (x, y)
    path = pp.Line(start=tuple(start), end=tuple(end), duration=1.0)
    t = 1e-3 * np.arange(1001)
    errors = []
    for r in (robot, ref):
        with pytest.raises(pp.ReferencePathError, match=match) as info:
            pp.JointReference(r, path).tabulate(t, check=True, path_stride=3)
        errors.append(info.value)
    a, b = errors
    assert str(a) == str(b) and a.t == b.t
    np.testing.assert_array_equal(a.pose, b.pose)


@needs_compiled
def test_the_gram_margins_are_the_svds():
    """The stride samples' exact margins (the scaled Gram matrices' eigenvalues) against
    numpy's SVD of the Python path's matrices, on every kind's demo path."""
    for kind in KINDS:
        robot = pp.load_robot(kind)
        cc = robot._compiled_chain(robot._data)
        t, X, Xd, Xdd = _demo(robot, 301)
        prog = np.asarray(robot._pose_program(robot._modes(None)), dtype=float)
        rev = [int(i) for i in robot._revolute_indices]
        Q, _, _, margins, _, status = cc.reference_batch(
            X, Xd, Xdd, prog, *_args(robot), True, rev, SINGULAR_THRESHOLD, 1, 2
        )
        assert not status.any()
        d = robot.create_data().pin
        mats = [motion._sample_matrices(robot, d, q) for q in Q]
        par = inverse_condition_batch(np.array([m[0] for m in mats]))
        ser = inverse_condition_batch(np.array([m[1] for m in mats]))
        assert np.abs(margins[:, 0] - par).max() <= TOL
        assert np.abs(margins[:, 1] - ser).max() <= TOL


def test_a_reference_subclass_keeps_its_own_tabulation():
    """A JointReference subclass with its own ``tabulate(times, *, check)``: a run calls it
    as it is written (no path samples), and its path check is check_path's."""
    robot = pp.load_robot(next(iter(KINDS)))
    d = robot.defaults

    class Mine(pp.JointReference):
        calls = 0

        def tabulate(self, times, *, check=False):
            Mine.calls += 1
            return super().tabulate(times, check=check)

    res = pp.simulate(
        pp.Plant(robot), pp.CTC(robot), Mine(robot, d.demo), duration=0.05, X0=d.start
    )
    assert Mine.calls == 1 and res.meta["path_check"]["ok"]
