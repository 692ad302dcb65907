"""The paper's 20 s CTC run, side by side: MuJoCo from Python against the library's plant.

Run: ``python benchmarks/bench_mujoco.py [--duration 20] [--repeat 3] [--quick]``
(needs the ``bench`` extra, ``mujoco==3.17.0``). The MuJoCo model is the
library's MJCF export of the 3-RRR (:meth:`planar_pm.ParallelRobot.mjcf_text`,
through ``mujoco_3rrr.py``: the library's open chain, the three loops closed
by ``<connect>`` equalities, 1 ms RK4), checked first to be the same robot:

* accuracy: MuJoCo's actuated accelerations (``mj_forward``) against the
  library's ``State.forward_dynamics`` and ``pin.constraintDynamics`` at
  seeded assembled states, frictionless; and the tracking error of the same
  CTC run (same controller, same reference, same start) in MuJoCo and on the
  library's plant, friction off in both, then with the paper's friction
  (MuJoCo: joint damping 0.4 + frictionloss 0.5, the plant: eq. 63's
  ``0.5 sgn + 0.4 qd``; close, not identical).
* speed, medians over ``--repeat`` runs of ``--duration`` s at 1 kHz:
  (a) a lean MuJoCo loop with no controller (constant torque on the motors,
  ``mj_step`` only); (b) the MuJoCo loop with the library's CTC in Python
  (read ``q_a``, ``qd_a`` from ``qpos``/``qvel``, ``controller.step`` with the
  reference sample as :func:`planar_pm.simulate` does, write ``ctrl``,
  ``mj_step``, keep ``q_a`` and ``tau``); (c) the library's own
  :func:`planar_pm.simulate` of the paper preset (as ``bench_simulation.py``:
  plant with eq. 63's friction); (d) one ``pin.constraintDynamics`` call (the
  reference unit) and one ``mj_step``. (a) and (b) with the paper's friction
  in the model; Euler and implicitfast beside RK4.

Prints a markdown table, writes ``results/mujoco.json`` and the table into
``benchmarks/README.md`` (between the ``bench_mujoco`` markers).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import mujoco_3rrr as mj3  # noqa: E402
from _common import machine, markdown_table, median_us, print_hot_path, write_json  # noqa: E402

import planar_pm as pp  # noqa: E402
from planar_pm.app import experiments  # noqa: E402

HERE = Path(__file__).resolve().parent
DT = 1e-3


def mujoco_ctc(m, robot: pp.ParallelRobot, p, duration: float, residual: bool = False) -> dict:
    """The CTC run of preset ``p`` on MuJoCo model ``m``: the loop of :func:`planar_pm.simulate`.

    Setup as ``simulate`` (reference tabulated and checked, start assembled
    by the library at ``p.X0`` in the reference's working mode, controller
    reset and told the start configuration); the loop alone is timed. With
    ``residual`` (not timed), also the largest loop-closure violation MuJoCo
    saw (its equality rows' ``efc_pos``) [m].
    """
    ctl = experiments.make_controller("ctc", robot, DT)
    reference = pp.JointReference(robot, p.trajectory)
    n = int(round(duration / DT))
    table = reference.tabulate(DT * np.arange(n + 1), check=True)
    start = pp.Plant(robot)
    start.reset(p.X0, None, reference.modes)
    d = mujoco.MjData(m)
    mj3.set_state(m, d, start.q, start.v)
    ctl.reset()
    ctl.initialize(start.q.copy())
    ia = robot.active_index
    q_rec = np.empty((n + 1, robot.n_active))
    tau_rec = np.empty((n + 1, robot.n_active))
    qpos, qvel, ctrl, step, sample = d.qpos, d.qvel, d.ctrl, mujoco.mj_step, table.sample
    eq = None
    worst = 0.0
    if residual:
        mujoco.mj_forward(m, d)
        eq = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    t0 = time.perf_counter()
    for k in range(n + 1):
        if eq is not None:
            worst = max(worst, float(np.abs(d.efc_pos[eq]).max()))
        q_a, qd_a = qpos[ia], qvel[ia]
        tau = ctl.step(k * DT, q_a, qd_a, sample(k))
        q_rec[k] = q_a
        tau_rec[k] = tau
        if k < n:
            ctrl[:] = tau
            step(m, d)
    wall = time.perf_counter() - t0
    return {"wall": wall, "e": table.q - q_rec, "tau": tau_rec, "q_a": q_rec, "residual": worst}


def lean_loop(m, q0: np.ndarray, duration: float, tau: np.ndarray) -> float:
    """(a): constant ``tau`` on the motors, ``mj_step`` ``duration / dt`` times; the wall time."""
    d = mujoco.MjData(m)
    mj3.set_state(m, d, q0, np.zeros(m.nv))
    n = int(round(duration / DT))
    ctrl, step = d.ctrl, mujoco.mj_step
    t0 = time.perf_counter()
    for _ in range(n):
        ctrl[:] = tau
        step(m, d)
    return time.perf_counter() - t0


def library_ctc(
    robot: pp.ParallelRobot, p, duration: float, friction: pp.Friction, engine: str = "auto"
) -> tuple:
    """(c): :func:`planar_pm.simulate` as ``bench_simulation.py``, on the plant's ``engine``.

    Returns ``(wall of the call, wall of its loop, result)``.
    """
    ctl = experiments.make_controller("ctc", robot, DT)
    plant = pp.Plant(robot, friction=friction, engine=engine)
    t0 = time.perf_counter()
    res = pp.simulate(plant, ctl, p.trajectory, duration, X0=p.X0, progress=False)
    return time.perf_counter() - t0, float(res.meta["wall_time"]), res


def tracking(e: np.ndarray) -> dict[str, float]:
    """Max and RMS of the joint tracking errors [rad], all joints."""
    return {"max": float(np.abs(e).max()), "rms": float(np.sqrt(np.mean(e**2)))}


def main() -> None:
    print_hot_path()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds per run")
    parser.add_argument("--repeat", type=int, default=3, help="runs per case (median)")
    parser.add_argument("--states", type=int, default=50, help="states of the accuracy check")
    parser.add_argument("--quick", action="store_true", help="0.05 s, 1 repeat, 3 states")
    parser.add_argument("--no-readme", action="store_true", help="do not update README.md")
    args = parser.parse_args()
    if args.quick:
        args.duration, args.repeat, args.states = 0.05, 1, 3
    robot = pp.RRR3Robot.paper()
    p = experiments.preset("paper")
    fr = p.friction
    T, reps = args.duration, args.repeat

    # -- the same robot? accelerations at assembled states (frictionless) -------------
    states = mj3.random_states(robot, args.states)
    m_free, _ = mj3.build(robot)
    acc = mj3.acceleration_errors(m_free, robot, states)
    scan = {}
    for dimp in (0.99, 0.999):  # the error follows MuJoCo's regularisation (1 - d) / d
        m_d, _ = mj3.build(robot, solimp=(dimp, dimp, 0.001))
        scan[str(dimp)] = mj3.acceleration_errors(m_d, robot, states)["vs_forward_dynamics"]
    scan[str(mj3.SOLIMP[0])] = acc["vs_forward_dynamics"]
    acc["extrapolated_to_hard"] = mj3.extrapolated_error(robot, states)

    # -- the same run? CTC tracking, MuJoCo vs the plant ------------------------------
    track = {}
    for label, friction in (("friction off", None), ("paper friction", fr)):
        m_f, _ = mj3.build(robot, friction=friction)
        run_mj = mujoco_ctc(m_f, robot, p, T, residual=True)
        _, _, res = library_ctc(robot, p, T, friction or pp.Friction.none())
        e_lib = res.e
        track[label] = {
            "mujoco": tracking(run_mj["e"]),
            "library": tracking(e_lib),
            "max_q_a_difference_rad": float(np.abs(run_mj["q_a"] - res.q_a).max()),
            "max_q_a_difference_rad_pinocchio_engine": float(
                np.abs(
                    run_mj["q_a"]
                    - library_ctc(robot, p, T, friction or pp.Friction.none(), "pinocchio")[2].q_a
                ).max()
            ),
            "max_tau_difference_Nm": float(np.abs(run_mj["tau"] - res.tau).max()),
            "mujoco_max_loop_residual_m": run_mj["residual"],
            "library_max_loop_residual_m": float(res.residual.max()),
        }

    # -- speed ------------------------------------------------------------------------
    models = {
        integ: mj3.build(robot, friction=fr, integrator=integ)[0]
        for integ in ("RK4", "Euler", "implicitfast")
    }
    start = pp.Plant(robot)
    start.reset(p.X0)
    tau_c = np.array([0.8, -0.6, 0.7])  # above the 0.5 N m Coulomb level: it moves
    walls: dict[str, list[float]] = {}
    for _ in range(reps):  # interleaved, so that the machine's load hits all alike
        for integ, m in models.items():
            walls.setdefault(f"a_{integ}", []).append(lean_loop(m, start.q, T, tau_c))
            walls.setdefault(f"b_{integ}", []).append(mujoco_ctc(m, robot, p, T)["wall"])
        call, loop, _ = library_ctc(robot, p, T, fr)
        walls.setdefault("c_call", []).append(call)
        walls.setdefault("c_loop", []).append(loop)
    med = {k: statistics.median(v) for k, v in walls.items()}
    n = int(round(T / DT))
    cd = pp.ConstrainedDynamics(robot)
    q, v, tau = states[0]
    tau_full = robot.actuated_vector(tau)
    cd_us = median_us(lambda: cd(q, v, tau_full))
    d_rk4 = mujoco.MjData(models["RK4"])
    mj3.set_state(models["RK4"], d_rk4, q, v)
    step_us = {}
    for integ, m in models.items():
        d1 = mujoco.MjData(m)
        mj3.set_state(m, d1, q, v)
        step_us[integ] = median_us(lambda m=m, d1=d1: mujoco.mj_step(m, d1))
    fwd_us = median_us(lambda: mujoco.mj_forward(models["RK4"], d_rk4))
    plant = pp.Plant(robot, friction=fr)
    plant.reset(p.X0)
    tau_p = np.array([0.3, -0.2, 0.1])
    plant_us = median_us(lambda: plant.step(tau_p, DT))
    ctl = experiments.make_controller("ctc", robot, DT)
    ctl.initialize(plant.q.copy())
    sample = pp.JointReference(robot, p.trajectory)(0.0)
    q_a0, qd_a0 = plant.measure()
    ctl_us = median_us(lambda: ctl.step(0.0, q_a0, qd_a0, sample))

    def rtf(key: str) -> float:
        return T / med[key]

    rows = [
        [
            "(a) MuJoCo lean loop, constant torque, RK4",
            f"{med['a_RK4']:.3f}",
            f"{rtf('a_RK4'):.1f}x",
            f"{1e6 * med['a_RK4'] / n:.0f}",
            f"{rtf('a_RK4') / rtf('c_loop'):.2f}",
        ],
        [
            "(b) MuJoCo + the library's CTC in Python, RK4",
            f"{med['b_RK4']:.3f}",
            f"{rtf('b_RK4'):.1f}x",
            f"{1e6 * med['b_RK4'] / (n + 1):.0f}",
            f"{rtf('b_RK4') / rtf('c_loop'):.2f}",
        ],
        [
            "(c) planar_pm.simulate, CTC, the paper preset (loop)",
            f"{med['c_loop']:.3f}",
            f"{rtf('c_loop'):.1f}x",
            f"{1e6 * med['c_loop'] / (n + 1):.0f}",
            "1.00",
        ],
        [
            "(c) same, the whole call (tabulation, path check, record)",
            f"{med['c_call']:.3f}",
            f"{rtf('c_call'):.1f}x",
            f"{1e6 * med['c_call'] / (n + 1):.0f}",
            f"{rtf('c_call') / rtf('c_loop'):.2f}",
        ],
    ]
    for integ in ("Euler", "implicitfast"):
        for key, what in (("a", "lean loop"), ("b", "+ CTC")):
            k = f"{key}_{integ}"
            rows.append(
                [
                    f"({key}) MuJoCo {what}, {integ}",
                    f"{med[k]:.3f}",
                    f"{rtf(k):.1f}x",
                    f"{1e6 * med[k] / n:.0f}",
                    f"{rtf(k) / rtf('c_loop'):.2f}",
                ]
            )
    info = machine()
    table = markdown_table(
        [
            f"{T:g} s at 1 kHz",
            "wall [s]",
            "real-time factor",
            "us per 1 ms period",
            "real-time factor / (c) loop's",
        ],
        rows,
    )
    tf, tp = track["friction off"], track["paper friction"]
    summary = (
        f"Median of {reps}; {info['cpu']} ({info['cores']} cores), Python {info['python']}, "
        f"pin {info['pin']}, mujoco {mujoco.__version__}; planar_pm hot path: "
        f"{info['hot_path']}.\n"
        f"Reference unit: pin.constraintDynamics {cd_us:.1f} us; one mj_step {step_us['RK4']:.1f} "
        f"us RK4 ({step_us['RK4'] / cd_us:.1f}x), {step_us['Euler']:.1f} us Euler, "
        f"{step_us['implicitfast']:.1f} us implicitfast; mj_forward {fwd_us:.1f} us. "
        f"(b) / (a): {med['b_RK4'] / med['a_RK4']:.1f}x the time. The library's plant step "
        f"{plant_us:.1f} us ({plant_us / cd_us:.1f}x), CTC step {ctl_us:.1f} us.\n"
        f"Same robot: MuJoCo's qdd_a vs the library's at {len(states)} assembled states, max "
        f"rel. error {acc['vs_forward_dynamics']:.1e} (constraint softness: "
        f"{scan['0.99']:.1e} / {scan['0.999']:.1e} / {acc['vs_forward_dynamics']:.1e} at "
        f"solimp d = 0.99 / 0.999 / 0.9999; extrapolated to d = 1: "
        f"{acc['extrapolated_to_hard']:.0e}). CTC, {T:g} s, joint error max / RMS, MuJoCo vs "
        f"library: friction off {1e3 * tf['mujoco']['max']:.3f} / {1e3 * tf['mujoco']['rms']:.3f}"
        f" vs {1e3 * tf['library']['max']:.3f} / {1e3 * tf['library']['rms']:.3f} mrad (q_a "
        f"apart by at most {tf['max_q_a_difference_rad']:.1e} rad, MuJoCo's loops closed to "
        f"{tf['mujoco_max_loop_residual_m']:.0e} m); paper friction "
        f"{1e3 * tp['mujoco']['max']:.3f} / {1e3 * tp['mujoco']['rms']:.3f} vs "
        f"{1e3 * tp['library']['max']:.3f} / {1e3 * tp['library']['rms']:.3f} mrad (q_a apart "
        f"by at most {tp['max_q_a_difference_rad']:.1e} rad: frictionloss is not eq. 63's sgn)."
    )
    print(f"MuJoCo vs planar_pm, the paper's CTC run, {info['cpu']} ({info['cores']} cores)\n")
    print(table)
    print()
    print(summary)
    path = write_json(
        "mujoco",
        {
            "machine": info,
            "mujoco": mujoco.__version__,
            "duration_s": T,
            "repeat": reps,
            "wall_s": walls,
            "median_wall_s": med,
            "real_time_factor": {k: T / v for k, v in med.items()},
            "constraint_dynamics_us": cd_us,
            "mj_step_us": step_us,
            "mj_forward_us": fwd_us,
            "plant_step_us": plant_us,
            "controller_step_us": ctl_us,
            "accuracy": {
                "states": len(states),
                **acc,
                "solimp_scan": scan,
                "solref": list(mj3.SOLREF),
                "solimp": list(mj3.SOLIMP),
            },
            "tracking": track,
        },
    )
    print(f"\nsaved {path}")
    if not args.no_readme:
        readme = HERE / "README.md"
        text = readme.read_text()
        begin, end = "<!-- bench_mujoco:begin -->", "<!-- bench_mujoco:end -->"
        if begin in text and end in text:
            head, rest = text.split(begin, 1)
            _, tail = rest.split(end, 1)
            readme.write_text(f"{head}{begin}\n{table}\n\n{summary}\n{end}{tail}")
            print(f"updated {readme}")


if __name__ == "__main__":
    main()
