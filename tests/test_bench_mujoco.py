"""The MuJoCo comparison of ``benchmarks/bench_mujoco.py`` stays a comparison of the same robot.

The MuJoCo model (``benchmarks/mujoco_3rrr.py`` on the library's MJCF export,
the ``bench`` extra) must be the library's 3-RRR: built from its Pinocchio
model, with the same masses and inertias, joints in Pinocchio's order, its accelerations those of
``State.forward_dynamics`` up to MuJoCo's constraint softness; and the
benchmark script must run end to end (tiny duration).

Tolerance of the accelerations: MuJoCo's soft constraints regularise the
constraint forces by ``R = (1 - d) / d * A`` with impedance ``d = 0.9999``
(the highest it allows), so ``qdd_a`` is off by about ``1e-4`` times a factor
of the geometry (2.6 at the worst of 50 states around the start pose). 1e-3
leaves margin for other states and still fails on a wrong model: 0.1 kg
more on the 3.84 kg platform gives 5e-3 to 6e-3. That the whole error is the
softness is checked by its scaling with ``1 - d`` and by extrapolating it
away (to 2e-7 to 3e-7; bound 1e-5, which a 10 g payload, 4e-4, would fail).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import mujoco  # the bench extra: installed by `make install` (pyproject's [bench])
import numpy as np
import pytest

import planar_pm as pp

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"
sys.path.insert(0, str(BENCH))
import mujoco_3rrr as mj3  # noqa: E402

ACC_REL = 1e-3  # MuJoCo's qdd_a vs the library's, d = 0.9999 (see the module docstring)
HARD_REL = 1e-5  # the same extrapolated to d -> 1 (measured 3e-7)


@pytest.fixture(scope="module")
def paper() -> pp.RRR3Robot:
    return pp.RRR3Robot.paper()


@pytest.fixture(scope="module")
def states(paper):
    return mj3.random_states(paper, 6, seed=13)


def test_model_is_the_library_open_chain(paper):
    m, _ = mj3.build(paper)
    p = paper.params
    assert (m.nq, m.nv, m.nu, m.neq) == (9, 9, 3, 3)
    assert m.opt.timestep == 1e-3 and m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert np.allclose(m.opt.gravity, paper.model.gravity.linear)
    mass = {
        mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b): m.body_mass[b] for b in range(m.nbody)
    }
    for i in (1, 2, 3):
        assert mass[f"leg{i}_link1"] == p.m1[i - 1] and mass[f"leg{i}_link2"] == p.m2[i - 1]
    assert mass["platform"] == p.mp
    # the inertia about the plane normal, whatever order MuJoCo's principal axes take
    # (the moving bodies: not the root body "base", welded to the world)
    izz = sorted(float(m.body_inertia[b].max()) for b in range(1, m.nbody) if m.body_dofnum[b])
    assert izz == sorted([*p.I1, *p.I2, p.Ip])
    assert all(m.eq_type[k] == mujoco.mjtEq.mjEQ_CONNECT for k in range(3))
    motors = [int(m.jnt_dofadr[m.actuator_trnid[k, 0]]) for k in range(3)]
    assert motors == list(paper.active_index)


def test_accelerations_match_the_library(paper, states):
    m, _ = mj3.build(paper)
    err = mj3.acceleration_errors(m, paper, states)
    # forward_dynamics = constraintDynamics = the plant's planar engine (the references)
    assert err["library_paths"] < 1e-12
    assert err["mujoco_loop_residual_m"] < 1e-12  # the states are assembled for MuJoCo too
    assert err["vs_forward_dynamics"] < ACC_REL
    assert err["vs_constraint_dynamics"] < ACC_REL
    assert err["vs_planar_engine"] < ACC_REL
    # the error is the softness: ten times less softness, ten times less error ...
    soft, _ = mj3.build(paper, solimp=(0.999, 0.999, 0.001))
    ratio = mj3.acceleration_errors(soft, paper, states)["vs_forward_dynamics"]
    assert 8.0 < ratio / err["vs_forward_dynamics"] < 12.0
    # ... and it extrapolates away
    assert mj3.extrapolated_error(paper, states) < HARD_REL


def test_a_wrong_model_is_caught(states):
    heavier = pp.RRR3Robot.from_params(pp.RRR3Params.paper().with_payload(0.1))
    m, _ = mj3.build(heavier)
    assert mj3.acceleration_errors(m, pp.RRR3Robot.paper(), states)["vs_forward_dynamics"] > ACC_REL


def test_benchmark_script_runs(tmp_path):
    env = {**os.environ, "PLANAR_PM_BENCH_RESULTS": str(tmp_path)}
    res = subprocess.run(
        [sys.executable, str(BENCH / "bench_mujoco.py"), "--quick", "--no-readme"],
        capture_output=True,
        text=True,
        env=env,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    assert "planar_pm hot path:" in res.stdout and "| (b) MuJoCo" in res.stdout
    data = json.loads((tmp_path / "mujoco.json").read_text())
    assert data["mujoco"] == mujoco.__version__ == "3.17.0"
    assert data["accuracy"]["vs_forward_dynamics"] < ACC_REL
    # the same frictionless CTC run in MuJoCo and on the plant
    # (on both of the plant's engines)
    assert data["tracking"]["friction off"]["max_q_a_difference_rad"] < 1e-6
    assert data["tracking"]["friction off"]["max_q_a_difference_rad_pinocchio_engine"] < 1e-6
    assert all(v > 0 for v in data["real_time_factor"].values())
