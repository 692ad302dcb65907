"""The set-up of a simulation run: the reference tabulation and the path check, per kind.

Run: ``python benchmarks/bench_setup.py [--duration T] [--repeat R] [--no-loop]
[--no-readme]``.
Per kind, on its demo path sampled every 1 ms for ``T`` seconds (20 s: 20,001
samples), what :func:`planar_pm.simulate` does before its loop:

* ``JointReference.tabulate(times, check=True)``: per sample the inverse
  kinematics, ``qd_a``, ``qdd_a`` and the singularity margins
  (:meth:`planar_pm.ParallelRobot.joint_motion`), on the Python path (the
  per-sample reference loop, ``data.compiled = False``) and on the compiled
  one (``motion_batch``) in the same process. The 3-RRR has its own
  vectorised formulas on both: its reference is the code before the
  screen (the parallel measure's SVD on every sample, its Jacobians twice);
  the row "3-RRR, generic core" runs the generic path on its Pinocchio model;
* the path check of :func:`planar_pm.simulate` (``robot.check_path`` on at
  most 501 samples), against the same with the full
  :func:`planar_pm.core.maps.measures` it called before;
* with the loop: the wall time of a CTC run of ``T`` seconds on the kind's
  plant (set-up included), for the ratio the issue asks for (set-up below a
  tenth of the loop).

Medians over ``R`` rounds after one warm-up (the compiled chain made before);
prints a markdown table, writes ``results/setup.json`` and the table into
``benchmarks/README.md`` (not with ``--no-readme``).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, markdown_table, print_hot_path, write_json  # noqa: E402

import planar_pm as pp  # noqa: E402
from planar_pm.core import maps, motion  # noqa: E402

HERE = Path(__file__).resolve().parent
DT = 1e-3


def _median_s(fn, repeat: int) -> float:
    """Median wall time of ``fn()`` over ``repeat`` rounds after one warm-up [s]."""
    fn()
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def _rrr3_before(robot, times, X, Xd, Xdd) -> None:
    """The 3-RRR's joint_motion(check=True) as it was: unscreened, its Jacobians twice."""
    an = robot.analytic
    q = an.configurations(X, np.ones(3))
    with np.errstate(invalid="ignore"):
        an.parallel_measure(q)  # every sample's SVD
    an.joint_motion(q, Xd, Xdd)


def _path_check(robot, times, X, modes, *, full_measures: bool) -> None:
    """:func:`planar_pm.simulate`'s path check; ``full_measures``: through ``maps.measures``."""
    stride = max(1, -(-len(times) // 501))
    if not full_measures:
        robot.check_path(X[::stride], times[::stride], modes)
        return
    own = maps._path_margins

    def before(r, Q):
        vals = maps.measures(r, Q, margins=True)
        return vals["parallel"], vals["parallel_margin"], vals["serial_margin"]

    maps._path_margins = before
    try:
        robot.check_path(X[::stride], times[::stride], modes)
    finally:
        maps._path_margins = own


def bench_kind(kind: str, duration: float, repeat: int, loop: bool, generic: bool) -> dict:
    """One row: the set-up of ``kind``'s demo run on both paths [s]."""
    times = DT * np.arange(int(round(duration / DT)) + 1)
    fast, slow = pp.load_robot(kind), pp.load_robot(kind)
    slow._data.compiled = False
    fast._compiled_chain(fast._data)
    demo = fast.defaults.demo
    ref_fast, ref_slow = pp.JointReference(fast, demo), pp.JointReference(slow, demo)
    tab = ref_fast.tabulate(times, check=True)
    X, Xd, Xdd = tab.X, tab.Xd, tab.Xdd
    if generic:  # the generic core on the 3-RRR's model (its own formulas set aside)
        after = _median_s(lambda: motion.joint_motion(fast, times, X, Xd, Xdd, check=True), repeat)
        before = _median_s(
            lambda: motion.joint_motion(slow, times, X, Xd, Xdd, check=True), max(1, repeat // 2)
        )
    elif kind == "3-RRR":
        after = _median_s(lambda: ref_fast.tabulate(times, check=True), repeat)
        trajectory = _median_s(
            lambda: [demo.position(times), demo.velocity(times), demo.acceleration(times)], repeat
        )
        before = trajectory + _median_s(lambda: _rrr3_before(slow, times, X, Xd, Xdd), repeat)
    else:
        after = _median_s(lambda: ref_fast.tabulate(times, check=True), repeat)
        before = _median_s(lambda: ref_slow.tabulate(times, check=True), max(1, repeat // 2))
    modes = ref_fast.modes
    check_after = _median_s(lambda: _path_check(fast, times, X, modes, full_measures=False), repeat)
    check_before = _median_s(lambda: _path_check(fast, times, X, modes, full_measures=True), repeat)
    row = {
        "kind": kind + (", generic core" if generic else ""),
        "samples": len(times),
        "tabulate_before_s": before,
        "tabulate_after_s": after,
        "path_check_before_s": check_before,
        "path_check_after_s": check_after,
        "setup_after_s": after + check_after,
    }
    if loop and not generic:
        d = fast.defaults
        plant = pp.Plant(fast, friction=pp.Friction(*d.friction))
        t0 = time.perf_counter()
        pp.simulate(plant, pp.CTC(fast), demo, duration=duration, X0=d.start)
        row["ctc_run_s"] = time.perf_counter() - t0
    return row


def main() -> None:
    """Measure every kind, print the table, write ``results/setup.json``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0, help="run length [s] (1 kHz)")
    ap.add_argument("--repeat", type=int, default=5, help="rounds per median")
    ap.add_argument("--no-loop", action="store_true", help="skip the CTC runs")
    ap.add_argument("--no-readme", action="store_true", help="do not update README.md")
    args = ap.parse_args()
    print_hot_path()
    rows = [
        bench_kind(k, args.duration, args.repeat, not args.no_loop, False)
        for k in ("3-RRR", "3-RPR", "five-bar")
    ]
    rows.append(bench_kind("3-RRR", args.duration, args.repeat, False, True))

    def ms(x: float) -> str:
        return f"{1e3 * x:.1f}"

    table = [
        [
            r["kind"],
            f"{r['samples']:,}",
            ms(r["tabulate_before_s"]),
            ms(r["tabulate_after_s"]),
            f"{r['tabulate_before_s'] / r['tabulate_after_s']:.1f}x",
            ms(r["path_check_before_s"]),
            ms(r["path_check_after_s"]),
            ms(r["setup_after_s"]),
            ms(r["ctc_run_s"]) if "ctc_run_s" in r else "-",
        ]
        for r in rows
    ]
    header = [
        "kind",
        "samples",
        "tabulate, Python path [ms]",
        "tabulate, compiled [ms]",
        "speed-up",
        "path check before [ms]",
        "path check [ms]",
        "set-up [ms]",
        "CTC run incl. set-up [ms]",
    ]
    table_text = markdown_table(header, table)
    print(table_text)
    info = machine()
    note = (
        f"{info['cpu']} ({info['cores']} cores), Python {info['python']}, pin {info['pin']}, "
        f"numpy {info['numpy']}; medians of {args.repeat} rounds (the Python path's of "
        f"{max(1, args.repeat // 2)}), {args.duration:g} s at 1 kHz."
    )
    print(f"\n{note}")
    if not args.no_readme:
        readme = HERE / "README.md"
        text = readme.read_text()
        begin, end = "<!-- bench_setup:begin -->", "<!-- bench_setup:end -->"
        if begin in text:
            a, b = text.index(begin), text.index(end) + len(end)
            readme.write_text(text[:a] + f"{begin}\n{table_text}\n\n{note}\n{end}" + text[b:])
    path = write_json(
        "setup",
        {"machine": info, "duration_s": args.duration, "repeat": args.repeat, "kinds": rows},
    )
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
