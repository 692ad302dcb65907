"""Identification against a known truth, on every shipped kind (the guide's numbers).

Run: ``python studies/identification.py [--quick] [--kinds 3-RRR five-bar ...]``.
Per kind: the true robot has its links' masses and inertias 20 % above the
nominal model's (and, for a platform, a 0.5 kg payload); the plant has the
kind's friction law. CTC (stiff gains) tracks an optimised excitation
(:func:`planar_pm.ident.excitation_trajectory`) on the plant; the log is
what sensors give (:func:`planar_pm.ident.measured`: encoders quantised to
2^-16 of a turn or 1 um, efforts with 1 % Gaussian noise), or exact. The
identified model (base parameters and friction) then predicts the true
efforts at the true states of another motion, the kind's demo path tracked
on the same plant: per joint, RMS of the error over RMS of the true effort.
Prints a Markdown table and writes ``studies/out/identification.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

import planar_pm as pp
from planar_pm import ident


def truth(kind: str) -> tuple[pp.ParallelRobot, pp.ParallelRobot]:
    nominal = pp.load_robot(kind)
    params = nominal.params.with_scaled_masses(1.2)
    if hasattr(params, "with_payload"):
        params = params.with_payload(0.5, 0.002)
    return nominal, pp.load_robot(kind, params=params)


def run_kind(kind: str, quick: bool) -> dict:
    nominal, true = truth(kind)
    d = nominal.defaults
    fr = pp.Friction(*d.friction)
    T = 4.0 if quick else 8.0
    t0 = time.perf_counter()
    ex = ident.excitation_trajectory(
        nominal, T, harmonics=4, samples=40, margin=0.12, velocity_limit=1.5, seed=1
    )
    ctl = pp.CTC(nominal, Kp=400.0, Kv=40.0)
    res = pp.simulate(pp.Plant(true, friction=fr), ctl, ex.reference(), T)
    val = pp.simulate(
        pp.Plant(true, friction=fr), pp.CTC(nominal), d.demo, min(d.demo_duration, 4.0)
    )
    # the true efforts at the true states of the validation motion
    tv = val.t[:-1]
    qv, qdv = val.q_a[:-1], val.qd_a[:-1]
    qddv = np.gradient(val.qd_a, val.t, axis=0)[:-1]
    sel = slice(50, len(tv) - 50, 10)
    tau_true = np.array(
        [
            true.inverse_dynamics(qv[k], qdv[k], qddv[k]) + fr.torque(qdv[k])
            for k in range(len(tv))[sel]
        ]
    )
    out = {"kind": kind, "excitation_condition": ex.condition, "seconds": {}}
    for label, noisy in (("exact", False), ("sensors", True)):
        if noisy:
            q_log, tau_log = ident.measured(true, res.q_a, res.tau, noise=0.01, seed=3)
        else:
            q_log, tau_log = res.q_a, res.tau
        idn = ident.identify(
            nominal,
            res.t,
            q_log,
            tau_log,
            method="wls",
            smoothing=fr.smoothing,
            cutoff=None if noisy else 50.0,  # the default 20 Hz; exact logs allow more
        )
        pred = idn.predict(qv[sel], qdv[sel], qddv[sel])
        err = np.sqrt(((pred - tau_true) ** 2).mean(axis=0)) / np.sqrt((tau_true**2).mean(axis=0))
        out[label] = {
            "relative_rms_error": err.tolist(),
            "condition": idn.condition,
            "residual_rms": idn.residual_rms.tolist(),
        }
    out["seconds"] = time.perf_counter() - t0
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs (the tests' size)")
    ap.add_argument("--kinds", nargs="+", default=["3-RRR", "3-RPR", "five-bar"])
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "out"))
    args = ap.parse_args()
    rows = [run_kind(k, args.quick) for k in args.kinds]
    print("| kind | exact log: error per joint [%] | 1 % noise, quantised: error per joint [%] |")
    print("|---|---|---|")
    for r in rows:
        ex = ", ".join(f"{100 * e:.3g}" for e in r["exact"]["relative_rms_error"])
        se = ", ".join(f"{100 * e:.3g}" for e in r["sensors"]["relative_rms_error"])
        print(f"| {r['kind']} | {ex} | {se} |")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "identification.json").write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
