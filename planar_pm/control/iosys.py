"""The closed chain for python-control: a linear ``StateSpace`` and a ``NonlinearIOSystem``.

:func:`state_space` turns a :class:`planar_pm.LinearModel` (from
:meth:`planar_pm.ParallelRobot.linearize`: exact ``A``, ``B`` along the
loops) into a ``control.StateSpace`` with named states ``q[joint]``,
``qd[joint]``, inputs ``tau[joint]`` and outputs the states; its variables
are the deviations from the operating point. :func:`nonlinear_system`
wraps a robot as a ``control.NonlinearIOSystem`` (the state ``(q_a,
qd_a)``, the frictionless or frictional forward dynamics of the closed
chain), whose linearisation by python-control's finite differences agrees
with :meth:`~planar_pm.ParallelRobot.linearize` to its step size. Needs the
``lin`` extra (``pip install 'planar_pm[lin]'``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from planar_pm.core.derivatives import LinearModel
from planar_pm.core.robot import ParallelRobot
from planar_pm.errors import InvalidInputError


def _control() -> Any:
    try:
        import control
    except ImportError as exc:  # pragma: no cover - the lin extra is installed by make install
        why = f"python-control is not installed (pip install 'planar_pm[lin]'): {exc}"
        raise InvalidInputError("control", None, why) from exc
    return control


def signal_names(robot: ParallelRobot) -> tuple[list[str], list[str]]:
    """The state names ``q[joint]``, ``qd[joint]`` and the input names ``tau[joint]``.

    Args:
        robot: The robot.
    """
    joints = list(robot.active_joints)
    return [f"q[{j}]" for j in joints] + [f"qd[{j}]" for j in joints], [f"tau[{j}]" for j in joints]


def state_space(robot: ParallelRobot, model: LinearModel) -> Any:
    """``model`` as a ``control.StateSpace`` (deviation variables), outputs the states.

    Continuous for ``model.dt is None``, else discrete with that period.

    Args:
        robot: The robot the model is of (for the signal names).
        model: :meth:`planar_pm.ParallelRobot.linearize`'s result.
    """
    ct = _control()
    states, inputs = signal_names(robot)
    n = len(states)
    return ct.ss(
        model.A,
        model.B,
        np.eye(n),
        np.zeros((n, len(inputs))),
        dt=0 if model.dt is None else model.dt,
        states=states,
        inputs=inputs,
        outputs=list(states),
        name=f"{robot.name}_linear",
    )


def nonlinear_system(robot: Any, friction: Any = None) -> Any:
    """A robot or a plant as a ``control.NonlinearIOSystem``: ``d/dt (q_a, qd_a) = (qd_a, qdd_a)``.

    ``qdd_a`` is :meth:`planar_pm.ParallelRobot.forward_dynamics` at ``tau_a
    - F(qd_a)`` (``F`` the friction law, if any), assembled from the last
    configuration it assembled (so that it stays in one assembly mode; it
    starts from the home configuration). Given a :class:`planar_pm.Plant`,
    its true robot, its friction law per joint and its disturbance
    (``tau_a - F(qd_a) - d_a(t)``, the plant's equation), in the actuated
    coordinates. Outputs: the state.

    Args:
        robot: The robot, or a :class:`planar_pm.Plant`.
        friction: A :class:`planar_pm.Friction` at every joint, or ``None``
            (with a plant: its own; this argument must then be ``None``).
    """
    from planar_pm.sim.plant import Plant

    ct = _control()
    disturbance = None
    if isinstance(robot, Plant):
        if friction is not None:
            raise InvalidInputError("friction", friction, "a plant brings its own friction")
        plant, robot = robot, robot.robot
        laws = list(plant.frictions)
        disturbance = plant.disturbance

        def loss(qd: np.ndarray, t: float) -> np.ndarray:
            f = np.array([law.scalar(w) for law, w in zip(laws, qd.tolist())])
            return f if disturbance is None else f + np.asarray(disturbance(t), dtype=float)

    elif isinstance(robot, ParallelRobot):

        def loss(qd: np.ndarray, t: float) -> np.ndarray:
            return np.zeros(qd.size) if friction is None else friction.torque(qd)

    else:
        raise InvalidInputError("robot", robot, "expected a planar_pm robot or plant")
    states, inputs = signal_names(robot)
    n = robot.n_active
    data = robot.create_data()
    last = {"q": robot.home_configuration}

    def update(t: float, x: np.ndarray, u: np.ndarray, params: object = None) -> np.ndarray:
        qa, qda = x[:n], x[n:]
        tau = np.asarray(u, dtype=float) - loss(qda, t)
        fdd = robot.forward_dynamics(qa, qda, tau, q_guess=last["q"], data=data)
        last["q"] = robot.full_configuration(qa, q_guess=last["q"], data=data)
        return np.concatenate((qda, fdd))

    return ct.nlsys(
        update,
        lambda t, x, u, params=None: x,
        states=states,
        inputs=inputs,
        outputs=list(states),
        name=robot.name,
    )
