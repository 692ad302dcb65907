"""Closed-chain dynamics in the actuated joints: M_a, C_a, g_a, W (paper eqs. 14-27).

Run: ``python examples/dynamics.py`` (from any folder). Prints the matrices at
one state of the paper's 3-RRR, inverse and forward dynamics, the paper's
hand-derived formulas beside the Pinocchio path, a check against Pinocchio's
own ``constraintDynamics`` at random states, and the gravity term of the
five-bar. ``PLANAR_PM_EXAMPLES_QUICK=1`` checks fewer random states.
"""

# [setup]
import os

import numpy as np

import planar_pm as pp

QUICK = os.environ.get("PLANAR_PM_EXAMPLES_QUICK") == "1"
N_STATES = 20 if QUICK else 200  # random states of the constraintDynamics check
np.set_printoptions(precision=4, suppress=True)
# [/setup]

# [state]
robot = pp.RRR3Robot.paper()  # the paper's 3-RRR (Table 1), horizontal
X = np.array([0.528, 0.368, np.pi / 2])  # platform pose (x_P, y_P, phi) [m, m, rad]
q_a = robot.inverse_kinematics(X)  # actuated angles [rad], eq. 5
qd_a = np.array([0.1, 0.0, -0.1])  # actuated rates [rad/s]
qdd_a = np.array([1.0, 0.0, 0.0])  # actuated accelerations [rad/s^2]
# [/state]

# [active]
dyn = robot.active_dynamics(q_a, qd_a, guess=X)  # assembles the chain, then eq. 27
print("M_a [kg m^2] =\n", dyn.M)
print("C_a [kg m^2/s] =\n", dyn.C)
print("g_a [N m] =", dyn.g)  # zero: the 3-RRR is horizontal
print("W (9 x 3), rows [q_a, q_p, X]:\n", dyn.W)
print("q (paper order [q_a, q_p, X]) =", dyn.q)
print("G W = 0 on the manifold:", np.abs(robot.constraint_jacobian(dyn.q) @ dyn.W).max())
# [/active]

# [inverse]
tau = robot.inverse_dynamics(q_a, qd_a, qdd_a, guess=X)  # M_a qdd_a + C_a qd_a + g_a [N m]
print("tau_a [N m] =", tau, " from the matrices:", dyn.torque(qdd_a))
friction = pp.Friction.paper()  # eq. 63: a separate model, added by the caller
print("with the friction of eq. 63 [N m] =", tau + friction.torque(qd_a))
# [/inverse]

# [forward]
qdd_back = robot.forward_dynamics(q_a, qd_a, tau, guess=X)  # M_a^-1 (tau - C_a qd_a - g_a)
print("forward dynamics gives back qdd_a =", qdd_back)
# [/forward]

# [analytic]
q = robot.configuration(q_a, guess=X)  # the assembled 9-vector [q_a, q_p, X], paper order
paper = robot.analytic.active_dynamics(q, qd_a)  # the corrected formulas of eqs. 15-23
dM, dC = np.abs(paper.M - dyn.M).max(), np.abs(paper.C - dyn.C).max()
print(f"formulas - Pinocchio: M_a {dM:.1e} kg m^2, C_a {dC:.1e} kg m^2/s")
print("dyn.q is the same 9-vector:", np.abs(dyn.q - q).max())
try:
    robot.analytic.active_dynamics(q_a, qd_a)  # q_a (3,) is not a configuration
except pp.InvalidInputError as exc:
    print("InvalidInputError:", exc)
printed = robot.analytic.active_dynamics(q, qd_a, printed={"E7"})  # alpha, gamma as printed
print("eq. 15 as printed (E7) is off by", np.abs(printed.M - dyn.M).max(), "kg m^2")
# [/analytic]

# [state-object]
st = robot.state(q_a, qd_a, guess=X)  # assembled and factored once; Pinocchio order
print("State: M_a equal", np.abs(st.M - dyn.M).max(), "; tau", st.inverse_dynamics(qdd_a))
print("State.q is in Pinocchio's order:", st.q, "; to the paper's:", robot.from_pinocchio(st.q))
# [/state-object]

# [check]
cd = pp.ConstrainedDynamics(robot)  # pin.constraintDynamics of the same loops
rng = np.random.default_rng(0)
worst_a = worst_q = 0.0
for _ in range(N_STATES):
    Xk = np.array([0.49, 0.37, np.pi / 2]) + rng.uniform(-0.05, 0.05, 3)
    qa_k, qda_k, tau_k = robot.inverse_kinematics(Xk), rng.normal(size=3), rng.normal(size=3)
    d = robot.active_dynamics(qa_k, qda_k, guess=Xk)
    qdd_a_k = robot.forward_dynamics(qa_k, qda_k, tau_k, guess=Xk)  # the W-projection
    qdd = cd.active(d.q, d.qd, tau_k)  # all 9 accelerations, paper order
    scale = np.abs(qdd).max()
    worst_a = max(worst_a, np.abs(qdd[:3] - qdd_a_k).max() / scale)
    worst_q = max(worst_q, np.abs(qdd - (d.W @ qdd_a_k + d.Wdot @ qda_k)).max() / scale)
print(
    f"{N_STATES} random states against constraintDynamics: qdd_a {worst_a:.1e},"
    f" all of qdd (W qdd_a + Wdot qd_a) {worst_q:.1e} relative"
)
# [/check]

# [batch]
rng = np.random.default_rng(1)
poses = np.array([0.49, 0.37, np.pi / 2]) + rng.uniform(-0.05, 0.05, (N_STATES, 3))
Q = np.array([robot.pose_configuration(P) for P in poses])  # assembled, Pinocchio order
QD, QDD = rng.normal(size=(N_STATES, 3)), rng.normal(size=(N_STATES, 3))
TAU = robot.inverse_dynamics_batch(Q, QD, QDD)  # (N, 3) [N m], the rows in C++
back = robot.forward_dynamics_batch(Q, QD, TAU)  # (N, 3) [rad/s^2]
print(f"batch of {len(Q)}: tau {TAU.shape}, qdd_a back to {np.abs(back - QDD).max():.1e}")
# [/batch]

# [skew]
h = 1e-6  # Mdot_a by a central difference along the motion
M_plus = robot.active_dynamics(q_a + h * qd_a, qd_a, guess=X).M
M_minus = robot.active_dynamics(q_a - h * qd_a, qd_a, guess=X).M
N = (M_plus - M_minus) / (2 * h) - 2 * dyn.C  # property 2: Mdot_a - 2 C_a is skew
print("Mdot_a - 2 C_a: symmetric part", np.abs(N + N.T).max(), "of", np.abs(N).max())
# [/skew]

# [gravity]
five_bar = pp.load_robot("five-bar")  # stands in the vertical plane: gravity along -y
E = five_bar.home_pose  # task pose (x_E, y_E) [m]
st = five_bar.state(five_bar.inverse_kinematics(E), [0.0, 0.0], guess=E)
print("five-bar holding torques g_a [N m] =", st.g, "; M_a =\n", st.M)
print("W in Pinocchio's order, its rows", five_bar.active_index, "the identity:\n", st.W)
tau_fb = five_bar.inverse_dynamics(st.q_a, [0.2, -0.1], [1.0, 0.0], guess=E)  # g_a included
print("five-bar forward dynamics:", five_bar.forward_dynamics(st.q_a, [0.2, -0.1], tau_fb, guess=E))
# [/gravity]
