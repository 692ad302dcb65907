"""The plant: the true closed chain, with friction, disturbances and model error.

Run: ``python examples/plants.py`` (from any folder). Steps a plant by hand
(free motion keeps its energy), then tracks the paper's circle with CTC on
plants that differ from the controller's model: friction (eq. 63),
disturbances (shipped and one's own), effort limits and a heavier robot.
``PLANAR_PM_EXAMPLES_QUICK=1`` runs 1 s per case instead of 6 s.
"""

# [setup]
import math
import os
from dataclasses import dataclass

import numpy as np

import planar_pm as pp

QUICK = os.environ.get("PLANAR_PM_EXAMPLES_QUICK") == "1"
DURATION = 1.0 if QUICK else 6.0  # [s] per tracking run
np.set_printoptions(precision=4, suppress=True)
# [/setup]

# [by-hand]
plant = pp.Plant(pp.RRR3Robot.paper())  # no friction, no disturbance
plant.reset([0.49, 0.37, math.pi / 2], Xdot0=[0.05, 0.0, 0.2])  # pose [m, m, rad], velocity
energy = plant.kinetic_energy()  # [J]
for _ in range(500):  # 0.5 s of free motion, 1 ms RK4 steps, zero effort held
    plant.step([0.0, 0.0, 0.0], 1e-3)
q_a, qd_a = plant.measure()  # what a controller sees
print(f"t = {plant.t:.3f} s: q_a {q_a} rad, pose {plant.pose()}")
print(
    f"kinetic energy kept to {abs(plant.kinetic_energy() - energy) / energy:.1e} relative,"
    f" loop-closure residual {plant.residual():.1e} m"
)
# [/by-hand]

# [friction]
paper = pp.Friction.paper()  # eq. 63: 0.5 sgn(qd) + 0.4 qd [N m]
authors = pp.Friction.authors()  # 0.4 sat(qd / 0.01) + 0.5 qd: the authors' Simulink model
print("eq. 63 at qd = (0.1, 0, -0.1) rad/s:", paper.torque([0.1, 0.0, -0.1]), "N m")
print("smoothed at qd = 0.005 rad/s:", authors.torque([0.005]), "N m")
per_joint = [pp.Friction(0.5, 0.4), pp.Friction(0.6, 0.4), pp.Friction(0.5, 0.3)]
# [/friction]


# [own-disturbance]
@dataclass(frozen=True)
class Sinusoid:
    """``d_a(t) = amplitude sin(2 pi f t)`` on every actuated joint [N m]."""

    amplitude: float = 0.2  # [N m]
    frequency: float = 2.0  # [Hz]

    def __call__(self, t):
        """The disturbance (3,) at time ``t`` [s]."""
        return np.full(3, self.amplitude * math.sin(2 * math.pi * self.frequency * t))


# [/own-disturbance]

# [model-error]
model = pp.RRR3Robot.paper()  # what the controller believes
heavier = pp.RRR3Params.paper().with_scaled_masses(1.2).with_payload(2.0, 0.02)
true_robot = pp.RRR3Robot.from_params(heavier)  # links 20 % heavier, a 2 kg, 0.02 kg m^2 payload
print(f"platform mass: model {model.params.mp} kg, plant {true_robot.params.mp} kg")
# [/model-error]

# [compare]
cases = {
    "exact": pp.Plant(pp.RRR3Robot.paper()),
    "friction eq. 63": pp.Plant(pp.RRR3Robot.paper(), friction=paper),
    "per-joint friction": pp.Plant(pp.RRR3Robot.paper(), friction=per_joint),
    "constant 0.5 N m": pp.Plant(
        pp.RRR3Robot.paper(), disturbance=pp.ConstantDisturbance((0.5, 0.5, 0.5))
    ),
    "step at 0.5 s": pp.Plant(
        pp.RRR3Robot.paper(), disturbance=pp.StepDisturbance(0.5, (0.5, 0, -0.5))
    ),
    "own sinusoid": pp.Plant(pp.RRR3Robot.paper(), disturbance=Sinusoid()),
    "limit 0.8 N m": pp.Plant(pp.RRR3Robot.paper(), friction=paper, torque_limit=0.8),
    "model error": pp.Plant(true_robot),  # frictionless: the model error alone
}
X0 = [0.528, 0.368, math.pi / 2]  # the paper's start A0
results = {}
for name, plant in cases.items():
    result = results[name] = pp.simulate(plant, pp.CTC(model), pp.Circle.paper(), DURATION, X0=X0)
    k = result.t >= DURATION / 2  # the second half
    rms = 1e3 * np.sqrt(np.mean(result.e[k] ** 2, axis=0))
    clipped = np.mean(result.tau != result.tau_applied)
    print(f"{name:18s} joint RMS {rms.round(3)} mrad, efforts clipped {100 * clipped:4.1f} %")
print("the record keeps the disturbance:", results["own sinusoid"].meta["plant"]["disturbance"])
# [/compare]
