"""Write your own controller: computed torque with an integral term, against CTC.

Run: ``python examples/controller.py`` (from any folder). Defines a new
controller by subclassing :class:`planar_pm.Controller`, runs it and the
paper's CTC (eq. 60) on the paper's 3-RRR plant with the friction of eq. 63,
and prints their tracking errors; then the same law at 500 Hz, and a run that
fails on purpose to show what a fault leaves; last, the paper's three laws
built with every parameter spelled out. ``PLANAR_PM_EXAMPLES_QUICK=1`` runs
2 s instead of 12 s.
"""

# [setup]
import os

import numpy as np

import planar_pm as pp

QUICK = os.environ.get("PLANAR_PM_EXAMPLES_QUICK") == "1"
DURATION = 2.0 if QUICK else 12.0  # [s]; one lap of the circle of eq. 62 is 6 s
T_FROM = DURATION / 2  # errors after the transient: the second half [s]
# [/setup]


# [define]
class PIDComputedTorque(pp.Controller):
    """Computed torque with an integral term on the joint errors.

    ``tau_a = M_a (qdd_da + Kv edot + Kp e + Ki int e) + C_a qd_a + g_a`` with the
    nominal model's ``M_a``, ``C_a``, ``g_a`` (eq. 27) at the measured state: CTC
    (eq. 60) plus ``Ki int e``, which removes the steady part of what the model
    lacks (friction, payload). The error dynamics ``s^3 + Kv s^2 + Kp s + Ki`` are
    stable for ``Kv Kp > Ki``.

    Args:
        robot: The controller's nominal robot.
        Kp: Proportional gain [1/s^2].
        Kv: Derivative gain [1/s].
        Ki: Integral gain [1/s^3].
        dt: Sampling period [s].
    """

    name = "pid_ctc"  # the result's controller name (tables, figures)

    def __init__(self, robot, Kp=50.0, Kv=25.0, Ki=400.0, dt=1e-3):
        super().__init__(dt)  # checks and sets self.dt
        self.robot = robot  # simulate maps a task path to joints with this robot
        self.Kp, self.Kv, self.Ki = float(Kp), float(Kv), float(Ki)
        self._data = robot.create_data()  # own scratch: never the plant's
        self.reset()

    def reset(self):
        """Zero the integral and forget the configuration (before every run)."""
        n = self.robot.n_active
        self._integral, self._e, self._q = np.zeros(n), np.zeros(n), None

    def initialize(self, q0):
        """Start forward kinematics from the plant's configuration ``q0`` (its assembly mode)."""
        self._q = np.array(q0, dtype=float)

    def step(self, t, q_a, qd_a, ref):
        """The effort held over the next period, from the measured ``q_a``, ``qd_a``."""
        e = ref.q - q_a  # eq. 31
        u = ref.qdd + self.Kv * (ref.qd - qd_a) + self.Kp * e + self.Ki * self._integral
        # M_a u + C_a qd_a + g_a of the nominal robot, assembled from the last configuration
        tau, self._q = self.robot.inverse_dynamics_and_configuration(
            q_a, qd_a, u, q_guess=self._q, data=self._data
        )
        self._integral = self._integral + e * self.dt  # states advance once per call
        self._e = e
        return tau

    def signals(self):
        """Recorded every period as ``result.signals[name]``."""
        return {"e": self._e, "integral": self._integral}

    def settings(self):
        """Stored as ``result.meta["controller_settings"]``."""
        return {**super().settings(), "Kp": self.Kp, "Kv": self.Kv, "Ki": self.Ki}


# [/define]


# [run]
def rms(result):
    """Joint RMS errors [mrad] and x, y RMS errors [mm] after ``T_FROM``."""
    k = result.t >= T_FROM
    joint = 1e3 * np.sqrt(np.mean(result.e[k] ** 2, axis=0))
    xy = 1e3 * np.sqrt(np.mean(result.X_error[k, :2] ** 2, axis=0))
    return joint, xy


model = pp.RRR3Robot.paper()  # the controllers' nominal robot
X0 = [0.528, 0.368, np.pi / 2]  # the paper's start A0, at the path's orientation
results = {}
for controller in (pp.CTC(model), PIDComputedTorque(model)):  # CTC: eq. 60
    plant = pp.Plant(pp.RRR3Robot.paper(), friction=pp.Friction.paper())  # the true robot, eq. 63
    result = pp.simulate(plant, controller, pp.Circle.paper(), DURATION, X0=X0)
    results[result.controller] = result
    joint, xy = rms(result)
    print(f"{result.controller:8s} joint RMS {joint.round(3)} mrad, x, y RMS {xy.round(3)} mm")
print("recorded signals:", sorted(results["pid_ctc"].signals))
print("settings:", results["pid_ctc"].meta["controller_settings"])
# [/run]

# [zoh]
slow = PIDComputedTorque(model, dt=2e-3)  # samples at 500 Hz, effort held 2 ms
plant = pp.Plant(pp.RRR3Robot.paper(), friction=pp.Friction.paper())
result = pp.simulate(plant, slow, pp.Circle.paper(), DURATION, X0=X0, sim_dt=5e-4)
print(f"pid_ctc at 500 Hz: {len(result)} rows, joint RMS {rms(result)[0].round(3)} mrad")
# [/zoh]


# [fault]
class LosesItsSensor(PIDComputedTorque):
    """Raises after 0.1 s, as a controller with a bug would."""

    def step(self, t, q_a, qd_a, ref):
        """Fail at ``t >= 0.1`` s."""
        if t >= 0.1:
            raise RuntimeError("encoder 2 not responding")
        return super().step(t, q_a, qd_a, ref)


try:
    pp.simulate(pp.Plant(model), LosesItsSensor(model), pp.Circle.paper(), DURATION, X0=X0)
except pp.SimulationError as exc:
    partial = exc.result  # what was computed before the fault
    print("fault:", exc)
    print(f"  cause {exc.__cause__!r}; record: {partial.status}, {len(partial)} rows")
    print(f"  up to t = {partial.t[-1]:.3f} s, last joint errors {partial.e[-1]} rad")
# [/fault]

# [paper]
ctc = pp.CTC(model, Kp=50.0, Kv=25.0)  # eq. 60; gains a number or one per joint
sctc = pp.SCTC(model, Kp=50.0, Kv=25.0, sigma=0.1)  # eqs. 31-36, 61
asctc = pp.ASCTC(  # eqs. 37-55, the paper's values (the defaults)
    model,
    Kp=50.0,
    Kv=25.0,
    sigma=0.1,
    mu=0.0015,  # learning rate of the weights, eq. 48; a number or one per joint
    eta=0.01,  # learning rate of the error compensators, eq. 49; likewise
    w0=0.01,  # initial weights W_i(0)
    width=0.25,  # RBF width m of eq. 41 [rad] (not in the paper)
    centers=None,  # the 5 x 5 grid of (-0.5, -0.25, 0, 0.25, 0.5), L = 25
    Q=np.eye(2),  # Q of eq. 55, one (2, 2) for every joint (not in the paper)
    dt=1e-3,  # sampling period [s]
)
print("ASCTC: P_1 of eq. 55 =", asctc.P[0].round(4).tolist(), "; L =", asctc.rbf.size)
# [/paper]
