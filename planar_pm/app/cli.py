"""Command-line interface: ``planar-pm <command>``.

Commands:
    paper     the paper's comparison (CTC, SCTC, ASCTC) for the named presets:
              results, Figures 5-8, metrics tables, an HTML replay; what
              ``make demo`` runs first.
    demo      the same comparison on a robot kind's demo path (``--robot``);
              ``make demo`` runs it for the 3-RPR and the five-bar.
    simulate  one run, every setting from a preset, a TOML file or ``--set``.
    replay    replay results in meshcat: live (prints the URL) or ``--html``;
              the robot recorded in the results is drawn.
    info      the robot's structure, a kinematics round trip, and the
              loop-closure residual along its demo path.
    urdf      write the URDF of a kind's open chain and its loop file.
    mjcf      write any robot as a MuJoCo model (MJCF): the open chain, its
              loops as equality constraints, motors, friction, visuals.
    workspace the kinematic maps of a robot (reachable set, singularity
              curves, conditioning, effort) for one orientation and working
              mode: PNGs with the base, home and the demo path, and the .npz.
    check-path the singularity margins and the assembly mode along a run's
              task path (the settings of ``simulate``); ``simulate`` prints
              the same check before it runs.
    identify  the base parameters of a robot from encoder and effort logs
              (CSV or .npz, :mod:`planar_pm.ident.logs`): the estimates and
              a report (Markdown, PNGs, JSON) in ``--out``.

``--robot`` takes a kind (``3-RRR``, ``3-RPR``, ``five-bar``) or a URDF path
(with ``--loops PATH.yaml``, default the ``.yaml`` beside it).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from planar_pm.app.arguments import (
    CONFIG_FILE,
    DURATION,
    HTML_FILE,
    LOOP_FILE,
    MJCF_OUT,
    N_PHI,
    OUT_FOLDER,
    PACKAGE,
    PAYLOAD,
    PHI,
    RESOLUTION,
    RESULT_FILE,
    ROBOT,
    SAMPLES_INFO,
    SAMPLES_PATH,
    SPEED,
    STUDY_FILE,
    STUDY_FOLDER,
    TIMESTEP,
    URDF_FILE,
    URDF_OUT,
    WORKERS,
    InputBinaryFile,
    Number,
    Parser,
)
from planar_pm.core.robot import ParallelRobot
from planar_pm.errors import (
    ConfigError,
    InvalidInputError,
    PlanarPMError,
    ReferencePathError,
    SimulationError,
    SingularConfigurationError,
    UnreachablePoseError,
)
from planar_pm.robots import DEFAULT_KIND, KINDS, kind_class, load_robot

if TYPE_CHECKING:
    from planar_pm.ident import Identification
    from planar_pm.ident.logs import Log
    from planar_pm.ident.report import Comparison


def _robot(name: str | None, loops: str | None = None) -> ParallelRobot:
    """The robot of ``--robot`` / ``--loops`` (default: the paper's 3-RRR)."""
    if name is None:
        if loops is not None:
            raise ConfigError("--loops", "command line", "give --robot PATH.urdf with --loops")
        return load_robot(DEFAULT_KIND)
    return load_robot(name, loops)


def cmd_info(args: argparse.Namespace) -> int:
    """Print the structure, an IK/FK round trip and closure residuals."""
    if args.urdf is not None and args.robot is not None:
        raise ConfigError("--urdf", "command line", "give --robot or --urdf, not both")
    if args.urdf:  # the older form: a URDF of the default kind's structure
        robot = kind_class(DEFAULT_KIND).from_urdf(args.urdf)
    else:
        robot = _robot(args.robot, args.loops)
    for line in robot.report(args.samples):  # line by line: each as soon as it is computed
        print(line)
    return 0


def _write_outputs(results, p, out: Path, figures: bool) -> str:
    """Results, figures and metrics of one preset in ``out``; returns the table."""
    from planar_pm._io import write_text
    from planar_pm.app import experiments

    out.mkdir(parents=True, exist_ok=True)
    for name, res in results.items():
        res.save(out / f"{name}.npz")
    rows = experiments.all_metrics({k: r for k, r in results.items() if len(r)}, p.period)
    table = experiments.markdown_table(rows)
    partial = [
        f"- **{name.upper()} is partial** ({res.status}): {res.message or 'stopped'}; "
        f"{len(res)} of {int(round(p.duration / p.dt)) + 1} periods"
        for name, res in results.items()
        if res.status != "completed"
    ]
    note = ("\n\n" + "\n".join(partial)) if partial else ""
    table += note
    write_text(out / "metrics.md", f"# {p.name}: {p.description}\n\n{table}\n")
    write_text(out / "metrics.csv", experiments.csv_text(rows))
    if figures:
        from planar_pm.viz import figures as fig

        fig.save_all(results, out, p.name)
    return table


def _recorded_robot(results, fallback: ParallelRobot | None = None) -> ParallelRobot:
    """The robot recorded in the first result, else ``fallback`` (else the paper's)."""
    first = list(results)[0]
    if first.robot_spec is not None:
        return first.robot()
    return fallback if fallback is not None else load_robot(DEFAULT_KIND)


def _export_replay(results, path: Path) -> None:
    """``results`` as a standalone HTML replay at ``path``, drawn with the recorded robot."""
    from planar_pm.viz.visualization import Visualizer

    results = list(results)
    with Visualizer(_recorded_robot(results), quiet=True) as viz:
        viz.export_html(results, path)


def _compare(p, args, out: Path) -> str:
    """Run ``p`` with the chosen controllers; write everything; return the table."""
    from planar_pm.app import experiments

    print(f"\n== {p.name}: {p.description} ({p.duration:g} s) ==", flush=True)
    t0 = time.perf_counter()
    try:
        results = experiments.run(p, args.controllers, progress=args.progress)
    except SimulationError as exc:  # keep what was computed, then report the fault
        done = getattr(exc, "results", {})
        if done:
            _write_outputs(done, p, out, False)
            print(f"partial results written to {out}", file=sys.stderr)
        raise
    wall = time.perf_counter() - t0
    table = _write_outputs(results, p, out, not args.no_figures)
    if any(r.status == "interrupted" for r in results.values()):
        print(table)
        raise _Interrupted(f"interrupted; partial results written to {out}")
    if not args.no_replay:
        _export_replay(results.values(), out / "replay.html")
    print(table)
    print(
        f"({wall:.1f} s wall, {len(results) * p.duration / wall:.1f}x real time; written to {out})",
        flush=True,
    )
    return table


def cmd_paper(args: argparse.Namespace) -> int:
    """The comparison of the paper for each preset asked."""
    from dataclasses import replace

    from planar_pm._io import write_text
    from planar_pm.app import experiments

    names = list(experiments.presets()) if "all" in args.preset else args.preset
    out = _check_out_dir(args.out)
    summary = ["# planar_pm: the paper's comparison", ""]
    for name in names:
        p = experiments.preset(name)
        if args.duration is not None:
            p = replace(p, duration=args.duration)
        table = _compare(p, args, out / p.name)
        summary += [f"## {p.name}: {p.description}", "", table, ""]
    write_text(out / "summary.md", "\n".join(summary))
    print(f"\nsummary: {out / 'summary.md'}")
    return 0


class _Interrupted(Exception):
    """Ctrl-C stopped a command after its partial results were saved."""


def _check_out_dir(path: str | Path, what: str = "--out") -> Path:
    """An output folder: absent or a folder, never a file, never inside the package.

    ``--out`` itself is checked by the parser (:class:`OutputFolder`); this is
    the check again where the command runs, and of the folders it derives.
    """
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise ConfigError(what, "command line", f"{out} is an existing file, not a folder")
    try:
        out.resolve().relative_to(PACKAGE)
    except ValueError:
        return out
    raise ConfigError(what, "command line", f"{out} is inside the installed package {PACKAGE}")


def _slug(kind: str) -> str:
    """A kind's folder name: ``3-RPR`` -> ``3-rpr``."""
    return kind.lower()


def cmd_demo(args: argparse.Namespace) -> int:
    """The three controllers on a robot kind's demo path (``all``: every kind but the 3-RRR)."""
    from dataclasses import replace

    from planar_pm._io import write_text
    from planar_pm.app import experiments

    _check_out_dir(args.out)
    if args.robot == "all":
        # every kind with a demo comparison (the paper's kind has its presets: 'paper')
        kinds = [
            (k, Path(args.out) / _slug(k)) for k in KINDS if kind_class(k).default_preset == "demo"
        ]
    else:
        kinds = [(args.robot, Path(args.out))]
    for kind, out in kinds:
        p = experiments.demo_preset(kind)
        if args.duration is not None:
            p = replace(p, duration=args.duration)
        table = _compare(p, args, out)
        write_text(out / "summary.md", f"# planar_pm: {kind}, {p.description}\n\n{table}\n")
    return 0


def _settings(args: argparse.Namespace) -> dict:
    """The settings of ``simulate`` and ``check-path``: flags, then ``--config``, ``--set``.

    ``--robot``, ``--loops`` and ``--preset`` first, the TOML file over them,
    each ``--set`` over that, and ``--controller`` and ``--duration`` last.
    """
    from planar_pm.app import config

    settings: dict = {}
    if args.robot:
        settings["robot"] = args.robot
    if args.loops:
        settings["loops"] = args.loops
    if args.preset:
        settings["preset"] = args.preset
    if args.config:
        settings.update(config.load_toml(args.config))
    for item in args.set:
        key, value = config.parse_set(item)
        settings[key] = value
    if getattr(args, "controller", None):
        settings["controller"] = args.controller
    if args.duration is not None:
        settings["duration"] = config.check_value("duration", args.duration, "--duration")
    return settings


def cmd_simulate(args: argparse.Namespace) -> int:
    """One run from a preset, a TOML file and ``--set`` overrides."""
    from planar_pm.app import config, experiments

    settings = _settings(args)
    out = _check_out_dir(args.out)
    p, controller = config.build(settings)
    _print_path_check(p)
    print(f"{controller.upper()} on preset {p.name!r} for {p.duration:g} s ...", flush=True)
    try:
        results = experiments.run(p, [controller], progress=args.progress)
    except SimulationError as exc:  # keep the partial run, then report the fault
        done = getattr(exc, "results", {})
        if done:
            _write_outputs(done, p, out, False)
            print(f"partial result written to {out}", file=sys.stderr)
        raise
    except ReferencePathError as exc:
        raise ConfigError(
            "trajectory", "settings", f"the path leaves the workspace: {exc}"
        ) from exc
    except (UnreachablePoseError, SingularConfigurationError) as exc:
        raise ConfigError("start.X0", "settings", f"cannot start there: {exc}") from exc
    print(_write_outputs(results, p, out, not args.no_figures))
    if any(r.status == "interrupted" for r in results.values()):
        raise _Interrupted(f"interrupted; partial result written to {out}")
    print(f"written to {out}")
    return 0


def _print_path_check(p: object) -> None:
    """The reference path's check (:meth:`ParallelRobot.check_path`), one line, before a run."""
    from planar_pm.app.experiments import Preset

    assert isinstance(p, Preset)
    if p.robot in KINDS and p.loops is None:
        robot = load_robot(p.robot, params=p.model_params)
    else:
        robot = load_robot(p.robot, p.loops)
    periods = p.duration / p.dt if p.dt > 0 else math.inf
    if not (p.duration > 0 and math.isfinite(periods)):
        return  # settings the run refuses, with the library's error
    t = np.linspace(0.0, p.duration, min(2001, max(2, int(periods) + 1)))
    try:
        chk = robot.check_path(p.trajectory, t)
    except PlanarPMError as exc:  # the run itself says what is wrong
        print(f"path check: not possible ({exc})")
        return
    par, t_par = chk.worst("parallel")
    ser, t_ser = chk.worst("serial")
    mode = (
        f"assembly mode {chk.start_mode + 1} of {chk.n_assembly_modes}, "
        + ("kept" if chk.stays_in_mode else "CHANGES")
        if chk.start_mode >= 0
        else "starts out of reach"
    )
    print(
        f"path check ({len(t)} samples): parallel margin >= {par:.3g} (t = {t_par:.3g} s), "
        f"serial >= {ser:.3g} (t = {t_ser:.3g} s), {mode}"
        + ("" if chk.reachable.all() else f"; out of reach at {int((~chk.reachable).sum())}")
    )


def cmd_replay(args: argparse.Namespace) -> int:
    """Replay result files live, or export them as one HTML file."""
    from planar_pm.viz.visualization import Visualizer, load_results

    results = load_results(args.runs)  # --html and the files' kind: checked by the parser
    fallback = _robot(args.robot, args.loops) if args.robot is not None else None
    robot = _recorded_robot(results, fallback)
    if args.html:
        with Visualizer(robot, quiet=True) as viz:
            path = viz.export_html(results, args.html, speed=args.speed)
        print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB); open it in any browser")
        return 0
    with Visualizer(robot) as viz:
        print(f"meshcat: open {viz.url} (Ctrl-C to stop)", flush=True)
        try:
            while True:
                viz.replay(results, speed=args.speed)
                if not args.loop:
                    break
        except KeyboardInterrupt:
            pass
    return 0


def cmd_urdf(args: argparse.Namespace) -> int:
    """Write a kind's URDF and loop file (optionally with a platform payload).

    Without ``--out`` the URDF goes to standard output (never into the
    package's own ``urdf/``; ``make urdf`` names that folder on purpose).
    ``--robot all --out DIR`` writes every kind's files into ``DIR`` under
    their own names.
    """
    from planar_pm.robots import kind_file_name, write_kind_files

    if args.robot == "all":
        if args.out is None or args.payload:
            raise ConfigError("--robot", "command line", "all needs --out DIR and no --payload")
        out = _check_out_dir(args.out)
        for kind in KINDS:
            written = write_kind_files(kind, out / kind_file_name(kind))
            print(f"{kind}: wrote " + ", ".join(str(w) for w in written))
        return 0
    kind = args.robot or DEFAULT_KIND
    cls = kind_class(kind)
    # the kind's own defaults (a robot read back from its file differs by rounding)
    params = cls.params_type.default()
    if args.payload:
        if not hasattr(params, "with_payload"):
            raise ConfigError(
                "--payload",
                "command line",
                f"{kind} has no platform (a run's plant.payload_mass loads its task frame)",
            )
        params = params.with_payload(args.payload)
    if args.out is None:
        sys.stdout.write(cls.module.generate_urdf_text(params))
        return 0
    out = Path(args.out)
    if out.is_dir():
        raise ConfigError("--out", "command line", f"{out} is a directory, not a .urdf file")
    _check_out_dir(out.parent)
    written = write_kind_files(kind, out, params)
    print("wrote " + ", ".join(str(w) for w in written))
    return 0


def cmd_mjcf(args: argparse.Namespace) -> int:
    """Write the robot as MJCF (:meth:`planar_pm.ParallelRobot.write_mjcf`) to ``--out``.

    Without ``--out`` the MJCF goes to standard output, as ``planar-pm urdf``'s URDF.
    """
    from planar_pm.core.mjcf import MjcfOptions

    robot = _robot(args.robot, args.loops)
    options = {
        "friction": None if args.no_friction else "kind",
        "visuals": not args.no_visuals,
        "timestep": args.timestep,
        "integrator": args.integrator,
    }
    if args.out is None:
        sys.stdout.write(robot.mjcf_text(**options))
        return 0
    written = robot.write_mjcf(args.out, **options)
    opts = MjcfOptions.of(options)
    loops = ", ".join(lp.type for lp in robot.declaration.loops)
    print(
        f"wrote {written}: {robot.name}, nq = {robot.nq}, loops {loops}, motors on "
        f"{', '.join(robot.active_joints)}; equalities solref "
        + " ".join(f"{v:g}" for v in opts.equality_solref)
        + ", solimp "
        + " ".join(f"{v:g}" for v in opts.solimp)
    )
    return 0


def _parse_mode(text: str | None, robot: ParallelRobot) -> object:
    """``--mode``: ``+1,-1,+1``, ``+-+`` or ``default``; ``None`` keeps the kind's default."""
    if text is None or text == "default":
        return None
    t = text.replace(" ", "")
    try:
        if set(t) <= {"+", "-"}:
            vals = [1 if c == "+" else -1 for c in t]
        else:
            vals = [int(v) for v in t.split(",")]
    except ValueError:
        raise ConfigError("--mode", "command line", f"expected e.g. +1,-1,+1 or +-+, got {text!r}")
    if robot._ik_batch(np.zeros((1, robot.task_dim)), None) is None:
        raise ConfigError("--mode", "command line", f"{robot.name} has no working-mode labels")
    try:
        robot._ik_batch(np.zeros((1, robot.task_dim)), tuple(vals))
    except PlanarPMError as exc:
        raise ConfigError("--mode", "command line", str(exc)) from None
    return tuple(vals)


def _demo_path(robot: ParallelRobot, samples: int = 600) -> tuple[np.ndarray, np.ndarray] | None:
    """The kind's demo path sampled (times, X), or None."""
    d = robot.defaults
    if d.demo is None:
        return None
    t = np.linspace(0.0, float(d.demo_duration), samples)
    X = np.asarray(d.demo.position(t), dtype=float).reshape(samples, -1)
    return t, X


def cmd_workspace(args: argparse.Namespace) -> int:
    """Workspace, singularity and performance maps: PNGs and an .npz in ``--out``."""
    from planar_pm.core import maps
    from planar_pm.viz.maps import save_maps

    out = _check_out_dir(args.out)
    robot = _robot(args.robot, args.loops)
    if not robot.has_task:
        raise ConfigError("--robot", "command line", f"{robot.name} declares no task frame")
    modes = _parse_mode(args.mode, robot)
    has_phi = "phi" in robot.task_coordinates
    demo = None if args.no_path else _demo_path(robot)
    phi = args.phi
    if phi is not None and not has_phi:
        raise ConfigError("--phi", "command line", f"{robot.name} has no orientation coordinate")
    if phi is None and has_phi:
        phi = float(demo[1][0, 2]) if demo is not None else float(robot.home_pose[2])
    if args.phi_range is not None and not has_phi:
        raise ConfigError("--phi-range", "command line", f"{robot.name} has no orientation")
    if args.phi_range is not None and args.phi_range[1] < args.phi_range[0]:
        raise ConfigError("--phi-range", "command line", "expected LO <= HI")
    t0 = time.perf_counter()
    wmap = maps.workspace(
        robot, phi, modes, resolution=args.resolution, dynamic=not args.no_dynamic
    )
    t_map = time.perf_counter() - t0
    ows = None
    if args.phi_range is not None:
        lo, hi = args.phi_range
        ows = maps.orientation_workspace(
            robot, (lo, hi), modes, n_phi=args.n_phi, resolution=min(args.resolution, 200)
        )
    out.mkdir(parents=True, exist_ok=True)
    written = [wmap.save(out / "maps.npz")]
    if ows is not None:
        from planar_pm._io import atomic_path

        with atomic_path(out / "orientation.npz", suffix=".npz") as tmp:
            np.savez_compressed(
                tmp,
                x=ows.x,
                y=ows.y,
                phis=ows.phis,
                fraction=ows.fraction,
                total=ows.total,
                maximal=ows.maximal,
            )
        written.append(out / "orientation.npz")
    path_xy = None if demo is None else demo[1][:, :2]
    label = "demo path"
    if demo is not None and has_phi and np.abs(demo[1][:, 2] - phi).max() > 1e-9:
        label = f"demo path (at phi {demo[1][0, 2]:.3g} rad, not the map's)"
    written += save_maps(robot, wmap, out, path_xy, ows, path_label=label)
    n = args.resolution
    print(
        f"{robot.name}: {n} x {n} maps in {t_map:.2f} s"
        + ("" if phi is None else f" at phi = {phi:.4g} rad")
        + f", working mode {'default' if modes is None else modes}"
    )
    print(
        f"  reachable area {wmap.reachable_area:.4g} m^2; singularity-free region about home "
        f"{wmap.free_area:.4g} m^2, largest disc r = {wmap.free_radius:.4g} m"
    )
    print(
        f"  parallel singularity curves: {len(wmap.curves('parallel'))}; "
        f"serial (inside the reachable set): {len(wmap.curves('serial'))}"
    )
    if demo is not None:
        chk = maps.check_path(robot, demo[1], demo[0], modes)
        own = " (at its own orientation)" if label != "demo path" else ""
        print(f"  demo{own} " + chk.summary().replace("\n", "\n  "))
    for w in written:
        print(f"wrote {w}")
    return 0


def cmd_check_path(args: argparse.Namespace) -> int:
    """Margins to the singularities and the assembly mode along a run's task path."""
    from planar_pm.app import config

    settings = _settings(args)  # check-path has no --controller
    p, _ = config.build(settings)
    if not p.duration > 0:
        raise ConfigError("duration", "settings", f"expected a length > 0 s, got {p.duration}")
    robot = (
        load_robot(p.robot, params=p.model_params)
        if p.loops is None and p.robot in KINDS
        else load_robot(p.robot, p.loops)
    )
    modes = _parse_mode(args.mode, robot)
    t = np.linspace(0.0, p.duration, args.samples)
    chk = robot.check_path(p.trajectory, t, modes)
    print(f"{robot.name}, preset {p.name!r}: " + chk.summary())
    return 0 if chk.ok else 1


def cmd_study_run(args: argparse.Namespace) -> int:
    """Run (or resume) a study into its folder."""
    from planar_pm import study as st

    out = _check_out_dir(args.out)
    s = st.Study.from_toml(args.study)
    bar = None
    if args.progress or (args.progress is None and sys.stderr.isatty()):
        from tqdm import tqdm

        bar = tqdm(total=len(st.configs(s)), unit="run", file=sys.stderr, smoothing=0.1)
    started = False

    def progress(done: int, total: int, failed: int) -> None:
        nonlocal started
        if bar is None:
            return
        if not started:  # the runs done before: the bar's start, not its rate
            started = True
            bar.initial = bar.n = bar.last_print_n = done
        elif done > bar.n:
            bar.update(done - bar.n)
        bar.set_postfix(failed=failed, refresh=True)

    client = None
    if args.scheduler:
        try:
            from distributed import Client

            client = Client(args.scheduler, timeout="3s")
        except (OSError, TimeoutError) as exc:
            raise ConfigError(
                "--scheduler", "command line", f"cannot reach {args.scheduler}: {exc}"
            ) from None
    t0 = time.perf_counter()
    try:
        counts = st.run_study(
            s,
            out,
            workers=args.workers,
            force=args.force,
            traces=args.traces,
            progress=progress,
            client=client,
            dask=args.dask,
        )
    except KeyboardInterrupt:
        raise _Interrupted(
            f"interrupted; {len(st.done_hashes(out))} finished runs are in {out} "
            "(run again to resume)"
        ) from None
    finally:
        if bar is not None:
            bar.close()
        if client is not None:
            client.close()
    wall = time.perf_counter() - t0
    print(
        f"{counts['run']} runs in {wall:.1f} s ({counts['skipped']} done before, "
        f"{counts['failed']} failed) of {counts['total']}; rows in {out / 'runs'}"
    )
    print(st.report(out))
    return 0


def cmd_study_report(args: argparse.Namespace) -> int:
    """Merge a study's rows and print the summary."""
    from planar_pm import study as st

    out = Path(args.out)  # a study folder with its study.json: checked by the parser
    print(st.report(out, metric=args.metric))
    if not args.no_figures:
        for path in st.plots(out, metric=args.metric):
            print(f"wrote {path}")
    return 0


#: ``identify``'s log files (their format is read by :func:`planar_pm.ident.logs.read_log`).
LOG_FILE = InputBinaryFile("log file")
#: ``identify --cutoff`` [Hz]; a cutoff at or above half a log's rate is refused by the run.
CUTOFF = Number(0.0, 10000.0, lo_open=True)
#: Relative difference of the logs' sampling periods that ``identify`` takes.
PERIOD_TOLERANCE = 0.01


def _identify_log(robot: ParallelRobot, log: Log, settings: dict) -> Identification:
    """``ident.identify`` on one log; its errors name the log's file."""
    from planar_pm import ident

    try:
        return ident.identify(robot, log.t, log.q_a, log.tau_a, **settings)
    except PlanarPMError as exc:
        raise InvalidInputError(f"log {log.source}", log.source, str(exc)) from exc


def cmd_identify(args: argparse.Namespace) -> int:
    """Identify a robot's base parameters from logs; print the estimates, write the report."""
    import importlib.util

    from planar_pm.ident.logs import read_log
    from planar_pm.ident.report import compare, write_report

    out = _check_out_dir(args.out)
    if args.method == "physical" and importlib.util.find_spec("cvxpy") is None:
        raise ConfigError(
            "--method",
            "command line",
            "physical needs cvxpy and Clarabel (the ident extra: pip install 'planar_pm[ident]')",
        )
    sources = [str(Path(p).resolve()) for p in args.logs]
    twice = sorted({p for p in sources if sources.count(p) > 1})
    if twice:
        raise ConfigError("LOG", "command line", f"a log given twice: {', '.join(twice)}")
    robot = _robot(args.robot, args.loops)
    logs = [read_log(p, robot) for p in args.logs]
    first = logs[0]
    for log in logs[1:]:
        if abs(log.period - first.period) > PERIOD_TOLERANCE * first.period:
            raise ConfigError(
                "LOG",
                "command line",
                f"the logs differ in sampling period: {first.source} {first.period:.6g} s, "
                f"{log.source} {log.period:.6g} s (give logs of one rate, or identify each "
                "on its own)",
            )
    validation = ([read_log(args.validate, robot)] if args.validate else []) + logs[1:]
    settings = {
        "method": args.method,
        "friction": not args.no_friction,
        "armature": args.armature,
        "offset": args.offset,
        "cutoff": args.cutoff,
    }
    t0 = time.perf_counter()
    idn = _identify_log(robot, first, settings)
    others = {log.source: _identify_log(robot, log, settings) for log in logs[1:]}
    paths = write_report(
        idn, out, log=first, validation=validation, others=others, cutoff=args.cutoff
    )
    wall = time.perf_counter() - t0
    checks = [compare(idn, log, cutoff=args.cutoff) for log in validation]
    _print_identification(robot, first, idn, checks, wall)
    try:  # the identified robot as files: --robot identified.urdf in a config or a study
        model = idn.robot()
    except PlanarPMError as exc:
        print(f"no identified robot written: {exc}")
    else:
        assert model.urdf_text is not None
        for suffix, text in ((".urdf", model.urdf_text), (".yaml", model.declaration.to_yaml())):
            path = out / f"identified{suffix}"
            path.write_text(text, encoding="utf-8")
            paths[f"identified{suffix}"] = path
    for path in paths.values():
        print(f"wrote {path}")
    return 0


def _print_identification(
    robot: ParallelRobot,
    log: Log,
    idn: Identification,
    validation: list[Comparison],
    wall: float,
) -> None:
    """The summary of ``identify``: the log, the table, the condition number, the residuals."""
    print(
        f"{robot.name}: {idn.method} on {log.source} ({log.samples} samples over "
        f"{log.duration:.4g} s at {1.0 / log.period:.4g} Hz; {idn.samples} used), "
        f"{len(idn.names)} base parameters, condition number {idn.condition:.4g} "
        f"({wall:.1f} s)"
    )
    print(idn.table())
    units = robot.effort_units
    print(
        "residual RMS: "
        + ", ".join(
            f"{j} {v:.3g} {u}" for j, v, u in zip(robot.active_joints, idn.residual_rms, units)
        )
    )
    for c in validation:
        print(
            f"validation on {c.source}: error RMS "
            + ", ".join(
                f"{j} {e:.3g} {u} ({r:.3g} % of its RMS)"
                for j, e, u, r in zip(c.joints, c.error_rms, c.units, c.relative)
            )
        )


def _robot_options(p: argparse.ArgumentParser, what: str) -> None:
    kinds = ", ".join(KINDS)
    p.add_argument(
        "--robot", type=ROBOT, help=f"{kinds}, or a .urdf file of the open chain ({what})"
    )
    p.add_argument(
        "--loops",
        type=LOOP_FILE,
        help="the loop file (.yaml) of a --robot URDF (default: the .yaml beside it)",
    )


def _comparison_options(p: argparse.ArgumentParser) -> None:
    from planar_pm.control import CONTROLLERS, PAPER_CONTROLLERS

    p.add_argument(
        "--controllers",
        nargs="+",
        default=list(PAPER_CONTROLLERS),
        choices=list(CONTROLLERS),
        help="controllers (default: the paper's three)",
    )
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--no-replay", action="store_true", help="skip the HTML replay")
    p.add_argument("--progress", action="store_true", default=None, help="show progress bars")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``planar-pm``."""
    from planar_pm.app.config import SCHEMA
    from planar_pm.app.experiments import PRESETS
    from planar_pm.control import CONTROLLERS

    parser = Parser(
        prog="planar-pm",
        description="Planar parallel manipulators on Pinocchio (planar_pm): the paper's "
        "3-RRR, a 3-RPR, a five-bar, or a URDF plus a loop file.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser(
        "paper",
        help="the paper's comparison: results, Figures 5-8, metrics",
        description="Simulate CTC, SCTC and ASCTC on each preset (paper: the text; "
        "authors: the authors' Simulink settings; model_error: payload and heavier links, "
        "where the adaptation matters) and write, per preset, one .npz per controller, "
        "figure5-8.png, metrics.md and metrics.csv; then summary.md.",
    )
    p.add_argument("--out", type=OUT_FOLDER, default="out", help="output folder (default: out)")
    p.add_argument(
        "--preset",
        nargs="+",
        default=["all"],
        choices=["all", *PRESETS],
        help="presets to run (default: all)",
    )
    p.add_argument(
        "--duration",
        type=DURATION,
        help=f"override the run length [s], in {DURATION.interval} (default: the preset's, 20)",
    )
    _comparison_options(p)
    p.set_defaults(func=cmd_paper)

    p = sub.add_parser(
        "demo",
        help="the three controllers on a robot kind's demo path (figures, metrics, replay)",
        description="The comparison of 'paper' on another robot kind: its demo path, start "
        "pose, friction and gains (the kind's defaults); one .npz per controller, figures, "
        "metrics.md, metrics.csv, replay.html and summary.md in --out.",
    )
    p.add_argument(
        "--robot",
        required=True,
        choices=[*KINDS, "all"],
        help="the robot kind; all: every kind but the 3-RRR (its comparison is 'paper'), "
        "each into --out/<kind>",
    )
    p.add_argument("--out", type=OUT_FOLDER, required=True, help="output folder")
    p.add_argument(
        "--duration",
        type=DURATION,
        help=f"override the run length [s], in {DURATION.interval} (default: the kind's)",
    )
    _comparison_options(p)
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser(
        "replay",
        help="replay .npz results in meshcat (live, or --html for one offline file)",
        description="Show the robot of the first run moving (the robot recorded in the "
        "result; --robot only for files that record none), and every run's end-effector "
        "path as a coloured ghost (CTC green, SCTC blue, ASCTC red). Live in a local meshcat "
        "server by default (the URL is printed); --html writes one standalone HTML file "
        "with an animation and play controls.",
    )
    p.add_argument(
        "runs", nargs="+", type=RESULT_FILE, help="SimResult files (.npz) from paper or simulate"
    )
    p.add_argument("--html", type=HTML_FILE, help="write a standalone HTML replay here instead")
    p.add_argument(
        "--speed",
        type=SPEED,
        default=1.0,
        help=f"playback speed, 1 = real time, in {SPEED.interval} (default 1)",
    )
    p.add_argument("--loop", action="store_true", help="replay live until Ctrl-C")
    _robot_options(p, "for result files that record no robot")
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser(
        "simulate",
        help="one run, every setting from a preset, a TOML file or --set",
        description="One controller on one preset, with overrides from a TOML file "
        "(--config) and flags (--set KEY=VALUE, the value in TOML syntax). Writes the "
        ".npz, figures and metrics to --out.",
        epilog="configuration keys: " + ", ".join(SCHEMA),
    )
    p.add_argument("--controller", choices=list(CONTROLLERS), help="default: asctc")
    _robot_options(p, "default: the paper's 3-RRR; a URDF needs trajectory.center and .radius")
    p.add_argument(
        "--preset",
        choices=[*PRESETS, "demo"],
        help="base settings (default: paper for the 3-RRR, demo for the other kinds)",
    )
    p.add_argument("--config", type=CONFIG_FILE, help="TOML file of settings (see the keys below)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one setting, e.g. --set controller_params.Kp=80",
    )
    p.add_argument("--duration", type=DURATION, help=f"run length [s], in {DURATION.interval}")
    p.add_argument("--out", type=OUT_FOLDER, required=True, help="output folder")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--progress", action="store_true", default=None, help="show a progress bar")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser(
        "study",
        help="studies: many runs over a design (grid, Monte Carlo), resumable",
        description="Run a study (a base configuration and a design over its keys, TOML; "
        "see planar_pm.study) into a folder, one Parquet row per finished run, resumable; "
        "or report a study folder.",
    )
    ssub = p.add_subparsers(dest="study_command", metavar="{run,report}", required=True)
    q = ssub.add_parser("run", help="run or resume a study")
    q.add_argument("study", type=STUDY_FILE, help="the study file (TOML)")
    q.add_argument("--out", type=OUT_FOLDER, required=True, help="the study folder")
    q.add_argument(
        "--workers",
        type=WORKERS,
        default=1,
        help=f"local processes, or Dask workers, in {WORKERS.interval} (default 1)",
    )
    q.add_argument("--dask", action="store_true", help="run on a Dask LocalCluster (127.0.0.1)")
    q.add_argument("--scheduler", help="an existing Dask cluster, tcp://HOST:PORT")
    q.add_argument("--force", action="store_true", help="reuse a folder of another study")
    q.add_argument("--traces", action="store_true", help="also save every run's .npz")
    q.add_argument("--progress", action="store_true", default=None, help="show a progress bar")
    q.set_defaults(func=cmd_study_run)
    q = ssub.add_parser("report", help="merge a study's rows: results.parquet, summary.md")
    q.add_argument("out", type=STUDY_FOLDER, help="the study folder (with its study.json)")
    q.add_argument("--metric", default="late_joint_rms", help="the metric to summarise")
    q.add_argument("--no-figures", action="store_true", help="skip the PNG plots")
    q.set_defaults(func=cmd_study_report)

    p = sub.add_parser(
        "info",
        help="structure, kinematics round trip, loop closure on a path",
        description="Which hot path runs (compiled or Python), the robot's structure "
        "(joints, loops, actuated and task coordinates), a kinematics round trip "
        "FK(IK(X)) at its home pose, and the loop-closure residual along its demo path.",
    )
    _robot_options(p, "default: the paper's 3-RRR")
    p.add_argument(
        "--urdf",
        type=URDF_FILE,
        help="a 3-RRR .urdf file of the paper's structure (older form of --robot)",
    )
    p.add_argument(
        "--samples",
        type=SAMPLES_INFO,
        default=121,
        help=f"samples along the path, in {SAMPLES_INFO.interval} (default 121)",
    )
    p.set_defaults(func=cmd_info)
    p = sub.add_parser(
        "urdf",
        help="write a kind's URDF and loop file (stdout without --out)",
        description="The URDF of a kind's open chain; with --out FILE also its loop file "
        "(FILE.yaml) and, for the 3-RRR, meshes/platform.stl beside it. Without --out the "
        "URDF goes to standard output.",
    )
    p.add_argument(
        "--robot",
        choices=[*KINDS, "all"],
        help="the kind (default: 3-RRR); all: every kind into --out DIR",
    )
    p.add_argument(
        "--out",
        type=URDF_OUT,
        help="output .urdf file, or folder with --robot all (default: standard output)",
    )
    p.add_argument(
        "--payload",
        type=PAYLOAD,
        default=0.0,
        help=f"payload mass at P [kg], in {PAYLOAD.interval} (default 0)",
    )
    p.set_defaults(func=cmd_urdf)

    p = sub.add_parser(
        "mjcf",
        help="write a robot as a MuJoCo model (MJCF)",
        description="The robot as MJCF for MuJoCo: the open chain's bodies with the same "
        "inertias, hinges and slides in Pinocchio's order, the loops as connect (3d) or weld "
        "(6d) equalities between sites (soft: solref = (2 timestep, 1), solimp = (0.9999, "
        "0.9999, 0.001)), motors on the actuated joints with the URDF's effort limits, the "
        "kind's friction as damping and frictionloss, the visuals as non-colliding geoms, "
        "the gravity.",
    )
    _robot_options(p, "default: the paper's 3-RRR")
    p.add_argument("--out", type=MJCF_OUT, help="output MJCF file (.xml); default: standard output")
    p.add_argument("--no-friction", action="store_true", help="no joint damping nor frictionloss")
    p.add_argument("--no-visuals", action="store_true", help="no visual geoms (nor meshes)")
    p.add_argument(
        "--timestep",
        type=TIMESTEP,
        default=1e-3,
        help=f"MuJoCo's time step [s], in {TIMESTEP.interval} (default 0.001)",
    )
    p.add_argument(
        "--integrator",
        choices=["RK4", "Euler", "implicit", "implicitfast"],
        default="RK4",
        help="MuJoCo's integrator (default RK4)",
    )
    p.set_defaults(func=cmd_mjcf)

    p = sub.add_parser(
        "workspace",
        help="workspace, singularity and performance maps (PNG and .npz)",
        description="Reachable set, parallel and serial singularity curves, the "
        "singularity-free region about home, kinematic conditioning and effort maps of one "
        "orientation and working mode, with the base, home and the demo path drawn.",
    )
    _robot_options(p, "default: the paper's 3-RRR")
    p.add_argument(
        "--phi",
        type=PHI,
        help=f"orientation [rad], in {PHI.interval} (default: the demo path's)",
    )
    p.add_argument("--mode", help="working mode, e.g. +1,+1,-1 or ++- (default: the kind's)")
    p.add_argument(
        "--phi-range",
        type=PHI,
        nargs=2,
        metavar=("LO", "HI"),
        help=f"also the total and maximal workspaces over this range [rad], LO <= HI, "
        f"each in {PHI.interval}",
    )
    p.add_argument(
        "--n-phi",
        type=N_PHI,
        default=19,
        help=f"orientations in --phi-range, in {N_PHI.interval} (19)",
    )
    p.add_argument(
        "--resolution",
        type=RESOLUTION,
        default=400,
        help=f"grid points per axis, in {RESOLUTION.interval} (400)",
    )
    p.add_argument("--no-dynamic", action="store_true", help="skip the effort map")
    p.add_argument("--no-path", action="store_true", help="do not draw or check the demo path")
    p.add_argument("--out", type=OUT_FOLDER, required=True, help="output folder")
    p.set_defaults(func=cmd_workspace)

    p = sub.add_parser(
        "check-path",
        help="singularity margins and assembly mode along a run's task path",
        description="The path of the settings simulate would run (preset, --config, --set), "
        "sampled: the margins to the parallel and serial singularities, where they are "
        "smallest, and whether it stays in one assembly mode. Exit status 1 if not ok.",
    )
    _robot_options(p, "default: the paper's 3-RRR")
    p.add_argument("--preset", choices=[*PRESETS, "demo"], help="base settings (as simulate)")
    p.add_argument("--config", type=CONFIG_FILE, help="TOML file of settings (as simulate)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one setting (as simulate)",
    )
    p.add_argument(
        "--duration", type=DURATION, help=f"length of the path [s], in {DURATION.interval}"
    )
    p.add_argument(
        "--samples",
        type=SAMPLES_PATH,
        default=2001,
        help=f"samples along it, in {SAMPLES_PATH.interval} (2001)",
    )
    p.add_argument("--mode", help="working mode (default: the kind's)")
    p.set_defaults(func=cmd_check_path)

    from planar_pm.ident import METHODS

    p = sub.add_parser(
        "identify",
        help="identify a robot's base parameters from encoder and effort logs; a report",
        description="The base parameters (masses, first moments and inertias as the "
        "actuated efforts see them, with friction) of --robot from logs of its encoders "
        "and efforts: .csv with the columns t, q[<joint>], tau[<joint>] per actuated joint "
        "(SI units), or .npz (see planar_pm.ident.logs). Prints the estimates with their "
        "standard deviations, the condition number and the residual RMS; writes "
        "identification.md, torques.png, residuals.png and estimates.json into --out. "
        "With several LOGs (of one sampling period), the first gives the estimate, the "
        "others are validation logs, and each is also identified on its own (its "
        "estimates tabulated beside, to see whether the logs agree).",
    )
    p.add_argument(
        "logs",
        nargs="+",
        type=LOG_FILE,
        metavar="LOG",
        help="log files (.csv or .npz); the first is identified, the others validate",
    )
    kinds = ", ".join(KINDS)
    p.add_argument(
        "--robot",
        type=ROBOT,
        required=True,
        help=f"the robot the logs are of: {kinds}, or a .urdf file of the open chain",
    )
    p.add_argument(
        "--loops",
        type=LOOP_FILE,
        help="the loop file (.yaml) of a --robot URDF (default: the .yaml beside it)",
    )
    p.add_argument("--out", type=OUT_FOLDER, required=True, help="output folder of the report")
    p.add_argument(
        "--method",
        choices=list(METHODS),
        default="wls",
        help="ols, wls (weighted least squares, default) or physical (physically consistent, "
        "needs the ident extra)",
    )
    p.add_argument(
        "--validate",
        type=LOG_FILE,
        metavar="LOG",
        help="a log of another motion: torques.png shows the model's prediction on it",
    )
    p.add_argument(
        "--cutoff",
        type=CUTOFF,
        metavar="HZ",
        help=f"low-pass cutoff [Hz], in {CUTOFF.interval}, below half the logs' rate "
        "(default: a fiftieth of the rate)",
    )
    p.add_argument(
        "--no-friction", action="store_true", help="no viscous and Coulomb friction columns"
    )
    p.add_argument("--armature", action="store_true", help="identify an armature per joint")
    p.add_argument("--offset", action="store_true", help="identify an effort offset per joint")
    p.set_defaults(func=cmd_identify)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; errors print one line on stderr and return 2, Ctrl-C returns 130.

    A bad argument (a number out of its range, a path that is not a
    readable file of its kind, an output folder that is a file or inside the
    package) is refused by the parser before anything runs:
    ``planar-pm: error: argument --duration: expected a number in (0, 1000],
    got 'nan' (planar-pm simulate --help)``. What only the run can find (a
    bad key in a config, a result file that is not a result) is the
    library's error (:class:`planar_pm.PlanarPMError`), one line too.
    ``--help`` returns 0.

    A run that fails or is interrupted saves what it computed first (its
    ``.npz`` with status ``failed`` or ``interrupted``, and ``metrics.md``
    marking it partial). Output into a closed pipe (``planar-pm info | head``)
    ends quietly with status 141, as a process stopped by SIGPIPE.

    Args:
        argv: The arguments (default: ``sys.argv[1:]``).
    """
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help (0) or a bad argument (2: one line printed)
        return 0 if exc.code is None else int(exc.code)
    try:
        return int(args.func(args))
    except BrokenPipeError:
        # The reader went away: no traceback, and no second error when Python
        # flushes stdout at exit (the descriptor now points to /dev/null).
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):  # a stdout without a descriptor (a test's capture)
            pass
        return 141
    except PlanarPMError as exc:  # one line, whatever the message (YAML's span several)
        text = " ".join(line.strip() for line in str(exc).splitlines() if line.strip())
        print(f"planar-pm: error: {text}", file=sys.stderr)
        return 2
    except _Interrupted as exc:
        print(f"planar-pm: {exc}", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print("planar-pm: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
