"""Every shipped robot kind on the generic core, side by side with ``pin.constraintDynamics``.

Run: ``python benchmarks/bench_kinds.py [--states N] [--run-seconds T]``. Per kind,
on the same seeded random states of its workspace (around its demo start):

* ``pin.constraintDynamics`` of the whole closed chain (the reference);
* ``inverse_dynamics`` from ``(q_a, qd_a, qdd_a)``, forward kinematics from
  the configuration one 1 ms control period earlier (as a controller runs);
* the same on an assembled state (:class:`planar_pm.core.State`);
* ``forward_dynamics`` from ``(q_a, qd_a, tau_a)`` (forward kinematics as above);
* ``State.dynamics()`` (``M_a``, ``C_a``, ``g_a``, ``W``, ``Wdot``) on an assembled state;
* forward kinematics alone;
* a closed-loop CTC run on the kind's demo path with its friction: wall time
  and real-time factor.

Accuracy: the largest relative difference of ``qdd_a`` against
``constraintDynamics``. Medians of per-call means over rounds; ratios to the
reference measured in the same run. Prints a markdown table, writes
``results/kinds.json`` and the table into ``benchmarks/README.md``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from itertools import cycle
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, markdown_table, median_us, print_hot_path, write_json  # noqa: E402

import planar_pm as pp  # noqa: E402

HERE = Path(__file__).resolve().parent
DT = 1e-3


def states(robot: pp.ParallelRobot, n: int, seed: int = 2026) -> list[tuple]:
    """``n`` assembled states ``(q, q_prev, qd_a, qdd_a, tau_a)`` near the demo start."""
    rng = np.random.default_rng(seed)
    X0 = np.array(robot.defaults.start)
    out = []
    while len(out) < n:
        X = X0 + rng.uniform(-0.04, 0.04, robot.task_dim)
        if not robot.in_workspace(X):
            continue
        q = robot.pose_configuration(X)
        qd_a = rng.normal(0.0, 0.3, robot.n_active)
        q_prev = robot.full_configuration(q[robot.active_index] - DT * qd_a, q_guess=q)
        out.append(
            (q, q_prev, qd_a, rng.normal(size=robot.n_active), rng.normal(size=robot.n_active))
        )
    return out


def bench_kind(name: str, n: int, run_seconds: float) -> dict:
    robot = pp.load_robot(name)
    data = robot.create_data()
    data_py = robot.create_data()
    data_py.compiled = False  # this user's calls take the Python path (the reference)
    cd = pp.ConstrainedDynamics(robot)
    ss = states(robot, n)
    ia = robot.active_index
    err = 0.0
    for q, _, qd_a, _, tau in ss:
        st = robot.state_at(q, qd_a)
        ref = cd(q, st.v, robot.actuated_vector(tau))[ia]
        err = max(err, float(np.abs(st.forward_dynamics(tau) - ref).max() / np.abs(ref).max()))
    full = [  # the last: the task pose of 1 ms before, the README's guess=X
        (
            q,
            qp,
            robot.state_at(q, qd).v,
            robot.actuated_vector(tau),
            qd,
            qdd,
            tau,
            robot.task_pose(qp),
        )
        for q, qp, qd, qdd, tau in ss
    ]

    def timed(fn) -> float:
        it = cycle(full)
        return median_us(lambda: fn(*next(it)))

    t = {
        "constraintDynamics": timed(lambda q, qp, v, tau_full, *_: cd(q, v, tau_full)),
        "inverse_dynamics": timed(
            lambda q, qp, v, tf, qd, qdd, tau, *_: robot.inverse_dynamics_and_configuration(
                q[ia], qd, qdd, q_guess=qp, data=data
            )
        ),
        "inverse_dynamics_python": timed(
            lambda q, qp, v, tf, qd, qdd, tau, *_: robot.inverse_dynamics_and_configuration(
                q[ia], qd, qdd, q_guess=qp, data=data_py
            )
        ),
        "state_inverse": timed(
            lambda q, qp, v, tf, qd, qdd, tau, *_: robot.state_at(
                q, qd, data=data, tol=None
            ).inverse_dynamics(qdd)
        ),
        "forward_dynamics": timed(
            lambda q, qp, v, tf, qd, qdd, tau, *_: robot.forward_dynamics(
                q[ia], qd, tau, q_guess=qp, data=data
            )
        ),
        "forward_dynamics_python": timed(
            lambda q, qp, v, tf, qd, qdd, tau, *_: robot.forward_dynamics(
                q[ia], qd, tau, q_guess=qp, data=data_py
            )
        ),
        "state_dynamics": timed(
            lambda q, qp, v, tf, qd, qdd, tau, *_: robot.state_at(
                q, qd, data=data, tol=None
            ).dynamics()
        ),
        "state_dynamics_python": timed(
            lambda q, qp, v, tf, qd, qdd, tau, *_: robot.state_at(
                q, qd, data=data_py, tol=None
            ).dynamics()
        ),
        "forward_kinematics": timed(
            lambda q, qp, *_: robot.full_configuration(q[ia], q_guess=qp, data=data)
        ),
    }
    t["inverse_dynamics_pose"] = timed(
        lambda q, qp, v, tf, qd, qdd, tau, Xp: robot.inverse_dynamics(q[ia], qd, qdd, Xp, data=data)
    )
    t["inverse_dynamics_pose_python"] = timed(
        lambda q, qp, v, tf, qd, qdd, tau, Xp: robot.inverse_dynamics(
            q[ia], qd, qdd, Xp, data=data_py
        )
    )
    t["active_dynamics"] = timed(
        lambda q, qp, v, tf, qd, qdd, tau, *_: robot.active_dynamics(q[ia], qd, q_guess=qp)
    )
    t["active_dynamics_pose"] = timed(
        lambda q, qp, v, tf, qd, qdd, tau, Xp: robot.active_dynamics(q[ia], qd, Xp)
    )
    # batched, on assembled states (every core), as microseconds per state
    reps = max(1, 20000 // len(ss))
    Q = np.tile(np.array([s[0] for s in ss]), (reps, 1))
    QD = np.tile(np.array([s[2] for s in ss]), (reps, 1))
    QDD = np.tile(np.array([s[3] for s in ss]), (reps, 1))
    for key, fn in (
        ("inverse_dynamics_batch", robot.inverse_dynamics_batch),
        ("forward_dynamics_batch", robot.forward_dynamics_batch),
    ):
        best = []
        for _ in range(5):
            t0 = time.perf_counter()
            fn(Q, QD, QDD, data=data)
            best.append(time.perf_counter() - t0)
        t[key] = 1e6 * statistics.median(best) / len(Q)
    d = robot.defaults
    pl = pp.Plant(robot, friction=pp.Friction(*d.friction))
    pl.reset(np.array(d.start))
    tau_step = np.full(robot.n_active, 0.01)

    def plant_step() -> None:
        pl.step(tau_step, 1e-3)
        pl.q, pl.v, pl.t = q0, v0, 0.0  # the same state every time

    q0, v0 = pl.q.copy(), pl.v.copy()
    t["plant_step"] = median_us(plant_step)
    cc = robot._compiled_chain(data)
    profile = {} if cc is None else dict(cc.profile(ss[0][0], ss[0][2], ss[0][3], 20000))
    plant = pp.Plant(pp.load_robot(name), friction=pp.Friction(*d.friction))
    t0 = time.perf_counter()
    res = pp.simulate(plant, pp.CTC(robot), d.demo, run_seconds, X0=d.start, progress=False)
    wall = time.perf_counter() - t0
    return {
        "kind": name,
        "states": n,
        "qdd_rel_error": err,
        "us": t,
        "profile_ns": profile,
        "run": {"seconds": run_seconds, "wall": wall, "real_time_factor": run_seconds / wall},
        "status": res.status,
    }


LABELS = [
    ("constraintDynamics", "pin.constraintDynamics (reference, assembled)"),
    ("inverse_dynamics", "inverse_dynamics from q_a (FK from 1 ms before), hot path"),
    ("inverse_dynamics_python", "same, Python path (the reference)"),
    ("state_inverse", "State.inverse_dynamics (assembled state)"),
    ("forward_dynamics", "forward_dynamics from q_a, hot path"),
    ("forward_dynamics_python", "same, Python path"),
    ("state_dynamics", "State.dynamics(): M_a, C_a, g_a, W, Wdot (assembled state), hot path"),
    ("state_dynamics_python", "same, Python path"),
    ("inverse_dynamics_pose", "inverse_dynamics from q_a, guess= the task pose 1 ms before"),
    ("inverse_dynamics_pose_python", "same, Python path"),
    ("active_dynamics", "active_dynamics from q_a (FK + every matrix), q_guess= as above"),
    ("active_dynamics_pose", "active_dynamics from q_a, guess= the task pose 1 ms before"),
    ("inverse_dynamics_batch", "inverse_dynamics_batch, per state (assembled, every core)"),
    ("forward_dynamics_batch", "forward_dynamics_batch, per state (assembled, every core)"),
    ("plant_step", "plant step from Python: RK4 on the planar engine, 1 ms, friction"),
    ("forward_kinematics", "forward kinematics alone"),
]


def main() -> None:
    print_hot_path()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=100, help="random states (default 100)")
    parser.add_argument("--run-seconds", type=float, default=4.0, help="CTC run [s] (default 4)")
    parser.add_argument("--no-readme", action="store_true", help="do not update README.md")
    args = parser.parse_args()
    results = [bench_kind(k, args.states, args.run_seconds) for k in pp.robots.KINDS]
    header = ["operation", *[r["kind"] + " [us]" for r in results], "vs constraintDynamics"]
    rows = []
    for key, label in LABELS:
        have = [r for r in results if key in r["us"]]
        digits = 2 if key.endswith("_batch") else 1
        cells = [f"{r['us'][key]:.{digits}f}" if key in r["us"] else "-" for r in results]
        ratios = " / ".join(
            f"{r['us'][key] / r['us']['constraintDynamics']:.{digits}f}x" for r in have
        )
        rows.append([label, *cells, ratios])
    rows.append(
        [
            "batched inverse dynamics: states per second",
            *[f"{1e6 / r['us']['inverse_dynamics_batch']:,.0f}" for r in results],
            "-",
        ]
    )
    rows.append(
        [
            f"closed-loop CTC, {args.run_seconds:g} s demo path: real-time factor",
            *[f"{r['run']['real_time_factor']:.1f}x" for r in results],
            "-",
        ]
    )
    rows.append(
        [
            "max rel. error of qdd_a vs constraintDynamics",
            *[f"{r['qdd_rel_error']:.1e}" for r in results],
            "-",
        ]
    )
    m = machine()
    table = markdown_table(header, rows)
    note = (
        f"{args.states} random states per kind; {m['cpu']} ({m['cores']} cores), Python "
        f"{m['python']}, pin {m['pin']}, numpy {m['numpy']}. Ratios in the order "
        + " / ".join(r["kind"] for r in results)
        + "."
    )
    print(table)
    print(note)
    for r in results:
        if r["profile_ns"]:
            parts = ", ".join(f"{k} {v:.0f} ns" for k, v in r["profile_ns"].items())
            print(f"{r['kind']}, compiled call at an assembled state: {parts}")
    path = write_json("kinds", {"machine": m, "kinds": results})
    print(f"wrote {path}")
    if not args.no_readme:
        readme = HERE / "README.md"
        text = readme.read_text()
        begin, end = "<!-- bench_kinds:begin -->", "<!-- bench_kinds:end -->"
        block = f"{begin}\n{table}\n\n{note}\n{end}"
        if begin in text:
            a, b = text.index(begin), text.index(end) + len(end)
            text = text[:a] + block + text[b:]
        else:
            text += f"\n## Robot kinds: `bench_kinds.py`\n\n{block}\n"
        readme.write_text(text)


if __name__ == "__main__":
    main()
