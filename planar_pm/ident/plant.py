"""Identify a plant as one would a real robot: excite it, log it, estimate, rebuild the model.

:func:`identify_plant` is the whole experiment on a simulated plant: an
optimised excitation (:func:`planar_pm.ident.excitation.excitation_trajectory`,
planned on the nominal robot), tracked on the plant by a stiff CTC of the
nominal model, logged as sensors give it (:func:`planar_pm.ident.identify.measured`),
identified (:func:`planar_pm.ident.identify.identify`, physically consistent
by default) and turned into the identified robot. Configuration files and
studies run it with ``model.identified = true``: the controller then gets
the identified model of the very plant it runs on ("CTC with the identified
model on the true plant" is one key). The results are cached per plant
(its robot's spec and friction) and settings within a process.
"""

from __future__ import annotations

import json
from typing import Any

from planar_pm.core.robot import ParallelRobot
from planar_pm.errors import InvalidInputError

_CACHE: dict[str, Any] = {}
_EXCITATIONS: dict[str, Any] = {}


def identify_plant(
    nominal: ParallelRobot,
    plant: Any,
    *,
    duration: float = 6.0,
    noise: float = 0.01,
    quantise: bool = True,
    method: str = "physical",
    seed: int = 0,
) -> Any:
    """Identify ``plant`` (a :class:`planar_pm.Plant`) by an experiment: an ``Identification``.

    The record of :func:`planar_pm.ident.identify.identify`; its ``robot()``
    is the identified model.

    Args:
        nominal: The nominal robot (the excitation's and the start's).
        plant: The plant to identify (its robot, friction, disturbance).
        duration: The excitation's length [s].
        noise: The efforts' noise, a fraction of their RMS.
        quantise: Quantise the encoders.
        method: ``"physical"`` (default), ``"wls"`` or ``"ols"``.
        seed: Seed of the excitation and the noise.

    Raises:
        InvalidInputError: Not a plant, or the experiment failed (its cause).
    """
    from planar_pm.control.ctc import CTC
    from planar_pm.ident.excitation import excitation_trajectory
    from planar_pm.ident.identify import identify, measured
    from planar_pm.sim.plant import Plant
    from planar_pm.sim.simulation import simulate

    if not isinstance(plant, Plant):
        raise InvalidInputError("plant", plant, "expected a planar_pm.Plant")
    f = plant.friction
    key = json.dumps(
        [
            plant.robot.spec(),
            nominal.spec(),
            [f.coulomb, f.viscous, f.smoothing],
            duration,
            noise,
            quantise,
            method,
            seed,
        ],
        sort_keys=True,
        default=str,
    )
    if key in _CACHE:
        return _CACHE[key]
    ex_key = json.dumps([nominal.spec(), duration, seed], sort_keys=True, default=str)
    if ex_key not in _EXCITATIONS:  # planned on the nominal robot: one for every plant
        _EXCITATIONS[ex_key] = excitation_trajectory(
            nominal, duration, margin=0.12, velocity_limit=1.5, seed=seed
        )
    ex = _EXCITATIONS[ex_key]
    ctl = CTC(nominal, Kp=400.0, Kv=40.0)
    run = Plant(plant.robot, friction=f, disturbance=plant.disturbance)
    res = simulate(run, ctl, ex.reference(), duration)
    q, tau = measured(plant.robot, res.q_a, res.tau, noise=noise, quantise=quantise, seed=seed)
    idn = identify(nominal, res.t, q, tau, method=method, smoothing=f.smoothing)
    _CACHE[key] = idn
    return idn
