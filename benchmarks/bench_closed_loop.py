"""The closed loop compiled: a control period's cost against one constrained-dynamics call.

Run: ``python benchmarks/bench_closed_loop.py [--seconds 4] [--repeat 5] [--runs 8]``.
For every shipped kind, side by side in one process and interleaved (each
repeat runs every case once, in turn; medians):

* the unit: one bare ``pin.constraintDynamics`` call of the same chain from
  Python (the plant's :class:`planar_pm.ConstrainedDynamics` data);
* the plant's RK4 step alone, per 1 ms period: on the ``"pinocchio"`` engine
  (four ``constraintDynamics`` in C++, what the plant did before) and on the
  ``"planar"`` engine (the planar kernel);
* a whole period of CTC, SCTC, ASCTC, LQR (tracking) and Slotine-Li in
  :func:`planar_pm.simulate`'s loop (the run's ``meta["wall_time"]`` over its
  periods): *before*, the Python controller called from the C++ loop on the
  ``"pinocchio"`` engine (the library before the compiled laws); *after*,
  the compiled law on the ``"planar"`` engine;
* the set-up of a run (:func:`planar_pm.simulate`'s wall time minus its loop)
  against the loop, for a 20 s run with CTC;
* batches: ``--runs`` paper runs (CTC, 20 s) through
  :func:`planar_pm.simulate_many` on one thread and on two, in runs per
  minute per core, against the runs one by one with the Python controller;
* a profile of one planar-engine evaluation, stage by stage
  (``ClosedChain.plant_profile``), and of a CTC period (plant step, the law,
  the rest).

Prints markdown tables and writes ``results/closed_loop.json``. No goal is
asserted here (the machine is shared): the numbers are read against the
issue's goals in ``benchmarks/README.md``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, markdown_table, median_us, print_hot_path, write_json  # noqa: E402

import planar_pm as pp  # noqa: E402
from planar_pm.core import compiled  # noqa: E402

KINDS = ("3-RRR", "3-RPR", "five-bar")
LAWS = ("ctc", "sctc", "asctc", "lqr", "slotine_li")


def run_case(kind: str, name: str, seconds: float, after: bool) -> tuple[float, float]:
    """One run: (us per period of its loop, set-up [s]); after = compiled law + planar engine."""
    r = pp.load_robot(kind)
    d = r.defaults
    plant = pp.Plant(
        r, friction=pp.Friction(*d.friction), engine="planar" if after else "pinocchio"
    )
    ctl = pp.control.CONTROLLERS[name](r)
    if not after:
        ctl._compiled_law = lambda table: None  # the Python controller's steps
    t0 = time.perf_counter()
    res = pp.simulate(plant, ctl, d.demo, seconds, X0=d.start, progress=False)
    wall = time.perf_counter() - t0
    loop = float(res.meta["wall_time"])
    assert res.meta["loop"] == ("compiled law" if after else "compiled"), res.meta["loop"]
    return 1e6 * loop / (len(res) - 1), wall - loop


def constraint_dynamics_us(kind: str) -> float:
    """The unit: one bare pin.constraintDynamics call from Python at the start [us]."""
    r = pp.load_robot(kind)
    plant = pp.Plant(r, engine="pinocchio")
    plant.reset(r.defaults.start)
    cd = plant._dynamics
    q, v, tau = plant.q, plant.v, np.zeros(r.nv)
    return median_us(
        lambda: pin.constraintDynamics(cd.model, cd.data, q, v, tau, cd.models, cd.datas, cd.prox)
    )


def plant_step_us(kind: str, engine: str) -> float:
    """One RK4 plant step of 1 ms from Python (the compiled step) [us]."""
    r = pp.load_robot(kind)
    plant = pp.Plant(r, friction=pp.Friction(*r.defaults.friction), engine=engine)
    plant.reset(r.defaults.start)
    q, v = plant.q.copy(), plant.v.copy()
    qo, vo = np.empty_like(q), np.empty_like(v)
    tau = np.zeros(r.n_active)
    step = plant._stepper.step
    return median_us(lambda: step(q, v, tau, 0.0, 1e-3, qo, vo))


def law_us(kind: str) -> float:
    """The CTC law's inverse dynamics call of the nominal chain, from Python [us]."""
    r = pp.load_robot(kind)
    q = r.pose_configuration(r.defaults.start)
    cc = r._compiled_chain(r._data)
    qa, z = q[r.active_index], np.zeros(r.n_active)
    tau, qo = np.empty(r.n_active), np.empty(r.nq)
    return median_us(lambda: cc.inverse_dynamics(qa, z, z, q, 1e-14, 50, tau, qo, False))


def batch(runs: int, threads: int | None, seconds: float) -> float:
    """Wall time of ``runs`` paper CTC runs [s].

    On :func:`planar_pm.simulate_many` with ``threads``, or (``threads=None``)
    one by one with the Python controller: the library before the compiled laws.
    """
    from planar_pm.app import experiments

    p = experiments.preset("paper")
    robots = experiments._robots(p, {})
    specs = [experiments.run_arguments(p, "ctc", robots) for _ in range(runs)]
    for s in specs:
        s["duration"] = seconds
    t0 = time.perf_counter()
    if threads is None:
        for s in specs:
            s["plant"] = pp.Plant(s["plant"].robot, friction=p.friction, engine="pinocchio")
            s["controller"]._compiled_law = lambda table: None
            pp.simulate(**s, progress=False)
    else:
        out = pp.simulate_many(specs, threads=threads)
        assert all(r.status == "completed" for r in out)
    return time.perf_counter() - t0


def main() -> None:
    print_hot_path()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0, help="simulated seconds per run")
    parser.add_argument("--repeat", type=int, default=5, help="interleaved repeats (median)")
    parser.add_argument("--runs", type=int, default=8, help="runs of the batch measurement")
    parser.add_argument("--batch-seconds", type=float, default=20.0, help="seconds per batch run")
    args = parser.parse_args()
    if compiled.BACKEND != "compiled":
        print("the compiled core is not in use: nothing to measure")
        return
    record: dict = {"machine": machine(), "kinds": {}}
    rows = []
    for kind in KINDS:
        unit = constraint_dynamics_us(kind)
        steps = {"pinocchio": [], "planar": []}
        periods = {(n, a): [] for n in LAWS for a in (False, True)}
        setups = []
        for _ in range(args.repeat):  # interleaved: every case once per repeat
            for engine in steps:
                steps[engine].append(plant_step_us(kind, engine))
            for name in LAWS:
                for after in (False, True):
                    us, setup = run_case(kind, name, args.seconds, after)
                    periods[(name, after)].append(us)
                    if name == "ctc" and after:
                        setups.append(setup)
        med = {k: statistics.median(v) for k, v in periods.items()}
        st = {k: statistics.median(v) for k, v in steps.items()}
        kr = record["kinds"][kind] = {
            "constraint_dynamics_us": unit,
            "plant_step_us": st,
            "period_us": {f"{n}_{'after' if a else 'before'}": v for (n, a), v in med.items()},
            "setup_s_per_simulated_s": statistics.median(setups) / args.seconds,
        }
        rows.append(
            [kind, "plant step (RK4)", f"{st['pinocchio']:.1f} ({st['pinocchio'] / unit:.1f}x)",
             f"{st['planar']:.1f} ({st['planar'] / unit:.2f}x)"]
        )  # fmt: skip
        for name in LAWS:
            b, a = med[(name, False)], med[(name, True)]
            rows.append(
                [kind, name.upper() if name != "slotine_li" else "Slotine-Li",
                 f"{b:.1f} ({b / unit:.1f}x)", f"{a:.1f} ({a / unit:.2f}x)"]
            )  # fmt: skip
        rows.append([kind, "unit: pin.constraintDynamics from Python", f"{unit:.1f}", ""])
        # the profile of one evaluation and of a CTC period
        r = pp.load_robot(kind)
        plant = pp.Plant(r)
        plant.reset(r.defaults.start)
        cc = compiled.closed_chain(r)
        kr["plant_profile_ns"] = dict(
            cc.plant_profile(plant.q, plant.v, np.zeros(r.n_active), 100.0, 20.0, 2000)
        )
        kr["ctc_period"] = {
            "plant_step_us": st["planar"],
            "law_call_us": law_us(kind),
            "period_us": med[("ctc", True)],
        }
    print(
        markdown_table(
            ["kind", "per 1 ms period", "before [us] (x unit)", "after [us] (x unit)"], rows
        )
    )
    print(f"\nper period, {args.seconds:g} s runs, medians of {args.repeat} interleaved repeats")
    for kind, kr in record["kinds"].items():
        prof = kr["plant_profile_ns"]
        parts = ", ".join(f"{k} {v:.0f}" for k, v in prof.items())
        c = kr["ctc_period"]
        rest = c["period_us"] - c["plant_step_us"] - c["law_call_us"]
        print(f"\n{kind}: one planar-engine evaluation [ns]: {parts}")
        print(
            f"{kind}: a CTC period {c['period_us']:.1f} us = plant step {c['plant_step_us']:.1f}"
            f" + the law's inverse dynamics {c['law_call_us']:.1f} (both timed from Python,"
            f" ~0.5 us each of call) + the rest {rest:.1f}; set-up"
            f" {1e3 * kr['setup_s_per_simulated_s']:.1f} ms per simulated second"
        )
    # batches
    seconds = args.batch_seconds
    before = statistics.median(
        batch(args.runs, None, seconds) for _ in range(max(1, args.repeat // 2))
    )
    one = statistics.median(batch(args.runs, 1, seconds) for _ in range(max(1, args.repeat // 2)))
    two = statistics.median(batch(args.runs, 2, seconds) for _ in range(max(1, args.repeat // 2)))
    rpm = {
        "one by one, Python controller, pinocchio engine (before)": 60 * args.runs / before,
        "simulate_many, 1 thread": 60 * args.runs / one,
        "simulate_many, 2 threads (per core)": 60 * args.runs / two / 2,
        "simulate_many, 2 threads (both cores)": 60 * args.runs / two,
    }
    record["batch"] = {"runs": args.runs, "seconds": seconds, "runs_per_minute": rpm}
    print(f"\n{args.runs} paper CTC runs of {seconds:g} s (set-up included):")
    print(markdown_table(["how", "runs per minute"], [[k, f"{v:.0f}"] for k, v in rpm.items()]))
    write_json("closed_loop", record)


if __name__ == "__main__":
    main()
