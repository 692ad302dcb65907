"""The closed loop in C++ (``csrc/closed_loop.hpp``) and the plant on the planar kernel.

The built-in controllers' compiled laws against their Python classes (the
reference: the same loop with the controller's own ``step`` called each
period), on every kind; the plant's two engines against each other at every
state of a run; :func:`planar_pm.simulate_many` against single runs; a law's
failure handed to the Python controller; Ctrl-C; the study's batches.
"""

from __future__ import annotations

import signal

import numpy as np
import pytest

import planar_pm as pp
from planar_pm import study as st
from planar_pm.core import compiled
from planar_pm.sim import simulation

needs_compiled = pytest.mark.skipif(compiled.BACKEND != "compiled", reason="no compiled core")
pytestmark = needs_compiled

KINDS = ("3-RRR", "3-RPR", "five-bar")
LAWS = ("ctc", "sctc", "asctc", "lqr", "slotine_li")
TOL = 1e-12


def make(kind: str, name: str, **kw):
    r = pp.load_robot(kind)
    d = r.defaults
    plant = pp.Plant(r, friction=pp.Friction(*d.friction), **kw)
    ctl = pp.control.CONTROLLERS[name](r)
    return r, plant, ctl


def python_steps(ctl):
    """The same controller without its compiled law: the loop calls its step (the reference)."""
    ctl._compiled_law = lambda table: None
    return ctl


def same_record(a: pp.SimResult, b: pp.SimResult, tol: float = TOL) -> None:
    assert len(a) == len(b) and a.status == b.status
    for k in ("t", "q_a", "qd_a", "X", "tau", "tau_applied", "q_ref", "qd_ref", "residual"):
        x, y = getattr(a, k), getattr(b, k)
        scale = max(1.0, float(np.abs(np.nan_to_num(y)).max())) if y.size else 1.0
        assert np.allclose(x, y, rtol=0.0, atol=tol * scale, equal_nan=True), k
    assert list(a.signals) == list(b.signals)
    for k in a.signals:
        scale = max(1.0, float(np.abs(b.signals[k]).max()))
        assert np.abs(a.signals[k] - b.signals[k]).max() <= tol * scale, k


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("name", LAWS)
def test_a_compiled_law_equals_its_python_class(kind, name):
    d = pp.load_robot(kind).defaults
    runs = {}
    for compiled_law in (True, False):
        _, plant, ctl = make(kind, name)
        if not compiled_law:
            python_steps(ctl)
        runs[compiled_law] = (pp.simulate(plant, ctl, d.demo, 0.3, X0=d.start), ctl, plant)
    (a, ca, pa), (b, cb, pb) = runs[True], runs[False]
    assert a.meta["loop"] == "compiled law" and b.meta["loop"] == "compiled"
    same_record(a, b)
    # the controller and the plant are left as their own steps leave them
    for attr in ("_q1", "_q2", "_integral", "theta_hat", "theta", "_e", "_s", "_q", "K"):
        if hasattr(cb, attr) and getattr(cb, attr) is not None:
            assert np.abs(np.asarray(getattr(ca, attr)) - getattr(cb, attr)).max() <= TOL, attr
    if name == "asctc":
        assert np.abs(ca.rbf.weights - cb.rbf.weights).max() <= TOL
    assert np.abs(pa.q - pb.q).max() <= TOL and pa.t == pb.t
    assert np.abs(pa.last_applied - pb.last_applied).max() <= TOL


def test_the_compiled_law_is_only_the_built_in_class():
    class Mine(pp.CTC):
        def step(self, t, q_a, qd_a, ref):
            return super().step(t, q_a, qd_a, ref)

    r = pp.load_robot("five-bar")
    assert pp.CTC(r)._compiled_law(None) is not None
    assert Mine(r)._compiled_law(None) is None  # a subclass: its step runs
    c = pp.CTC(r)
    c.step = c.step  # replaced on the instance
    assert c._compiled_law(None) is None
    lqr = pp.LQR(r, pose=r.home_pose)
    assert lqr._compiled_law(None) is not None  # regulating: no table needed
    assert pp.LQR(r)._compiled_law(None) is None  # tracking without a table: the Python steps


@pytest.mark.parametrize("kind", KINDS)
def test_the_engines_agree_at_every_state_of_a_run(kind):
    """Planar kernel (compiled and its Python reference) = constraintDynamics, 1e-12."""
    r = pp.load_robot(kind)
    d = r.defaults
    plant = pp.Plant(r, friction=pp.Friction(*d.friction), engine="planar")
    ref = pp.Plant(r, friction=pp.Friction(*d.friction), engine="pinocchio")
    assert plant.engine == "planar" and ref.engine == "pinocchio" and plant._stepper.planar
    ctl = pp.CTC(r)
    table = pp.JointReference(r, d.demo).tabulate(1e-3 * np.arange(201))
    plant.reset(d.start)
    ctl.reset()
    ctl.initialize(plant.q)
    rng = np.random.default_rng(3)
    kp, kd = plant.baumgarte
    cc = compiled.closed_chain(r)

    def loads(tau, v):  # the efforts at the joints, friction included
        pairs = zip(plant.frictions, r.active_index)
        return np.array([tau[i] - f.scalar(v[j]) for i, (f, j) in enumerate(pairs)])

    worst = worst_off = 0.0
    for k in range(200):
        q_a, qd_a = plant.measure()
        tau = ctl.step(k * 1e-3, q_a, qd_a, table.sample(k))
        q, v = plant.q, plant.v
        a = ref.acceleration(q, v, tau, 0.0)  # constraintDynamics
        b = plant.acceleration(q, v, tau, 0.0)  # the planar engine's Python reference
        c = np.empty(r.nv)
        assert cc.plant_acceleration(q, v, loads(tau, v), kp, kd, c) == 0  # compiled
        scale = max(1.0, np.abs(a).max())
        worst = max(worst, np.abs(a - b).max() / scale, np.abs(a - c).max() / scale)
        if k % 20 == 0:  # off the manifold: the same Baumgarte pull as Pinocchio's
            qo, vo = q + 1e-6 * rng.standard_normal(r.nq), v + 1e-4 * rng.standard_normal(r.nv)
            a, b = ref.acceleration(qo, vo, tau, 0.0), plant.acceleration(qo, vo, tau, 0.0)
            assert cc.plant_acceleration(qo, vo, loads(tau, vo), kp, kd, c) == 0
            worst_off = max(worst_off, np.abs(a - b).max() / scale, np.abs(a - c).max() / scale)
        plant.step(tau, 1e-3)
    assert worst <= TOL and worst_off <= TOL, (worst, worst_off)
    # and a whole run on each engine gives the same record
    runs = []
    for engine in ("planar", "pinocchio"):
        p = pp.Plant(r, friction=pp.Friction(*d.friction), engine=engine)
        runs.append(pp.simulate(p, pp.CTC(r), d.demo, 0.5, X0=d.start))
    same_record(*runs, tol=1e-10)


def test_G_u_in_the_arrow_form_solves_as_numpy_and_refuses_a_parallel_singularity():
    """The 3-RRR's and 3-RPR's G_u are factored in the arrow form (three loops of two
    rows, one column of their own each, three shared), the five-bar's densely. Near a
    parallel singularity of the 3-RPR the compiled plant still equals constraintDynamics;
    at it (det G_u changes sign there) it refuses, as the dense LU does."""
    assert {k: compiled.closed_chain(pp.load_robot(k)).gu_arrow for k in KINDS} == {
        "3-RRR": True,
        "3-RPR": True,
        "five-bar": False,
    }
    r = pp.load_robot("3-RPR")
    cc = compiled.closed_chain(r)
    ref = pp.Plant(r, friction=pp.Friction.none(), engine="pinocchio")
    x, y, _ = r.params.home

    def at(phi):  # phi = 0 at home: the platform's parallel singularity
        return r.pose_configuration([x, y, phi], check=False)

    dets = [np.linalg.det(r.closure_jacobian(at(p))[:, r.dependent_index]) for p in (-1e-3, 1e-3)]
    assert dets[0] * dets[1] < 0
    v = np.zeros(r.nv)
    tau = np.array([1.0, -0.5, 0.2])
    out = np.empty(r.nv)
    for dphi, worst in ((1e-2, TOL), (1e-4, 1e3 * TOL)):  # the conditioning: about 1 / dphi
        q = at(dphi)
        assert cc.plant_acceleration(q, v, tau, 0.0, 0.0, out) == 0
        a = ref.acceleration(q, v, tau, 0.0)
        assert np.abs(out - a).max() <= worst * max(1.0, np.abs(a).max())
    assert cc.plant_acceleration(at(0.0), v, tau, 0.0, 0.0, out) == compiled.Status.SINGULAR


def test_an_engine_that_does_not_apply_is_refused():
    r = pp.load_robot("five-bar")
    with pytest.raises(pp.InvalidParametersError, match="engine"):
        pp.Plant(r, engine="fast")
    assert pp.Plant(r).engine == "planar"
    assert pp.Plant(r, engine="pinocchio").engine == "pinocchio"


def run_specs(kind="3-RRR", names=("ctc", "sctc", "asctc", "slotine_li", "lqr"), duration=0.4):
    r = pp.load_robot(kind)
    d = r.defaults
    specs = []
    for i, name in enumerate(names):
        plant = pp.Plant(r, friction=pp.Friction(*d.friction))
        kw = {"Kp": 40.0 + 5 * i} if name in ("ctc", "sctc", "asctc") else {}
        ctl = pp.control.CONTROLLERS[name](r, **kw)
        specs.append(
            dict(plant=plant, controller=ctl, reference=d.demo, duration=duration, X0=d.start)
        )
    return specs


@pytest.mark.parametrize("threads", [1, 2])
def test_simulate_many_equals_single_runs(threads):
    singles = [pp.simulate(**s) for s in run_specs()]
    specs = run_specs()
    specs.append({**run_specs(names=("ctc",))[0], "controller": pp.OpenLoop()})  # Python steps
    specs[-1]["reference"] = None
    many = pp.simulate_many(specs, threads=threads)
    assert len(many) == len(specs)
    for a, b in zip(many[:-1], singles):
        same_record(a, b, tol=0.0)  # the very same loop, in another thread
        assert a.meta["loop"] == "compiled law"
    alone = pp.simulate(
        **{**run_specs(names=("ctc",))[0], "controller": pp.OpenLoop(), "reference": None}
    )
    same_record(many[-1], alone, tol=0.0)


def test_simulate_many_tabulates_a_shared_reference_once(monkeypatch):
    """Runs on one robot object and one path share its table (and path check); others not."""
    calls = []
    tabulate = pp.JointReference.tabulate

    def counted(self, times, *, check=False, path_stride=None):
        calls.append(len(times))
        return tabulate(self, times, check=check, path_stride=path_stride)

    monkeypatch.setattr(pp.JointReference, "tabulate", counted)
    specs = run_specs(names=("ctc", "sctc", "asctc"), duration=0.1)
    other = pp.load_robot("3-RRR")  # the same kind, another robot object: its own table
    specs.append({**run_specs(names=("ctc",), duration=0.1)[0], "controller": pp.CTC(other)})
    specs.append({**run_specs(names=("ctc",), duration=0.2)[0]})  # another grid
    many = pp.simulate_many(specs, threads=1)
    assert calls == [101, 101, 201]
    assert many[0].meta["path_check"] == many[1].meta["path_check"]
    assert many[0].meta["path_check"] is not many[1].meta["path_check"]


def test_simulate_many_keeps_each_runs_failure_to_itself():
    specs = run_specs(names=("ctc", "sctc"))
    r = pp.load_robot("3-RRR")
    specs[1]["plant"] = pp.Plant(r, residual_tol=1e-30, project_tol=1.0)  # fails at its first step
    a, b = pp.simulate_many(specs, threads=2)
    assert a.status == "completed" and len(a) == 401
    assert b.status == "failed" and "loop-closure residual" in b.message and len(b) == 1
    again = run_specs(names=("ctc", "sctc"))[1]
    again["plant"] = pp.Plant(r, residual_tol=1e-30, project_tol=1.0)
    with pytest.raises(pp.SimulationError) as info:
        pp.simulate(**again)
    assert str(info.value).endswith(b.message)
    same_record(b, info.value.result, tol=0.0)


def test_simulate_many_refuses_bad_runs():
    specs = run_specs(names=("ctc", "sctc"))
    with pytest.raises(pp.InvalidInputError, match="also run 0's"):
        pp.simulate_many([specs[0], {**specs[1], "plant": specs[0]["plant"]}])
    with pytest.raises(pp.InvalidInputError, match="unknown keys"):
        pp.simulate_many([{**specs[0], "dt": 1e-3}])
    with pytest.raises(pp.InvalidInputError, match="missing"):
        pp.simulate_many([{"plant": specs[0]["plant"]}])
    with pytest.raises(pp.InvalidInputError):
        pp.simulate_many(specs[0])
    with pytest.raises(pp.InvalidParametersError, match="threads"):
        pp.simulate_many(specs, threads=-1)
    assert pp.simulate_many([]) == []


def test_a_period_the_law_cannot_compute_goes_to_the_python_controller():
    """A guess far from closing the loops: the compiled chain hands it over (status FAR),
    the Python path assembles, and the loop goes on in C++: the same record."""
    r = pp.load_robot("3-RRR")
    d = r.defaults
    q = r.pose_configuration(d.start)
    qa, zero, tau, q_out = q[r.active_index], np.zeros(3), np.empty(3), np.empty(r.nq)
    cc = r._compiled_chain(r._data)
    for offset in (0.05, 0.5):  # the compiled chain hands both starts over (status FAR) ...
        status = cc.inverse_dynamics(qa, zero, zero, q + offset, 1e-14, 50, tau, q_out, False)
        assert status == compiled.Status.FAR
    with pytest.raises(pp.AssemblyError):  # ... and from the farther the kind's method fails
        r.inverse_dynamics_and_configuration(qa, zero, zero, q_guess=q + 0.5)

    def run(law: bool, offset: float) -> pp.SimResult:
        plant = pp.Plant(r, friction=pp.Friction(*d.friction))
        ctl = pp.SCTC(r)
        if not law:
            python_steps(ctl)

        def initialize(q0):  # a controller that starts from a guess far from closing
            ctl._q1, ctl._q2 = q + offset, None

        ctl.initialize = initialize
        return pp.simulate(plant, ctl, d.demo, 0.2, X0=d.start)

    a, b = run(True, 0.05), run(False, 0.05)
    assert a.meta["loop"] == "compiled law"
    same_record(a, b)
    # a law that fails for good: the Python controller raises the library's error, the
    # same as the Python steps, with the record up to there
    errors = []
    for law in (True, False):
        with pytest.raises(pp.SimulationError) as info:
            run(law, 0.5)
        errors.append(info.value)
    assert str(errors[0]) == str(errors[1]) and "does not assemble" in str(errors[0])
    assert isinstance(errors[0].__cause__, pp.AssemblyError)
    same_record(errors[0].result, errors[1].result, tol=0.0)


@pytest.mark.parametrize("many", [False, True])
def test_ctrl_c_stops_the_compiled_loop_and_keeps_the_record(many, monkeypatch):
    """A SIGINT-like signal once the loop runs: the C++ loop sees it (PyErr_CheckSignals
    every 1024 periods, or the watching thread every 20 ms) and the record is kept."""

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    started = []

    def soon() -> None:  # once: each tick would push it back
        if not started:
            started.append(signal.setitimer(signal.ITIMER_REAL, 0.05))

    class Bar:  # simulate's progress bar, ticked from the loop: the signal comes then
        def update(self, n):
            soon()

        def close(self):
            pass

    real = compiled.run_many

    def run_many(loops, threads):
        soon()
        return real(loops, threads)

    monkeypatch.setattr(simulation, "_progress", lambda progress, n: Bar())
    monkeypatch.setattr(compiled, "run_many", run_many)
    old = signal.signal(signal.SIGALRM, interrupt)
    try:
        specs = run_specs(names=("ctc", "asctc"), duration=30.0)
        results = pp.simulate_many(specs, threads=2) if many else [pp.simulate(**specs[0])]
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, old)
    for res in results:
        assert res.status == "interrupted", res.message
        assert 1 < len(res) < 30001 and np.isfinite(res.q_a).all()
        assert np.isfinite(res.signals["e" if res.controller == "ctc" else "e_star"]).all()


def test_a_study_batch_gives_the_rows_of_single_runs(tmp_path):
    s = st.Study.from_dict(
        {
            "name": "batch",
            "base": {"preset": "paper", "duration": 0.2},
            "design": {
                "controllers": ["ctc", "asctc", "lqr"],
                "grid": {"trajectory.radius": [0.02, 0.03]},
            },
        }
    )
    runs = st.configs(s)
    batch = st.run_batch(runs)
    one = [st.run_one(run) for run in runs]
    for a, b in zip(batch, one):
        a.pop("wall_time"), b.pop("wall_time")
        assert a == b
    assert [len(t) for t in st.backends.batches(list(range(20)), 2)] == [3] * 6 + [2]
