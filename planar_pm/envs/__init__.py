"""Gymnasium environments: any robot of the core tracking a path, loops closed exactly.

:class:`planar_pm.envs.tracking.TrackingEnv` is one plant
(:class:`planar_pm.Plant`: the closed chain integrated in all its
coordinates, the loops held to 1e-11 m by projection, not by soft
constraints) tracking a reference path;
:class:`planar_pm.envs.vector.TrackingVectorEnv` steps N of them in one call
of the compiled core. Both need the ``gym`` extra (``pip install
planar_pm[gym]``: gymnasium 1.4.0).

Registered ids (importing this module registers them; gymnasium 1.x has no
plugin discovery, so ``gymnasium.make("planar_pm.envs:planar_pm/Tracking-3RRR-v0")``
imports it itself), each with its kind's demo path and defaults::

    planar_pm/Tracking-3RRR-v0      # the paper's 3-RRR
    planar_pm/Tracking-3RPR-v0
    planar_pm/Tracking-FiveBar-v0

``gymnasium.make(id, **kwargs)`` and ``gymnasium.make_vec(id, num_envs=N,
vectorization_mode="vector_entry_point")`` (the compiled vector environment)
take the environments' arguments.
"""

from __future__ import annotations

try:
    import gymnasium
except ImportError as exc:  # pragma: no cover - the extra is part of make install
    raise ImportError(
        "planar_pm.envs needs gymnasium: pip install 'planar_pm[gym]' (gymnasium==1.4.0)"
    ) from exc

from planar_pm.envs.task import RewardWeights
from planar_pm.envs.tracking import TrackingEnv
from planar_pm.envs.vector import TrackingVectorEnv
from planar_pm.robots import KINDS

__all__ = ["ENV_IDS", "RewardWeights", "TrackingEnv", "TrackingVectorEnv", "register_envs"]


def _env_name(kind: str) -> str:
    """A kind's name in an id: ``3-RRR`` -> ``3RRR``, ``five-bar`` -> ``FiveBar``."""
    return "".join(p.capitalize() if p.islower() else p for p in kind.split("-"))


#: The registered environment ids, by robot kind (``planar_pm/Tracking-<kind>-v0``).
ENV_IDS = {kind: f"planar_pm/Tracking-{_env_name(kind)}-v0" for kind in KINDS}


def register_envs() -> None:
    """Register :data:`ENV_IDS` with gymnasium (again: nothing happens)."""
    for kind, env_id in ENV_IDS.items():
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=env_id,
            entry_point="planar_pm.envs.tracking:TrackingEnv",
            vector_entry_point="planar_pm.envs.vector:TrackingVectorEnv",
            kwargs={"robot": kind},
        )


register_envs()
