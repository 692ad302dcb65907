"""Reference trajectories: the shipped ones, your own, and the joint reference.

Run: ``python examples/trajectories.py`` (from any folder). Builds each
shipped task trajectory, a plain function of a scalar time and a class of
one's own, maps them to the actuated joints, checks a path that leaves the
workspace, and tracks a function with CTC. ``PLANAR_PM_EXAMPLES_QUICK=1``
tracks 1 s instead of 4 s.
"""

# [setup]
import math
import os

import numpy as np

import planar_pm as pp

QUICK = os.environ.get("PLANAR_PM_EXAMPLES_QUICK") == "1"
DURATION = 1.0 if QUICK else 4.0  # [s] of the tracking run
np.set_printoptions(precision=4, suppress=True)
robot = pp.RRR3Robot.paper()  # task (x_P, y_P, phi) [m, m, rad]
# [/setup]

# [shipped]
circle = pp.Circle.paper()  # eq. 62: centre (0.49, 0.37) m, r = 0.03 m, pi/3 rad/s, phi = pi/2
tilted = pp.Circle(center=(0.5, 0.3), radius=0.05, omega=1.0, phi=0.2, phase=math.pi / 2)
line = pp.Line(start=(0.49, 0.37, 0.0), end=(0.55, 0.40, 0.1), duration=2.0, t0=0.5)
move = pp.Quintic(start=(0.49, 0.37, 0.0), end=(0.55, 0.40, 0.1), duration=2.0)
point = pp.Circle(center=(0.125, 0.3), radius=0.04, phi=None)  # (x, y) only: the five-bar
paths = {"circle": circle, "tilted": tilted, "line": line, "quintic": move, "point": point}
for name, path in paths.items():
    print(f"{name:8s} X(1) = {path.position(1.0)}, Xdot(1) = {path.velocity(1.0)}")
print("vectorised: circle.position([0, 1.5, 3]) =\n", circle.position(np.array([0.0, 1.5, 3.0])))
print("quintic at rest at both ends:", move.velocity(0.0), move.acceleration(2.0))
# [/shipped]


# [function]
def figure_eight(t):
    """A figure eight about (0.49, 0.37) m at constant orientation, for a float ``t`` [s]."""
    return [0.49 + 0.03 * math.sin(t), 0.37 + 0.02 * math.sin(2 * t), math.pi / 2]


eight = pp.FunctionTrajectory(figure_eight)  # derivatives by 5-point central differences
exact = np.array([0.03 * math.cos(1.0), 0.04 * math.cos(2.0), 0.0])
print(
    "figure eight: Xdot(1) =",
    eight.velocity(1.0),
    " error:",
    np.abs(eight.velocity(1.0) - exact).max(),
)
# [/function]


# [own]
class Spiral:
    """A spiral out from (0.49, 0.37) m with exact derivatives, written for a scalar ``t``.

    Any object with ``position``, ``velocity`` and ``acceleration`` is a
    :class:`planar_pm.Trajectory`; one that only takes a float is evaluated
    time by time.
    """

    a, w = 0.01, 2.0  # growth [m/s] and angular rate [rad/s]

    def position(self, t):
        """``X(t)``."""
        r = self.a * t
        return np.array([0.49 + r * math.cos(self.w * t), 0.37 + r * math.sin(self.w * t), 0.0])

    def velocity(self, t):
        """``Xdot(t)``."""
        a, w, c, s = self.a, self.w, math.cos(self.w * t), math.sin(self.w * t)
        return np.array([a * c - a * t * w * s, a * s + a * t * w * c, 0.0])

    def acceleration(self, t):
        """``Xddot(t)``."""
        a, w, c, s = self.a, self.w, math.cos(self.w * t), math.sin(self.w * t)
        return np.array(
            [-2 * a * w * s - a * t * w * w * c, 2 * a * w * c - a * t * w * w * s, 0.0]
        )


print("Spiral is a Trajectory:", isinstance(Spiral(), pp.Trajectory))
# [/own]

# [joint]
ref = pp.JointReference(robot, circle)  # q_da by eq. 5, qd_da = J_oz Xdot (eq. 12), qdd_da
sample = ref(1.0)  # a ReferenceSample
print("q_da(1) =", sample.q, " qd_da(1) =", sample.qd, " qdd_da(1) =", sample.qdd)
table = pp.JointReference(robot, Spiral()).tabulate(np.linspace(0.0, 3.0, 301))
print("ReferenceTable of the spiral:", table.q.shape, "; row 100 at t =", table.sample(100).t)
other_mode = pp.JointReference(robot, circle, modes=(1, 1, -1))  # leg 3 on its other elbow
print("leg 3's other elbow: q_da(1) =", other_mode(1.0).q)
# [/joint]

# [check]
too_far = pp.Line(start=(0.49, 0.37, math.pi / 2), end=(1.2, 0.37, math.pi / 2), duration=2.0)
try:
    pp.JointReference(robot, too_far).check(duration=2.0)  # every 1 ms
except pp.ReferencePathError as exc:  # simulate runs the same check before a run
    print(f"the path fails at t = {exc.t:.3f} s, pose {exc.pose}")
    print(f"  leg index {exc.leg} (leg {exc.leg + 1} in messages): {exc.cause}")
# [/check]

# [track]
plant = pp.Plant(pp.RRR3Robot.paper(), friction=pp.Friction.paper())
result = pp.simulate(plant, pp.CTC(robot), figure_eight, DURATION)  # a plain function works
print(f"tracked the figure eight for {result.t[-1]:g} s: final joint errors {result.e[-1]} rad")
# [/track]
