"""Exact derivatives of the closed chain in its actuated coordinates, and their checks.

Run: ``python examples/derivatives.py`` (from any folder). For the five-bar
in its vertical plane: the Jacobians of the forward dynamics at one state,
their agreement with central differences of the library's own forward
dynamics (re-assembled at every point), the identity ``dqdd_dtau = M_a^-1``,
and the linear model ``xdot = A x + B u`` of the state ``x = (q_a, qd_a)``
they give at rest: with the holding torques frozen the pose is unstable
(real eigenvalues of both signs), which a feedback law has to fix.
"""

# [setup]
import control  # python-control (the lin extra): the design tools
import numpy as np

import planar_pm as pp
from planar_pm.control import iosys

np.set_printoptions(precision=4, suppress=True)
robot = pp.load_robot("five-bar")  # RR-RR, in a vertical plane (gravity -y)
X = np.array(robot.defaults.start)  # end point E [m]
q = robot.pose_configuration(X)  # the full configuration there
q_a = q[robot.active_index]
qd_a = np.array([0.2, -0.1])  # actuated rates [rad/s]
tau_a = robot.inverse_dynamics(q_a, qd_a, np.zeros(2), q_guess=q)  # holds qdd_a = 0
# [/setup]

# [derivatives]
D = robot.forward_dynamics_derivatives(q_a, qd_a, tau_a, q_guess=q)
print("qdd_a      =", D.qdd_a, "(zero: tau_a holds the state)")
print("dqdd_dq    =\n", D.dqdd_dq)
print("dqdd_dqd   =\n", D.dqdd_dqd)
print("dqdd_dtau  =\n", D.dqdd_dtau)
# [/derivatives]

# [check]
h = 1e-6


def qdd(x, xd, t):
    """The library's forward dynamics, re-assembled at each point."""
    return robot.forward_dynamics(x, xd, t, q_guess=q)


fd_q = np.column_stack([(qdd(q_a + h * e, qd_a, tau_a) - qdd(q_a - h * e, qd_a, tau_a)) / (2 * h)
                        for e in np.eye(2)])  # fmt: skip
fd_v = np.column_stack([(qdd(q_a, qd_a + h * e, tau_a) - qdd(q_a, qd_a - h * e, tau_a)) / (2 * h)
                        for e in np.eye(2)])  # fmt: skip
M_a = robot.inverse_dynamics_derivatives(q_a, qd_a, D.qdd_a, q_guess=q).dtau_dqdd
print("central differences, largest relative error:",
      f"dq {np.abs(D.dqdd_dq - fd_q).max() / np.abs(fd_q).max():.1e},",
      f"dqd {np.abs(D.dqdd_dqd - fd_v).max() / np.abs(fd_v).max():.1e}")  # fmt: skip
print(f"|dqdd_dtau M_a - I| = {np.abs(D.dqdd_dtau @ M_a - np.eye(2)).max():.1e}")
# [/check]

# [linear]
at_rest = robot.forward_dynamics_derivatives(
    q_a, np.zeros(2), robot.inverse_dynamics(q_a, np.zeros(2), np.zeros(2), q_guess=q),
    q_guess=q,
)  # fmt: skip
n = robot.n_active
A = np.block([[np.zeros((n, n)), np.eye(n)], [at_rest.dqdd_dq, at_rest.dqdd_dqd]])
B = np.vstack([np.zeros((n, n)), at_rest.dqdd_dtau])
print("A =\n", A)
print("B =\n", B)
print("eigenvalues of A at rest, holding torques frozen [1/s]:", np.linalg.eigvals(A))
# [/linear]

# [control]
tau0 = robot.inverse_dynamics(q_a, np.zeros(2), np.zeros(2), q_guess=q)  # holding torques
lin = robot.linearize(q_a, np.zeros(2), tau0, q_guess=q, friction=pp.Friction(0.0, 0.4, 0.0))
ss = iosys.state_space(robot, lin)  # named states q[...], qd[...], inputs tau[...]
K, _, poles = control.lqr(ss, np.diag([100.0, 100.0, 1.0, 1.0]), np.eye(2))
print("LQR gain K =\n", K)
print("closed-loop poles [1/s]:", np.sort_complex(poles))
# [/control]
