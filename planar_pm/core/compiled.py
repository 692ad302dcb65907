"""Which path runs the closed-chain hot path: the compiled core or the Python reference.

The compiled core (``planar_pm._compiled``, ``csrc/closed_chain.cpp``) is
built with the package by scikit-build-core against the Pinocchio C++
library of the installed ``pin`` wheel. For every robot the generic core
loads (``3d`` and ``6d`` loops) it implements assembly by Newton on the
kept closure rows, the projected inverse dynamics (paper eqs. 18-27: the
controllers' one call per step), forward dynamics, the matrices of
:meth:`planar_pm.State.dynamics`, batched inverse and forward dynamics
over N states on every core; the per-sample motion of a reference
(``motion_batch``: velocities, accelerations, singularity margins); the
plant's RK4 step (:class:`planar_pm.Plant`) on the planar kernel or over
``constraintDynamics``; and the closed loop of :func:`planar_pm.simulate`
(``csrc/closed_loop.hpp``): the built-in controllers' laws with the plant,
the hold and the record in C++, one run or many on threads
(:func:`planar_pm.simulate_many`), or the same loop around a Python
controller.
The Python implementation (:mod:`planar_pm.core.robot`,
:mod:`planar_pm.sim.plant`, :mod:`planar_pm.sim.simulation`) stays the
reference; the tests compare both on every shipped robot and on robots
loaded from their files.

The Python path runs instead:

* when the extension is not built (a source install without a C++
  compiler): one warning at import;
* when it was built against another Pinocchio than the one imported (the
  C++ objects would not match): one warning naming both versions;
* when ``PLANAR_PM_BACKEND=python`` is set (no warning): the reference, for
  comparisons; ``data.compiled = False`` does it for one
  :class:`planar_pm.RobotData`;
* when the compiled Newton method does not converge, or an input is bad
  (the Python path then raises the library's error with every detail);
* for a kind with its own forward kinematics, when ``q_guess`` is far from
  closing the loops (:data:`FAR`): the kind's method assembles, so both
  paths reach the same assembly mode;
* for the plant, with a disturbance of one's own (a Python callable), and
  for the loop, with a :class:`planar_pm.Plant` subclass that changes what
  the loop calls.

:data:`BACKEND` says which (``"compiled"`` or ``"python"``) and
:data:`REASON` why; ``planar-pm info`` and the benchmarks print both.

One compiled chain per :class:`planar_pm.RobotData`, one user at a
time: a batch releases the GIL, and another thread calling with the same
data meanwhile gets :class:`planar_pm.InvalidInputError` (give each thread
its own ``robot.create_data()``, as for the Python path).
"""

from __future__ import annotations

import enum
import os
import warnings
from typing import Any

import numpy as np
import pinocchio as pin

from planar_pm.core.numerics import FK_TOL

_module: Any = None
#: ``"compiled"`` or ``"python"``.
BACKEND = "python"
#: Why the Python path runs (empty when the compiled one does).
REASON = ""

if os.environ.get("PLANAR_PM_BACKEND", "").strip().lower() == "python":
    REASON = "PLANAR_PM_BACKEND=python"
else:
    try:
        import importlib

        _compiled: Any = importlib.import_module("planar_pm._compiled")
    except ImportError as exc:
        REASON = f"the compiled core is not built ({exc})"
        warnings.warn(
            f"planar_pm: {REASON}; running the Python path (install with a C++ compiler "
            "to build it)",
            RuntimeWarning,
            stacklevel=2,
        )
    else:
        if _compiled.pinocchio_version != pin.__version__:
            REASON = (
                f"the compiled core was built against Pinocchio {_compiled.pinocchio_version}, "
                f"this is Pinocchio {pin.__version__}"
            )
            warnings.warn(
                f"planar_pm: {REASON}; running the Python path (reinstall planar_pm to rebuild it)",
                RuntimeWarning,
                stacklevel=2,
            )
        else:
            _module = _compiled
            BACKEND = "compiled"


def describe() -> str:
    """One line: the backend, and why or against which Pinocchio."""
    if BACKEND == "compiled":
        return f"compiled (Pinocchio {_module.pinocchio_version}, Eigen {_module.eigen_version})"
    return f"python ({REASON})"


def closed_chain(robot: Any, planar: bool = True) -> Any:
    """A new compiled ``ClosedChain`` of ``robot``, or ``None`` (Python path).

    Args:
        robot: A :class:`planar_pm.ParallelRobot`.
        planar: Use the planar kernel (2-D Newton-Euler, see
            :func:`planar_spec`) where the chain is planar and its loops are
            ``3d`` with ``x, y`` rows; ``False``: Pinocchio's algorithms
            throughout (the tests compare both).
    """
    if _module is None:
        return None
    loops = [
        (int(lf.a), int(lf.b), lf.type == "6d", [int(r) for r in lf.rows])
        for lf in robot.loop_frames
    ]
    cc = _module.ClosedChain(
        robot.model.saveToString(),
        loops,
        [int(i) for i in robot.active_index],
        [int(i) for i in robot.dependent_index],
    )
    spec = planar_spec(robot) if planar else None
    if spec is not None:
        cc.set_planar(*spec)
    if robot.has_own_assembly:  # a kind's own forward kinematics: compiled Newton near the guess
        cc.set_far(FAR * _extent(robot))
    program = robot._pose_program()
    if program is not None:  # a task pose as the guess: its configuration in C++ too
        cc.set_pose_start(
            int(robot._task_id),
            [int(r) for r in robot._task_rows],
            np.asarray(program, dtype=float).reshape(-1, 12),
            robot.home_configuration,
            FK_TOL,
            50,
        )
    return cc


#: For a kind with its own forward kinematics (a closed form, the 3-RRR's
#: Newton on the platform pose), a compiled call whose start (``q_guess``
#: with ``q_a`` in place) leaves the loops open by more than this fraction
#: of the robot's extent hands the assembly to the Python path: from that
#: far, Newton on the full configuration may reach another assembly mode
#: than the kind's method. A control period's step opens them by 1e-6-1e-4
#: of it. (For a robot from files both paths run the same Newton method.)
FAR = 1e-2


class Status(enum.IntEnum):
    """The status a compiled call returns (``csrc/closed_chain.cpp``'s ``kOk``, ...).

    On any but :attr:`OK` the caller runs the Python path, which raises the
    library's error with every detail (so both paths fail alike); on
    :attr:`BUSY` it raises :func:`busy`'s error at once.
    """

    #: Done.
    OK = 0
    #: Newton did not converge.
    NO_CONVERGENCE = 1
    #: ``G_u`` singular (a parallel singularity).
    SINGULAR = 2
    #: A closure row the solve does not keep is not closed.
    ROW_OPEN = 3
    #: ``M_a`` numerically singular.
    SINGULAR_MASS = 4
    #: An input of the wrong size, or not finite.
    BAD_INPUT = 5
    #: The start is far from closing the loops (a kind's own method assembles).
    FAR = 6
    #: The chain is in use by another thread (a batch).
    BUSY = 7
    #: The result is not finite for finite input (it overflowed); the Python
    #: path raises :class:`planar_pm.InputOverflowError`.
    OVERFLOW = 8
    #: A task pose as the guess, but no compiled way to make it a
    #: configuration (no task frame, or a kind's closed form without a
    #: program: the robot's ``_pose_program`` hook).
    NO_POSE_START = 9


#: :attr:`Status.BUSY` as a plain int, for the hot paths' comparisons.
BUSY = int(Status.BUSY)
#: :attr:`Status.OVERFLOW` as a plain int.
OVERFLOW = int(Status.OVERFLOW)


def _extent(robot: Any) -> float:
    """The largest distance of a joint from the origin at home [m] (1 if none)."""
    d = robot.model.createData()
    pin.forwardKinematics(robot.model, d, robot.home_configuration)
    ext = max((float(np.linalg.norm(M.translation)) for M in d.oMi), default=0.0)
    return ext if ext > 0.0 else 1.0


def busy(data: Any) -> Exception:
    """The library's error for a :class:`planar_pm.RobotData` used by two threads at once.

    Args:
        data: The :class:`planar_pm.RobotData` in use (named in the error).

    Returns:
        The :class:`planar_pm.InvalidInputError` to raise.
    """
    from planar_pm.errors import InvalidInputError

    return InvalidInputError(
        "data",
        data,
        "in use by another thread (a batch of the compiled core): give each thread its own "
        "robot.create_data()",
    )


def planar_spec(robot: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """The arrays of the compiled planar kernel, or ``None`` where it does not apply.

    A planar chain (:class:`planar_pm.core.planar.PlanarChain`: revolute
    axes along the normal, prismatic axes and placements in the plane) moves
    as 2-D rigid bodies, and its inverse dynamics is a 2-D Newton-Euler pass
    of a few hundred flops, where Pinocchio's 3-D algorithms cost about a
    microsecond each. Returned: per joint (parent, 2-D placement, revolute,
    axis sign, prismatic axis, v index, mass, centre of mass, inertia about
    the normal), per loop the two frames (joint, 2-D offset), the in-plane
    gravity and the loops' constant height differences. ``None`` for a
    chain that is not planar, a ``6d`` loop, or a kept ``z`` row.

    Args:
        robot: A :class:`planar_pm.ParallelRobot`.
    """
    from planar_pm.core import analysis
    from planar_pm.core.planar import _planar_placement

    if any(lf.type != "3d" or any(r > 1 for r in lf.rows) for lf in robot.loop_frames):
        return None
    chain = analysis.planar_chain(robot)
    if chain is None:
        return None
    model = robot.model
    joints = np.empty((model.njoints - 1, 16))
    for jl, jt in enumerate(chain._joints):
        inertia = model.inertias[jl + 1]
        joints[jl] = [
            jt.parent,
            *np.asarray(jt.R0).ravel(),
            *jt.t0,
            float(jt.revolute),
            jt.sign,
            *jt.axis,
            chain._vidx[jl],
            float(inertia.mass),
            *np.asarray(inertia.lever)[:2],
            float(np.asarray(inertia.inertia)[2, 2]),
        ]
    frames = np.empty((len(robot.loop_frames), 6))
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    dz = np.empty(len(robot.loop_frames))
    for k, lf in enumerate(robot.loop_frames):
        row = []
        for fid in (lf.a, lf.b):
            fr = model.frames[fid]
            row += [fr.parentJoint - 1, *_planar_placement(fr.placement)[1]]
        frames[k] = row
        dz[k] = data.oMf[lf.a].translation[2] - data.oMf[lf.b].translation[2]
    gravity = np.array(model.gravity.linear[:2], dtype=float)
    return joints, frames, gravity, dz


def plant_stepper(
    model: Any,
    loops: list,
    baumgarte: tuple[float, float],
    prox: tuple[float, float, int],
    active: list[int],
    friction: list[tuple[float, float, float]],
    disturbance: tuple[int, float, list[float]],
) -> Any:
    """A compiled RK4 step of a plant (:class:`planar_pm.Plant`), or ``None`` (Python path).

    The plant's constrained dynamics (``constraintDynamics``, as
    :class:`planar_pm.ConstrainedDynamics`) with its friction and
    disturbance, in C++.

    Args:
        model: The plant's ``pin.Model`` (the open chain).
        loops: Per loop ``(is_6d, joint1, placement1, joint2, placement2)``:
            whether it is a ``6d`` loop, and each frame's parent joint id
            and placement in it (4 x 4 homogeneous matrix).
        baumgarte: ``(Kp, Kd)`` drift stabilisation of the constraints
            [1/s^2, 1/s].
        prox: ``(accuracy, mu, max_iter)`` of the proximal solver.
        active: Pinocchio ``v`` indices of the actuated joints, in ``q_a``
            order.
        friction: ``(coulomb, viscous, smoothing)`` per actuated joint, the
            :class:`planar_pm.Friction` laws.
        disturbance: ``(kind, t0, torque)``: ``kind`` 0 for none, 1 for a
            constant effort, 2 for one switched on at ``t0`` [s]; ``torque``
            the effort at each actuated joint (n_a,) [N m or N].
    """
    if _module is None:
        return None
    kind, t0, torque = disturbance
    return _module.PlantStepper(
        model.saveToString(),
        loops,
        float(baumgarte[0]),
        float(baumgarte[1]),
        float(prox[0]),
        float(prox[1]),
        int(prox[2]),
        [int(i) for i in active],
        friction,
        int(kind),
        float(t0),
        torque,
    )


def closed_loop(stepper: Any, chain: Any, kind: int, params: dict[str, np.ndarray]) -> Any:
    """A compiled closed loop (``csrc/closed_loop.hpp``'s ``ClosedLoop``), or ``None``.

    One run of a built-in controller's law on a plant's compiled step: the
    law calls ``chain`` (the controller's nominal robot), the loop steps
    ``stepper`` (:func:`plant_stepper`); :func:`planar_pm.simulate` binds the
    record's arrays and runs it, :func:`planar_pm.simulate_many` runs many on
    threads (:func:`run_many`).

    Args:
        stepper: The plant's compiled step.
        chain: The nominal robot's compiled chain, or ``None`` for a law that
            calls none (an LQR).
        kind: The law (0 CTC, 1 SCTC, 2 ASCTC, 3 LQR, 4 Slotine-Li).
        params: The law's parameters by name (2-D float arrays).
    """
    if _module is None or stepper is None:
        return None
    return _module.ClosedLoop(stepper, chain, int(kind), params)


def run_many(loops: list, threads: int) -> None:
    """Run bound compiled loops on ``threads`` threads (0: every core), the GIL released.

    Each loop's ``status`` and ``message`` tell how its run ended; a Ctrl-C
    stops them all and raises :class:`KeyboardInterrupt` here.

    Args:
        loops: Bound ``ClosedLoop`` objects (:func:`closed_loop`).
        threads: Threads to share them among.
    """
    _module.run_many(loops, int(threads))


def step_plants(
    steppers: list,
    Q: np.ndarray,
    V: np.ndarray,
    TAU: np.ndarray,
    T: np.ndarray,
    h: float,
    sub: int,
    tolerances: tuple[float, float],
    threads: int,
    out: tuple[np.ndarray, ...] | None = None,
) -> tuple[np.ndarray, ...]:
    """One control period of N plants at once, the GIL released (``planar_pm.envs``).

    Plant ``i`` takes ``sub`` RK4 steps of ``h`` from ``(Q[i], V[i])`` at
    ``T[i]`` with ``TAU[i]`` held, each followed by the residual check of
    :meth:`planar_pm.Plant.step` (a projection on the plant's chain above
    ``project_tol``), in place; then its two singularity margins where its
    stepper has ``set_margins``.

    Args:
        steppers: The plants' compiled steps, each once.
        Q: Configurations (N, nq), C order, updated in place.
        V: Velocities (N, nv), C order, updated in place.
        TAU: Efforts (N, n_a), after the limits.
        T: Times (N,) [s], updated in place.
        h: RK4 step [s].
        sub: Steps per period.
        tolerances: ``(project_tol, residual_tol)`` [m].
        threads: Threads to share the plants among (0: every core).
        out: The five result arrays to fill (as returned), or ``None``: new ones.

    Returns:
        ``(status, residual, projections, done, margins)`` per plant: status 0
        done, 1 a non-finite state (not taken), 2 the residual above
        ``residual_tol``, 3 a projection the chain does not make (the caller's,
        after ``done`` steps); margins (N, 2), NaN where none were computed.
    """
    n = len(steppers)
    if out is None:
        out = (
            np.zeros(n, dtype=np.int32),
            np.zeros(n),
            np.zeros(n, dtype=np.int32),
            np.zeros(n, dtype=np.int32),
            np.full((n, 2), np.nan),
        )
    status, res, proj, done, margins = out
    _module.step_plants(
        steppers,
        Q,
        V,
        TAU,
        T,
        float(h),
        int(sub),
        float(tolerances[0]),
        float(tolerances[1]),
        status,
        res,
        proj,
        done,
        margins,
        int(threads),
    )
    return out
