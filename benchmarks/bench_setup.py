"""The set-up of a simulation run: the reference tabulation and the path check, per kind.

Run: ``python benchmarks/bench_setup.py [--duration T] [--repeat R] [--no-loop]
[--no-readme]``.
Per kind, on its demo path sampled every 1 ms for ``T`` seconds (20 s: 20,001
samples), what :func:`planar_pm.simulate` does before its loop:

* the run's reference table (``JointReference.tabulate(times, check=True,
  path_stride=...)``): per sample the inverse kinematics, ``qd_a``, ``qdd_a``
  and the singularity margins, on the Python path (the per-sample reference
  loop, ``data.compiled = False``; the 3-RRR's own vectorised formulas) and on
  the compiled one (the reference pass, ``ClosedChain.reference_batch``) in
  the same process; the row "3-RRR, generic core" runs the generic path on
  its Pinocchio model;
* the path check of :func:`planar_pm.simulate` on at most 501 samples: from
  the samples the pass kept (their margins exact) against
  ``robot.check_path`` on the same samples (its own inverse kinematics and
  SVDs);
* the whole set-up (``simulation._prepare``: the checks, the table, the path
  check, the plant's start and the record's header) and, with the loop, the
  rest of a CTC run of ``T`` seconds on the kind's plant (the loop in C++ and
  the record), for the ratio the issue asks for (set-up below a tenth of the
  loop).

Medians over ``R`` rounds after one warm-up (the compiled chain made before);
prints a markdown table, writes ``results/setup.json`` and the table into
``benchmarks/README.md`` (not with ``--no-readme``).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, markdown_table, print_hot_path, write_json  # noqa: E402

import planar_pm as pp  # noqa: E402
from planar_pm.core import motion  # noqa: E402
from planar_pm.sim import simulation  # noqa: E402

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


def bench_kind(kind: str, duration: float, repeat: int, loop: bool, generic: bool) -> dict:
    """One row: the set-up of ``kind``'s demo run on both paths [s]."""
    times = DT * np.arange(int(round(duration / DT)) + 1)
    stride = simulation._path_stride(len(times))
    fast, slow = pp.load_robot(kind), pp.load_robot(kind)
    slow._data.compiled = False
    fast._compiled_chain(fast._data)
    demo = fast.defaults.demo
    ref_fast, ref_slow = pp.JointReference(fast, demo), pp.JointReference(slow, demo)
    tab = ref_fast.tabulate(times, check=True, path_stride=stride)
    X, Xd, Xdd = tab.X, tab.Xd, tab.Xdd
    modes = ref_fast.modes
    if generic:  # the generic core on the 3-RRR's model (its own formulas set aside)
        after = _median_s(
            lambda: motion.checked_motion(fast, times, X, Xd, Xdd, modes, stride), repeat
        )
        before = _median_s(
            lambda: motion.joint_motion(slow, times, X, Xd, Xdd, check=True), max(1, repeat // 2)
        )
        samples = motion.checked_motion(fast, times, X, Xd, Xdd, modes, stride)[3]
    else:
        after = _median_s(lambda: ref_fast.tabulate(times, check=True, path_stride=stride), repeat)
        slow_repeat = repeat if kind == "3-RRR" else max(1, repeat // 2)
        before = _median_s(lambda: ref_slow.tabulate(times, check=True), slow_repeat)
        samples = tab.path_samples
    table = ref_fast.tabulate(times, check=True)
    with_samples = dataclasses.replace(table, path_samples=samples)
    check_after = _median_s(
        lambda: simulation._path_check(fast, times, with_samples, modes), repeat
    )
    check_before = _median_s(lambda: simulation._path_check(fast, times, table, modes), repeat)
    row = {
        "kind": kind + (", generic core" if generic else ""),
        "samples": len(times),
        "tabulate_before_s": before,
        "tabulate_after_s": after,
        "path_check_before_s": check_before,
        "path_check_after_s": check_after,
        "pass": samples is not None,
    }
    if loop and not generic:
        d = fast.defaults
        plant = pp.Plant(fast, friction=pp.Friction(*d.friction))
        ctc = pp.CTC(fast)

        def prepare():
            return simulation._prepare(plant, ctc, demo, duration, d.start, None, None, False, None)

        setup, rest = [], []
        simulation._execute(prepare())  # warm-up
        for _ in range(repeat):
            t0 = time.perf_counter()
            run = prepare()
            t1 = time.perf_counter()
            simulation._execute(run)
            t2 = time.perf_counter()
            setup.append(t1 - t0)
            rest.append(t2 - t1)
        row["setup_s"] = statistics.median(setup)
        row["loop_s"] = statistics.median(rest)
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
            ms(r["setup_s"]) if "setup_s" in r else "-",
            ms(r["loop_s"]) if "loop_s" in r else "-",
            f"{r['setup_s'] / r['loop_s']:.3f}" if "loop_s" in r else "-",
        ]
        for r in rows
    ]
    header = [
        "kind",
        "samples",
        "table, Python path [ms]",
        "table, compiled [ms]",
        "speed-up",
        "path check by check_path [ms]",
        "path check from the pass [ms]",
        "set-up [ms]",
        "loop and record [ms]",
        "set-up / loop",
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
