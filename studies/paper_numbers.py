"""Pin the paper reproduction's numbers: record them, or check them against the record.

The README's tables come from ``planar-pm paper`` (20 s per run). Before any
change to the core, the full-precision metrics of every preset and controller
were recorded here from the code of that time; a refactor must reproduce them
to 1e-9 relative.

    python studies/paper_numbers.py --check             # 20 s, the README's tables (~40 s)
    python studies/paper_numbers.py --check --duration 3
    python studies/paper_numbers.py --record --duration 3   # only on purpose

The test suite checks the 3 s record (``tests/test_paper_numbers.py``).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
RECORDS = HERE.parent / "tests" / "data"
RTOL = 1e-9


def record_path(duration: float) -> Path:
    return RECORDS / f"paper_metrics_{duration:g}s.json"


def compute(duration: float) -> dict[str, dict[str, dict[str, list[float]]]]:
    """Every metric of every preset, controller and window, as plain floats."""
    from planar_pm.app import experiments

    out: dict[str, dict[str, dict[str, list[float]]]] = {}
    for name in experiments.presets():
        p = replace(experiments.preset(name), duration=duration)
        results = experiments.run(p, progress=False)
        rows = experiments.all_metrics(results, p.period)
        table: dict[str, dict[str, list[float]]] = {}
        for m in rows:
            key = f"{m.controller}/{m.window}"
            table[key] = {
                f: [float(v) for v in np.atleast_1d(getattr(m, f))]
                for f in (
                    "joint_rms",
                    "joint_max",
                    "xy_rms",
                    "xy_max",
                    "phi_rms",
                    "phi_max",
                    "sync_rms",
                    "tau_rms",
                )
            }
        for c, r in results.items():
            table[f"{c}/final"] = {
                "q_a": [float(v) for v in r.q_a[-1]],
                "X": [float(v) for v in r.X[-1]],
                "tau": [float(v) for v in r.tau[-1]],
            }
        out[name] = table
    return out


def compare(found: dict, expected: dict, rtol: float = RTOL) -> list[str]:
    """Messages for every number that differs by more than ``rtol`` relative."""
    bad = []
    for preset, table in expected.items():
        for key, fields in table.items():
            for f, values in fields.items():
                got = found.get(preset, {}).get(key, {}).get(f)
                if got is None:
                    bad.append(f"{preset} {key} {f}: missing")
                    continue
                for i, (a, b) in enumerate(zip(got, values)):
                    if abs(a - b) > rtol * max(abs(b), 1e-300):
                        bad.append(
                            f"{preset} {key} {f}[{i}]: {a!r} vs recorded {b!r} "
                            f"(rel {abs(a - b) / max(abs(b), 1e-300):.2e})"
                        )
    return bad


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0)
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--record", action="store_true")
    mode.add_argument("--check", action="store_true")
    args = ap.parse_args(argv)
    found = compute(args.duration)
    path = record_path(args.duration)
    if args.record:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(found, indent=1) + "\n")
        print(f"recorded {path}")
        return 0
    bad = compare(found, json.loads(path.read_text()))
    for line in bad:
        print(line)
    n = sum(len(v) for t in found.values() for f in t.values() for v in f.values())
    print(f"{n} numbers, {len(bad)} differ by more than {RTOL:g} relative from {path.name}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
