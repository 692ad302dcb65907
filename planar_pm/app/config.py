"""Run configuration: a preset, overridden by a TOML file and ``--set`` flags.

Every setting has a dotted key; a TOML file uses the same keys as tables::

    robot = "3-RRR"           # 3-RRR, 3-RPR, five-bar
    preset = "paper"          # the base: paper, authors, model_error (3-RRR);
                              # demo (any robot: its kind's demo path)
    controller = "asctc"      # ctc, sctc, asctc, lqr, slotine_li (planar-pm simulate)
    duration = 20.0           # [s]
    dt = 0.001                # controller period [s]
    sim_dt = 0.001            # plant step [s]

    [trajectory]              # the circle of eq. 62 (or the kind's demo circle)
    center = [0.49, 0.37]     # [m]
    radius = 0.03             # [m]
    omega = 1.0471975512      # [rad/s]
    phi = 1.5707963268        # [rad]; robots whose task has phi

    [start]
    X0 = [0.528, 0.368, 1.5707963268]   # the task pose, one number per task
                                        # coordinate; default A0 at phi

    [plant]
    payload_mass = 0.0        # [kg] at the platform or end effector, true robot only
    payload_inertia = 0.0     # [kg m^2]
    mass_scale = 1.0          # links' masses and inertias, true robot only
    torque_limit = 0.0        # [N m or N], 0 = none
    friction = {coulomb = 0.5, viscous = 0.4, smoothing = 0.0}
    disturbance = {t0 = 0.5, torque = [0.001, 0.001, 0.001]}   # step [s]; one
                              # effort per actuated joint [N m or N]

    [model]
    identified = false        # true: the controllers get the plant's identified
                              # model (an identification experiment first)

    [controller_params]       # any of Kp, Kv, sigma, mu, eta, w0, width
    Kp = 50.0                 # (CTC, SCTC, ASCTC); for controller = "lqr":
                              # Q, R (a number or a diagonal), pose (regulate
                              # about it), schedule [s], discrete,
                              # friction = {coulomb = 0.5, viscous = 0.4};
                              # "slotine_li": Lambda, K, gamma, bound

Unknown keys and wrong types raise :class:`planar_pm.ConfigError` naming the
key; so do vectors whose length does not fit the robot (``start.X0`` has one
number per task coordinate, ``plant.disturbance.torque`` one per actuated
joint).
"""

from __future__ import annotations

import math
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

from planar_pm.app.experiments import CONTROLLERS, PRESETS, Preset, demo_preset, preset, presets
from planar_pm.control import controller_parameters
from planar_pm.errors import ConfigError
from planar_pm.robots import DEFAULT_KIND, KINDS, is_paper_kind
from planar_pm.sim.friction import Friction
from planar_pm.sim.plant import StepDisturbance
from planar_pm.sim.trajectory import Circle

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

FLOAT, VEC2, VEC3, STR = "number", "two numbers", "three numbers", "string"
VEC = "a list of numbers"
NUMS = "a number or a list of numbers"
BOOL = "true or false"
FRICTION = "a table of coulomb, viscous, smoothing"

#: Every key a configuration may hold, with its type.
SCHEMA: dict[str, str] = {
    "preset": STR,
    "robot": STR,
    "loops": STR,
    "controller": STR,
    "duration": FLOAT,
    "dt": FLOAT,
    "sim_dt": FLOAT,
    "trajectory.center": VEC2,
    "trajectory.radius": FLOAT,
    "trajectory.omega": FLOAT,
    "trajectory.phi": FLOAT,
    "start.X0": VEC,
    "plant.payload_mass": FLOAT,
    "plant.payload_inertia": FLOAT,
    "plant.mass_scale": FLOAT,
    "plant.torque_limit": FLOAT,
    "plant.friction.coulomb": FLOAT,
    "plant.friction.viscous": FLOAT,
    "plant.friction.smoothing": FLOAT,
    "plant.disturbance.t0": FLOAT,
    "plant.disturbance.torque": VEC,
    **{f"controller_params.{k}": FLOAT for k in ("Kp", "Kv", "sigma", "mu", "eta", "w0", "width")},
    # LQR (planar_pm.LQR): weights as numbers or diagonals
    "controller_params.Q": NUMS,
    "controller_params.R": NUMS,
    "controller_params.pose": VEC,
    "controller_params.schedule": FLOAT,
    "controller_params.discrete": BOOL,
    "controller_params.friction": FRICTION,
    # Slotine-Li (planar_pm.SlotineLi)
    "controller_params.Lambda": NUMS,
    "controller_params.K": NUMS,
    "controller_params.gamma": FLOAT,
    "controller_params.bound": FLOAT,
    # the controllers' model: the plant's identified one (planar_pm.ident.identify_plant)
    "model.identified": BOOL,
}


def _flatten(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and key not in SCHEMA:
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def check_value(key: str, value: Any, source: str) -> Any:
    """``value`` checked against :data:`SCHEMA` for ``key`` (lists of numbers as floats)."""
    if key not in SCHEMA:
        raise ConfigError(key, source, f"unknown key. Known keys: {', '.join(SCHEMA)}")
    kind = SCHEMA[key]

    def number(v: Any) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ConfigError(key, source, f"expected {kind}, got {v!r}")
        return float(v)

    if kind == STR:
        if not isinstance(value, str):
            raise ConfigError(key, source, f"expected a string, got {value!r}")
        return value
    if kind == FLOAT:
        return number(value)
    if kind == BOOL:
        if not isinstance(value, bool):
            raise ConfigError(key, source, f"expected {kind}, got {value!r}")
        return value
    if kind == NUMS and not isinstance(value, list):
        return number(value)
    if kind == FRICTION:
        fields = ("coulomb", "viscous", "smoothing")
        if not isinstance(value, dict) or not set(value) <= set(fields):
            raise ConfigError(key, source, f"expected {kind}, got {value!r}")
        return {k: number(v) for k, v in value.items()}
    if kind in (VEC, NUMS):
        if not isinstance(value, list) or not value:
            raise ConfigError(key, source, f"expected {kind}, got {value!r}")
        return [number(v) for v in value]
    n = 2 if kind == VEC2 else 3
    if not isinstance(value, list) or len(value) != n:
        raise ConfigError(key, source, f"expected {kind}, got {value!r}")
    return [number(v) for v in value]


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read and check a TOML configuration (flat dotted keys).

    Args:
        path: The TOML file (UTF-8).

    Raises:
        ConfigError: A missing or unreadable file (a folder, no permission),
            one that is not UTF-8 or not TOML, an unknown key or a value of
            the wrong type.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError("", str(path), "no such file") from None
    except IsADirectoryError:
        raise ConfigError("", str(path), "a folder, not a TOML file") from None
    except OSError as exc:
        raise ConfigError("", str(path), f"cannot be read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError("", str(path), f"not UTF-8 text: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("", str(path), f"not valid TOML: {exc}") from None
    return {k: check_value(k, v, str(path)) for k, v in _flatten(data).items()}


def parse_set(item: str) -> tuple[str, Any]:
    """``KEY=VALUE`` of ``--set``, the value in TOML syntax (``x=1.5``, ``v=[1, 2]``)."""
    if "=" not in item:
        raise ConfigError(item, "--set", "expected KEY=VALUE")
    key, text = (s.strip() for s in item.split("=", 1))
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        value = text  # a bare word is a string: --set controller=ctc
    return key, check_value(key, value, "--set")


def build(settings: dict[str, Any]) -> tuple[Preset, str]:
    """The :class:`Preset` and controller name of checked ``settings``.

    Raises:
        ConfigError: An unknown robot, preset or controller, a preset of
            another robot, a vector whose length does not fit the robot, or a
            setting the robot does not have (a payload without a task frame).
    """
    robot = settings.get("robot", DEFAULT_KIND)
    loops = settings.get("loops")
    from_files = robot not in KINDS
    if from_files and not Path(robot).is_file():
        raise ConfigError(
            "robot",
            "settings",
            f"unknown robot {robot!r}. Available: {', '.join(KINDS)}, or a URDF file",
        )
    if loops is not None and not from_files:
        raise ConfigError("loops", "settings", f"the kind {robot!r} declares its own loops")
    paper = not from_files and is_paper_kind(robot)  # the paper's presets are its robot's
    name = settings.get("preset", "paper" if paper else "demo")
    if name == "demo":
        base = demo_preset(robot, loops)
    elif not paper:
        raise ConfigError(
            "preset",
            "settings",
            f"preset {name!r} is the paper's {DEFAULT_KIND}; for {robot} use 'demo'",
        )
    elif name in PRESETS:
        base = preset(name)
    else:
        raise ConfigError(
            "preset",
            "settings",
            f"unknown preset {name!r}. Available: {', '.join(PRESETS)}, demo",
        )
    from planar_pm.robots import load_robot

    r = load_robot(robot, loops) if from_files else load_robot(robot, params=base.model_params)
    for key, n, what in (
        ("start.X0", r.task_dim, f"task coordinates ({', '.join(r.task_coordinates)})"),
        ("plant.disturbance.torque", r.n_active, "actuated joints"),
    ):
        if key in settings and len(settings[key]) != n:
            raise ConfigError(
                key,
                "settings",
                f"expected {n} numbers, one per {what} of {robot}, got {settings[key]}",
            )
    if "trajectory.phi" in settings and "phi" not in r.task_coordinates:
        raise ConfigError("trajectory.phi", "settings", f"the task of {robot} has no phi")
    controller = settings.get("controller", "asctc")
    if controller not in CONTROLLERS:
        raise ConfigError(
            "controller",
            "settings",
            f"unknown controller {controller!r}. Available: " + ", ".join(CONTROLLERS),
        )
    tr = base.trajectory
    traj = {
        k: settings[f"trajectory.{k}"]
        for k in ("radius", "omega", "phi")
        if f"trajectory.{k}" in settings
    }
    if "trajectory.center" in settings:
        traj["center"] = tuple(settings["trajectory.center"])
    if tr is None:  # a robot from files has no demo path: the settings give it
        if "center" not in traj or "radius" not in traj:
            raise ConfigError(
                "trajectory",
                "settings",
                f"{robot} has no demo path: give trajectory.center and trajectory.radius "
                "(and trajectory.omega, trajectory.phi)",
            )
        if "phi" in r.task_coordinates:
            traj.setdefault("phi", 0.0)
        else:
            traj["phi"] = None
        tr = Circle()
    trajectory = replace(tr, **traj) if traj else tr
    fr = base.friction
    friction = Friction(
        settings.get("plant.friction.coulomb", fr.coulomb),
        settings.get("plant.friction.viscous", fr.viscous),
        settings.get("plant.friction.smoothing", fr.smoothing),
    )
    disturbance = base.disturbance
    if "plant.disturbance.t0" in settings or "plant.disturbance.torque" in settings:
        disturbance = StepDisturbance(
            settings.get("plant.disturbance.t0", 0.0),
            tuple(settings.get("plant.disturbance.torque", (0.0,) * r.n_active)),
        )
    plant_params = base.plant_params
    plant_payload = base.plant_payload
    if from_files and "plant.mass_scale" in settings:
        raise ConfigError(
            "plant", "settings", f"{robot} is a robot from files: no parameters to scale"
        )
    if "plant.mass_scale" in settings:
        plant_params = plant_params.with_scaled_masses(settings["plant.mass_scale"])
    if "plant.payload_mass" in settings or "plant.payload_inertia" in settings:
        payload = (
            settings.get("plant.payload_mass", 0.0),
            settings.get("plant.payload_inertia", 0.0),
        )
        if min(payload) < 0.0:
            raise ConfigError("plant.payload_mass", "settings", "a payload must be >= 0")
        if hasattr(plant_params, "with_payload"):  # the kind's own (a platform)
            plant_params = plant_params.with_payload(*payload)
        elif not r.has_task:
            raise ConfigError(
                "plant.payload_mass", "settings", f"{robot} has no task frame to carry a payload"
            )
        else:  # at the task frame (ParallelRobot.with_payload)
            plant_payload = payload
    kwargs = {k: dict(v) for k, v in base.controller_kwargs.items()}
    own = {k.split(".", 1)[1]: v for k, v in settings.items() if k.startswith("controller_params.")}
    if own:
        kwargs[controller] = {**kwargs.get(controller, {}), **own}
        allowed = set(controller_parameters(controller))
        extra = sorted(set(own) - allowed)
        if extra:
            raise ConfigError(
                "controller_params." + extra[0],
                "settings",
                f"not a parameter of {controller}. Available: {', '.join(sorted(allowed))}",
            )
    changed = sorted(k for k in settings if k not in ("preset", "robot", "loops", "controller"))
    description = base.description + (f" (changed: {', '.join(changed)})" if changed else "")
    p = replace(
        base,
        name=settings.get("preset", base.name),
        description=description,
        robot=robot,
        trajectory=trajectory,
        duration=settings.get("duration", base.duration),
        dt=settings.get("dt", base.dt),
        sim_dt=settings.get("sim_dt", settings.get("dt", base.sim_dt)),
        friction=friction,
        disturbance=disturbance,
        plant_params=plant_params,
        plant_payload=plant_payload,
        identify_model=bool(settings.get("model.identified", False)),
        controller_kwargs=kwargs,
        torque_limit=settings.get("plant.torque_limit", base.torque_limit) or None,
        start=tuple(settings["start.X0"]) if "start.X0" in settings else base.start,
    )
    return p, controller


__all__ = ["SCHEMA", "build", "check_value", "load_toml", "parse_set", "presets"]
