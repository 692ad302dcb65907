"""Simulation speed: real-time factor of a 20 s run, cost per plant and controller step.

Run: ``python benchmarks/bench_simulation.py [--duration 20]``. For each of
CTC, SCTC and ASCTC at 1 kHz on the closed-chain plant (the paper preset:
friction of eq. 63), prints the wall time and real-time factor of the run,
the median cost of one plant step (RK4, four ``constraintDynamics`` calls)
and of one controller step, next to ``pin.constraintDynamics`` alone in the
same process; and the error of the 1 ms plant step against a 10x finer one.
Saves ``results/simulation.json``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, markdown_table, median_us, print_hot_path, write_json  # noqa: E402

import planar_pm as pp  # noqa: E402
from planar_pm.app import experiments  # noqa: E402


def main() -> None:
    print_hot_path()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0)
    args = parser.parse_args()
    robot = pp.RRR3Robot.paper()
    p = experiments.preset("paper")
    rows, record = [], {}

    # reference: one constrained-dynamics evaluation (constraintDynamics with the friction
    # law in Python: the pinocchio engine's acceleration), and one plant step (the default
    # engine, the planar kernel)
    ref_plant = pp.Plant(robot, friction=p.friction, engine="pinocchio")
    ref_plant.reset(p.X0)
    tau = np.array([0.3, -0.2, 0.1])
    cd_us = median_us(lambda: ref_plant.acceleration(ref_plant.q, ref_plant.v, tau, 0.0))
    plant = pp.Plant(robot, friction=p.friction)
    plant.reset(p.X0)
    step_us = median_us(lambda: plant.step(tau, 1e-3))
    ref = pp.JointReference(robot, p.trajectory)
    sample = ref(0.0)
    for name in ("ctc", "sctc", "asctc"):
        ctl = experiments.make_controller(name, robot, 1e-3)
        plant = pp.Plant(robot, friction=p.friction)
        t0 = time.perf_counter()
        res = pp.simulate(plant, ctl, p.trajectory, args.duration, X0=p.X0, progress=False)
        wall = time.perf_counter() - t0
        ctl.reset()
        q_a, qd_a = plant.measure()
        ctl_us = median_us(lambda: ctl.step(0.0, q_a, qd_a, sample))
        n = len(res) - 1
        rows.append(
            [
                name.upper(),
                f"{wall:.2f}",
                f"{args.duration / wall:.1f}x",
                f"{1e6 * wall / n:.0f}",
                f"{ctl_us:.0f}",
                f"{step_us:.0f}",
            ]
        )
        record[name] = {
            "wall_s": wall,
            "rtf": args.duration / wall,
            "us_per_period": 1e6 * wall / n,
            "controller_step_us": ctl_us,
            "residual_max": float(res.residual.max()),
        }

    # accuracy of the 1 ms plant step: CTC on the paper preset, vs 0.1 ms
    short = 2.0
    runs = {}
    for h in (1e-3, 1e-4):
        plant = pp.Plant(robot, friction=pp.Friction.authors())
        runs[h] = pp.simulate(plant, pp.CTC(robot), p.trajectory, short, X0=p.X0, sim_dt=h)
    err = float(np.abs(runs[1e-3].q_a - runs[1e-4].q_a).max())
    plant = pp.Plant(robot, friction=p.friction)
    runs_exact = {}
    for h in (1e-3, 1e-4):
        plant = pp.Plant(robot, friction=p.friction)
        runs_exact[h] = pp.simulate(plant, pp.CTC(robot), p.trajectory, short, X0=p.X0, sim_dt=h)
    err_sign = float(np.abs(runs_exact[1e-3].q_a - runs_exact[1e-4].q_a).max())

    info = machine()
    table = markdown_table(
        [
            "controller",
            f"wall for {args.duration:g} s [s]",
            "real-time factor",
            "us per 1 ms period",
            "controller step [us]",
            "plant step [us]",
        ],
        rows,
    )
    print(f"planar_pm simulation, {info['cpu']} ({info['cores']} cores), pin {info['pin']}\n")
    print(table)
    print(
        f"\nreference: pin.constraintDynamics with friction {cd_us:.1f} us; a plant step is "
        f"{step_us / cd_us:.1f}x that (four RK4 stages, residual check)."
    )
    print(
        f"plant step 1 ms vs 0.1 ms, CTC, {short:g} s: max |q_a difference| = {err:.2e} rad with "
        f"the authors' smoothed friction, {err_sign:.2e} rad with the exact sign of eq. 63."
    )
    path = write_json(
        "simulation",
        {
            "machine": info,
            "runs": record,
            "constraint_dynamics_us": cd_us,
            "plant_step_us": step_us,
            "step_error_smooth_rad": err,
            "step_error_sign_rad": err_sign,
        },
    )
    print(f"saved {path}")


if __name__ == "__main__":
    main()
