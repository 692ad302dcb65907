"""The closed chain's derivatives in actuated coordinates, beside Pinocchio's full-coordinate ones.

Run: ``python benchmarks/bench_derivatives.py [--states N]``. Per kind, on
seeded assembled states near its demo start (the configuration of 1 ms
before as ``q_guess``, as a controller or an optimiser stepping along a
trajectory passes it):

* ``pin.constraintDynamics`` of the closed chain (the unit of every ratio);
* the same plus ``pin.computeConstraintDynamicsDerivatives`` (the issue's
  goal: the compiled ``forward_dynamics_derivatives`` at most this);
* ``forward_dynamics_derivatives`` and ``inverse_dynamics_derivatives``,
  compiled and on the Python path (the reference);
* ``forward_dynamics_derivatives_batch`` over ``--batch`` rows (the states
  cycled, each with its own ``q_guess``), per state, on 1 and on 2 threads.

Medians of per-call means; ratios in the same run. Prints a markdown table
and writes ``results/derivatives.json``.
"""

from __future__ import annotations

import argparse
import sys
from itertools import cycle
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, markdown_table, median_us, print_hot_path, write_json  # noqa: E402

import planar_pm as pp  # noqa: E402

DT = 1e-3


def bench_kind(name: str, n: int, n_batch: int) -> dict:
    robot = pp.load_robot(name)
    ia = robot.active_index
    cd = pp.ConstrainedDynamics(robot)
    rng = np.random.default_rng(2027)
    X0 = np.array(robot.defaults.start)
    q0 = robot.pose_configuration(X0)
    rows = []
    for _ in range(n):
        q = robot.full_configuration(q0[ia] + rng.normal(0, 0.02, robot.n_active), q_guess=q0)
        qd = rng.normal(0, 0.3, robot.n_active)
        qp = robot.full_configuration(q[ia] - DT * qd, q_guess=q)
        tau = robot.inverse_dynamics(q[ia], qd, rng.normal(size=robot.n_active), q_guess=q)
        v = robot.state_at(q, qd).v
        rows.append((q, qp, qd, tau, v, robot.actuated_vector(tau)))
    data, data_py = robot.create_data(), robot.create_data()
    data_py.compiled = False

    def timed(fn) -> float:
        it = cycle(rows)
        return median_us(lambda: fn(*next(it)))

    def cd_and_derivatives(q, qp, qd, tau, v, tf):
        cd(q, v, tf)
        pin.computeConstraintDynamicsDerivatives(cd.model, cd.data, cd.models, cd.datas, cd.prox)

    picks = [rows[k % n] for k in range(n_batch)]
    QA = np.array([r[0][ia] for r in picks])
    QG = np.array([r[1] for r in picks])
    QD = np.array([r[2] for r in picks])
    TAU = np.array([r[3] for r in picks])

    def batch_per_state(threads: int) -> float:
        return (
            median_us(
                lambda: robot.forward_dynamics_derivatives_batch(
                    QA, QD, TAU, q_guess=QG, data=data, threads=threads
                ),
                repeat=5,
            )
            / n_batch
        )

    t = {
        "constraintDynamics": timed(lambda q, qp, qd, tau, v, tf: cd(q, v, tf)),
        "constraintDynamics_and_derivatives": timed(cd_and_derivatives),
        "forward_derivatives": timed(
            lambda q, qp, qd, tau, v, tf: robot.forward_dynamics_derivatives(
                q[ia], qd, tau, q_guess=qp, data=data
            )
        ),
        "forward_derivatives_python": timed(
            lambda q, qp, qd, tau, v, tf: robot.forward_dynamics_derivatives(
                q[ia], qd, tau, q_guess=qp, data=data_py
            )
        ),
        "inverse_derivatives": timed(
            lambda q, qp, qd, tau, v, tf: robot.inverse_dynamics_derivatives(
                q[ia], qd, tau, q_guess=qp, data=data
            )
        ),
        "inverse_derivatives_python": timed(
            lambda q, qp, qd, tau, v, tf: robot.inverse_dynamics_derivatives(
                q[ia], qd, tau, q_guess=qp, data=data_py
            )
        ),
        "forward_derivatives_batch_1": batch_per_state(1),
        "forward_derivatives_batch_2": batch_per_state(2),
    }
    return {"kind": name, "states": n, "batch": n_batch, "us": t}


LABELS = [
    ("constraintDynamics", "pin.constraintDynamics (the unit)"),
    ("constraintDynamics_and_derivatives", "+ computeConstraintDynamicsDerivatives (the goal)"),
    ("forward_derivatives", "forward_dynamics_derivatives (FK from 1 ms before), compiled"),
    ("forward_derivatives_python", "same, Python path (the reference)"),
    ("inverse_derivatives", "inverse_dynamics_derivatives, compiled"),
    ("inverse_derivatives_python", "same, Python path"),
    ("forward_derivatives_batch_1", "forward_dynamics_derivatives_batch, per state, 1 thread"),
    ("forward_derivatives_batch_2", "same, 2 threads"),
]


def main() -> None:
    print_hot_path()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=50, help="random states (default 50)")
    parser.add_argument("--batch", type=int, default=2000, help="rows of a batch (default 2000)")
    args = parser.parse_args()
    results = [bench_kind(k, args.states, args.batch) for k in pp.robots.KINDS]
    header = ["operation", *[r["kind"] + " [us]" for r in results], "vs constraintDynamics"]
    rows = []
    for key, label in LABELS:
        cells = [f"{r['us'][key]:.1f}" for r in results]
        ratios = " / ".join(f"{r['us'][key] / r['us']['constraintDynamics']:.1f}x" for r in results)
        rows.append([label, *cells, ratios])
    print(markdown_table(header, rows))
    m = machine()
    print(
        f"{args.states} states per kind, batches of {args.batch}; {m['cpu']}, pin {m['pin']}, "
        f"numpy {m['numpy']}."
    )
    path = write_json("derivatives", {"machine": m, "kinds": results})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
