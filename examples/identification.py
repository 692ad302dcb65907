"""Identify a robot from its logs: excite it, log it, estimate, check on another motion.

Run: ``python examples/identification.py`` (from any folder; writes the
report into ``identification/`` there). The "real robot" is a simulated
five-bar whose links are 20 % heavier than the nominal model's and which
carries 0.3 kg at its end point; its log is what sensors give (encoders
quantised to 2^-16 of a turn, 1 % effort noise). The same steps run on a
real robot's log (``ident.read_log``), or from the command line:
``planar-pm identify LOG --robot five-bar --out DIR``.
"""

# [setup]
import os

import numpy as np

import planar_pm as pp
from planar_pm import ident

quick = os.environ.get("PLANAR_PM_EXAMPLES_QUICK") == "1"
nominal = pp.load_robot("five-bar")
true = pp.load_robot("five-bar", params=nominal.params.with_scaled_masses(1.2)).with_payload(0.3)
friction = pp.Friction(*nominal.defaults.friction)
# [/setup]

# [excite]
duration = 3.0 if quick else 8.0
ex = ident.excitation_trajectory(nominal, duration, margin=0.12, velocity_limit=1.5, seed=1)
print(ex, ex.check())
run = pp.simulate(
    pp.Plant(true, friction=friction), pp.CTC(nominal, Kp=400, Kv=40), ex.reference(), duration
)
q_log, tau_log = ident.measured(true, run.q_a, run.tau, noise=0.01, seed=2)
ident.write_log("excitation.csv", (run.t, q_log, tau_log), nominal)  # what a robot would log
# [/excite]

# [identify]
log = ident.read_log("excitation.csv", nominal)
result = ident.identify(nominal, log.t, log.q_a, log.tau_a, method="physical")
print(result.table())
print("residual RMS per joint [N m]:", np.round(result.residual_rms, 5))
identified = result.robot()
# [/identify]

# [check]
# the true, nominal and identified models' efforts along another motion (the demo circle)
demo = pp.simulate(pp.Plant(true, friction=friction), pp.CTC(nominal), nominal.defaults.demo, 2.0)
k = slice(100, -100, 20)
qdd = np.gradient(demo.qd_a, demo.t, axis=0)
for name, model in (("nominal", nominal), ("identified", identified)):
    err = [
        model.inverse_dynamics(demo.q_a[i], demo.qd_a[i], qdd[i])
        - true.inverse_dynamics(demo.q_a[i], demo.qd_a[i], qdd[i])
        for i in range(len(demo.t))[k]
    ]
    tau = [true.inverse_dynamics(demo.q_a[i], demo.qd_a[i], qdd[i]) for i in range(len(demo.t))[k]]
    rel = np.sqrt(np.mean(np.square(err), axis=0)) / np.sqrt(np.mean(np.square(tau), axis=0))
    print(f"{name} model: effort error on the demo circle {np.round(100 * rel, 3)} % per joint")
paths = ident.write_report(result, "identification", log=log)
print("wrote", ", ".join(str(p) for p in paths.values()))
# [/check]
