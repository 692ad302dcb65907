"""Active-joint dynamics: the Pinocchio projection against the paper's formulas.

Run: ``python benchmarks/bench_dynamics.py [--states N]``. On the same random
states of the workspace (seeded), side by side:

* Pinocchio's own ``constraintDynamics`` on the 9-coordinate closed chain
  (the reference for speed, and for accuracy of the forward dynamics);
* the library's Pinocchio path: ``inverse_dynamics`` and ``active_dynamics``
  from ``(q_a, qd_a)`` (forward kinematics included, from a guess one control
  step away) and on an assembled state (``projected_*``);
* the corrected formulas (:class:`planar_pm.AnalyticModel`), single state and
  batched; the printed formulas.

Errors are the max relative error of ``M_a`` and ``C_a qd_a`` against the
Pinocchio path (and of ``qdd_a`` against ``constraintDynamics``). Times are
medians of per-call means over rounds. Prints a markdown table, writes
``results/dynamics.json`` and the table into ``benchmarks/README.md``.
"""

from __future__ import annotations

import argparse
import sys
from itertools import cycle
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, markdown_table, median_us, print_hot_path, write_json  # noqa: E402

import planar_pm as pp  # noqa: E402

HERE = Path(__file__).resolve().parent


def workspace_states(robot: pp.RRR3Robot, n: int, seed: int = 2026):
    """``n`` states (q, qd_a, qdd_a, tau) in the workspace, seeded."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        X = np.array([rng.uniform(0.3, 0.7), rng.uniform(0.15, 0.55), rng.uniform(-1.0, 1.0)])
        if not robot.in_workspace(X):
            continue
        q = robot.configuration_from_pose(X)
        out.append((q, rng.normal(size=3), rng.normal(size=3), rng.normal(size=3) * 5.0))
    return out


def rel(a, b) -> float:
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / max(1.0, np.abs(b).max()))


def main() -> None:
    print_hot_path()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=200, help="random states (default 200)")
    parser.add_argument("--no-readme", action="store_true", help="do not update README.md")
    args = parser.parse_args()

    robot = pp.RRR3Robot.paper()
    model = robot.analytic
    states = workspace_states(robot, args.states)
    cd = pp.ConstrainedDynamics(robot)
    prep = []
    for q, qd_a, qdd_a, tau in states:
        _, qd = robot.assemble(q[:3], qd_a, guess=q[6:9])
        tau_pin = np.zeros(9)
        tau_pin[robot.pinocchio_index[:3]] = tau
        guess = q[6:9] + 1e-4  # one control step away
        prep.append(
            (q, qd, qd_a, qdd_a, tau, robot.to_pinocchio(q), robot.to_pinocchio(qd), tau_pin, guess)
        )

    # accuracy ------------------------------------------------------------------
    err = {k: 0.0 for k in ("cd", "corr_M", "corr_b", "batch_M", "batch_b", "print_M", "print_b")}
    Q = np.array([p[0] for p in prep])
    QD = np.array([p[2] for p in prep])
    batch = model.active_dynamics(Q, QD)
    for k, (q, qd, qd_a, qdd_a, tau, q_pin, v_pin, tau_pin, guess) in enumerate(prep):
        ref = robot.projected_dynamics(q, qd_a)
        qdd = robot.forward_dynamics(q[:3], qd_a, tau, guess=guess)
        err["cd"] = max(err["cd"], rel(qdd, robot.from_pinocchio(cd(q_pin, v_pin, tau_pin))[:3]))
        corr = model.active_dynamics(q, qd_a)
        printed = model.active_dynamics(q, qd_a, printed=True)
        err["corr_M"] = max(err["corr_M"], rel(corr.M, ref.M))
        err["corr_b"] = max(err["corr_b"], rel(corr.coriolis_effort, ref.coriolis_effort))
        err["batch_M"] = max(err["batch_M"], rel(batch.M[k], ref.M))
        err["batch_b"] = max(err["batch_b"], rel(batch.coriolis_effort[k], ref.coriolis_effort))
        err["print_M"] = max(err["print_M"], rel(printed.M, ref.M))
        err["print_b"] = max(err["print_b"], rel(printed.coriolis_effort, ref.coriolis_effort))

    # speed -----------------------------------------------------------------------
    def timed(fn) -> float:
        it = cycle(prep)
        return median_us(lambda: fn(*next(it)))

    t = {}
    t["cd"] = timed(lambda q, qd, qa, qdda, tau, qp, vp, tp, g: cd(qp, vp, tp))
    t["inv"] = timed(
        lambda q, qd, qa, qdda, tau, qp, vp, tp, g: robot.inverse_dynamics(q[:3], qa, qdda, g)
    )
    t["inv_asm"] = timed(lambda q, qd, qa, qdda, *_: robot.projected_inverse_dynamics(q, qa, qdda))
    t["act"] = timed(
        lambda q, qd, qa, qdda, tau, qp, vp, tp, g: robot.active_dynamics(q[:3], qa, g)
    )
    t["act_asm"] = timed(lambda q, qd, qa, *_: robot.projected_dynamics(q, qa))
    t["fwd"] = timed(
        lambda q, qd, qa, qdda, tau, qp, vp, tp, g: robot.forward_dynamics(q[:3], qa, tau, g)
    )
    t["fk"] = timed(lambda q, qd, qa, qdda, tau, qp, vp, tp, g: robot.forward_kinematics(q[:3], g))
    t["corr"] = timed(lambda q, qd, qa, *_: model.active_dynamics(q, qa))
    t["print"] = timed(lambda q, qd, qa, *_: model.active_dynamics(q, qa, printed=True))
    n = len(prep)
    t["batch"] = median_us(lambda: model.active_dynamics(Q, QD), repeat=7) / n
    ref = t["cd"]

    def row(name, key, e_M="", e_b=""):
        return [name, e_M, e_b, f"{t[key]:.1f}", f"{t[key] / ref:.1f}x"]

    rows = [
        row(
            "pin.constraintDynamics (reference, assembled state)",
            "cd",
            "-",
            f"qdd_a {err['cd']:.1e}",
        ),
        row("RRR3Robot.inverse_dynamics (FK from guess + projected RNEA)", "inv", "ref", "ref"),
        row("RRR3Robot.projected_inverse_dynamics (assembled state)", "inv_asm", "ref", "ref"),
        row("RRR3Robot.active_dynamics (FK + M_a, C_a, W, Wdot)", "act", "ref", "ref"),
        row("RRR3Robot.projected_dynamics (assembled state)", "act_asm", "ref", "ref"),
        row("RRR3Robot.forward_dynamics (FK + M_a^-1 (tau - C_a qd_a))", "fwd", "ref", "ref"),
        row("RRR3Robot.forward_kinematics alone (guess 1e-4 away)", "fk", "-", "-"),
        row(
            "AnalyticModel.active_dynamics, corrected, single",
            "corr",
            f"{err['corr_M']:.1e}",
            f"{err['corr_b']:.1e}",
        ),
        row(
            f"AnalyticModel.active_dynamics, corrected, batch of {n}",
            "batch",
            f"{err['batch_M']:.1e}",
            f"{err['batch_b']:.1e}",
        ),
        row(
            "AnalyticModel.active_dynamics, printed (all errata)",
            "print",
            f"{err['print_M']:.1e}",
            f"{err['print_b']:.1e}",
        ),
    ]
    info = machine()
    header = [
        "path",
        "max rel. error M_a",
        "max rel. error C_a qd_a",
        "median us / state",
        "vs constraintDynamics",
    ]
    table = markdown_table(header, rows)
    states_per_s = 1e6 / t["batch"]
    summary = (
        f"{n} random workspace states; {info['cpu']} ({info['cores']} cores), Python "
        f"{info['python']}, pin {info['pin']}, numpy {info['numpy']}, scipy {info['scipy']}.\n"
        f"Batched corrected formulas: {states_per_s:,.0f} states/s. "
        f"Goals (issue 3): inverse_dynamics <= 2x, active_dynamics <= 4x constraintDynamics; "
        f"measured {t['inv'] / ref:.1f}x and {t['act'] / ref:.1f}x "
        f"({t['inv_asm'] / ref:.1f}x and {t['act_asm'] / ref:.1f}x on an assembled state)."
    )
    print(table)
    print()
    print(summary)
    path = write_json(
        "dynamics",
        {"machine": info, "states": n, "errors": err, "median_us": t, "states_per_s": states_per_s},
    )
    print(f"\nsaved {path}")
    if not args.no_readme:
        readme = HERE / "README.md"
        text = readme.read_text()
        begin, end = "<!-- bench_dynamics:begin -->", "<!-- bench_dynamics:end -->"
        if begin in text and end in text:
            head, rest = text.split(begin, 1)
            _, tail = rest.split(end, 1)
            readme.write_text(f"{head}{begin}\n{table}\n\n{summary}\n{end}{tail}")
            print(f"updated {readme}")


if __name__ == "__main__":
    main()
