"""Command-line interface: ``planar-pm <command>``.

Commands:
    paper     the paper's comparison (CTC, SCTC, ASCTC) for the named presets:
              results, Figures 5-8, metrics tables, an HTML replay; what
              ``make demo`` runs.
    simulate  one run, every setting from a preset, a TOML file or ``--set``.
    replay    replay results in meshcat: live (prints the URL) or ``--html``.
    info      the robot's parameters, a kinematics round trip, and the
              loop-closure residual along the paper's circle (eq. 62).
    urdf      write the URDF of the equivalent open chain (and its mesh).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from planar_pm.errors import (
    ConfigError,
    PlanarPMError,
    ReferencePathError,
    SingularConfigurationError,
    UnreachablePoseError,
)
from planar_pm.robots.rrr3.params import RobotParams
from planar_pm.robots.rrr3.robot import Robot
from planar_pm.sim.trajectory import Circle


def _robot(path: str | None) -> Robot:
    return Robot.paper() if path is None else Robot.from_urdf(path)


def cmd_info(args: argparse.Namespace) -> int:
    """Print parameters, an IK/FK round trip and closure residuals."""
    robot = _robot(args.urdf)
    print(f"planar_pm: {robot!r}  (URDF: {robot.urdf_path})")
    print("\nParameters")
    rows = robot.params.table()
    w = [max(len(r[k]) for r in rows) for k in range(4)]
    for r in rows:
        print(f"  {r[0]:<{w[0]}}  {r[2]:>{w[2]}} {r[3]:<{w[3]}}  {r[1]}")

    print("\nKinematics round trip (IK eq. 5 -> FK Newton on eq. 1)")
    X = np.array([0.528, 0.368, np.pi / 2])
    q_a = robot.inverse_kinematics(X)
    X2 = robot.forward_kinematics(q_a, guess=X + 0.01)
    q = robot.configuration(q_a, guess=X)
    print(f"  A0 pose X       = {np.array2string(X, precision=6)}  [m, m, rad]")
    print(f"  IK  q_a         = {np.array2string(q_a, precision=6)}  [rad]")
    print(f"  FK  X           = {np.array2string(X2, precision=6)}")
    print(f"  |X_FK - X|      = {np.abs(X2 - X).max():.2e}")
    print(f"  passive q_p     = {np.array2string(q[3:6], precision=6)}  [rad]")
    authors = robot.forward_kinematics([2.1636, 4.02, 0.5])
    print(
        f"  FK of the authors' initial angles (2.1636, 4.02, 0.5) = "
        f"{np.array2string(authors, precision=4)}  (paper: A0 = (0.528, 0.368))"
    )

    print(f"\nLoop closure along the paper's circle (eq. 62), {args.samples} samples over 6 s")
    t = np.linspace(0.0, 6.0, args.samples)
    start = time.perf_counter()
    res, serial, parallel = [], [], []
    guess = None
    for Xt in Circle.paper().position(t):
        q = robot.configuration(robot.inverse_kinematics(Xt), guess=Xt if guess is None else guess)
        guess = q[6:9]
        res.append(np.abs(robot.loop_closure_residual(q)).max())
        m = robot.singularity_measures(q)
        serial.append(m.serial.min())
        parallel.append(m.parallel)
    elapsed = time.perf_counter() - start
    print(f"  max |tip_i - C_i| (Pinocchio frames)  = {max(res):.2e} m")
    print(f"  min |sin q_p| (serial margin)         = {min(serial):.3f}")
    print(f"  min 1/cond(J_z1) (parallel margin)    = {min(parallel):.3f}")
    print(f"  {1e6 * elapsed / len(t):.0f} us per sample (IK + FK + residual + measures)")
    return 0


def _write_outputs(results, p, out: Path, figures: bool) -> str:
    """Results, figures and metrics of one preset in ``out``; returns the table."""
    from planar_pm._io import write_text
    from planar_pm.app import experiments

    out.mkdir(parents=True, exist_ok=True)
    for name, res in results.items():
        res.save(out / f"{name}.npz")
    rows = experiments.all_metrics(results, p.period)
    table = experiments.markdown_table(rows)
    write_text(out / "metrics.md", f"# {p.name}: {p.description}\n\n{table}\n")
    write_text(out / "metrics.csv", experiments.csv_text(rows))
    if figures:
        from planar_pm.viz import figures as fig

        fig.save_all(results, out, p.name)
    return table


def _export_replay(results, path: Path) -> None:
    """``results`` as a standalone HTML replay at ``path``."""
    from planar_pm.viz.visualization import Visualizer

    with Visualizer(Robot.paper(), quiet=True) as viz:
        viz.export_html(list(results), path)


def cmd_paper(args: argparse.Namespace) -> int:
    """The comparison of the paper for each preset asked."""
    from planar_pm._io import write_text
    from planar_pm.app import experiments

    names = list(experiments.presets()) if "all" in args.preset else args.preset
    out = Path(args.out)
    summary = ["# planar_pm: the paper's comparison", ""]
    for name in names:
        p = experiments.preset(name)
        if args.duration is not None:
            from dataclasses import replace

            p = replace(p, duration=args.duration)
        print(f"\n== {p.name}: {p.description} ({p.duration:g} s) ==", flush=True)
        t0 = time.perf_counter()
        results = experiments.run(p, args.controllers, progress=args.progress)
        wall = time.perf_counter() - t0
        table = _write_outputs(results, p, out / p.name, not args.no_figures)
        if not args.no_replay:
            _export_replay(results.values(), out / p.name / "replay.html")
        print(table)
        print(
            f"({wall:.1f} s wall, {len(results) * p.duration / wall:.1f}x real time; written to "
            f"{out / p.name})",
            flush=True,
        )
        summary += [f"## {p.name}: {p.description}", "", table, ""]
    write_text(out / "summary.md", "\n".join(summary))
    print(f"\nsummary: {out / 'summary.md'}")
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    """One run from a preset, a TOML file and ``--set`` overrides."""
    from planar_pm.app import config, experiments

    settings: dict = {}
    if args.preset:
        settings["preset"] = args.preset
    if args.config:
        settings.update(config.load_toml(args.config))
    for item in args.set:
        key, value = config.parse_set(item)
        settings[key] = value
    if args.controller:
        settings["controller"] = args.controller
    if args.duration is not None:
        settings["duration"] = config.check_value("duration", args.duration, "--duration")
    p, controller = config.build(settings)
    print(f"{controller.upper()} on preset {p.name!r} for {p.duration:g} s ...", flush=True)
    try:
        results = experiments.run(p, [controller], progress=args.progress)
    except ReferencePathError as exc:
        raise ConfigError(
            "trajectory", "settings", f"the path leaves the workspace: {exc}"
        ) from exc
    except (UnreachablePoseError, SingularConfigurationError) as exc:
        raise ConfigError("start.X0", "settings", f"cannot start there: {exc}") from exc
    print(_write_outputs(results, p, Path(args.out), not args.no_figures))
    print(f"written to {args.out}")
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    """Replay result files live, or export them as one HTML file."""
    from planar_pm.viz.visualization import Visualizer, load_results

    results = load_results(args.runs)
    if args.html:
        with Visualizer(Robot.paper(), quiet=True) as viz:
            path = viz.export_html(results, args.html, speed=args.speed)
        print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB); open it in any browser")
        return 0
    with Visualizer(Robot.paper()) as viz:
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
    """Write the paper's URDF (optionally with a platform payload)."""
    from planar_pm.robots.rrr3.urdf import write_urdf

    params = RobotParams.paper()
    if args.payload:
        params = params.with_payload(args.payload)
    path = write_urdf(params, args.out)
    print(f"wrote {path} and {path.parent / 'meshes' / 'platform.stl'}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``planar-pm``."""
    from planar_pm.robots.rrr3.urdf import PAPER_URDF

    parser = argparse.ArgumentParser(
        prog="planar-pm",
        description="3-RRR planar parallel manipulators on Pinocchio (planar_pm).",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    from planar_pm.app.config import SCHEMA

    p = sub.add_parser(
        "paper",
        help="the paper's comparison: results, Figures 5-8, metrics",
        description="Simulate CTC, SCTC and ASCTC on each preset (paper: the text; "
        "authors: the authors' Simulink settings; model_error: payload and heavier links, "
        "where the adaptation matters) and write, per preset, one .npz per controller, "
        "figure5-8.png, metrics.md and metrics.csv; then summary.md.",
    )
    p.add_argument("--out", default="out", help="output directory (default: out)")
    p.add_argument(
        "--preset",
        nargs="+",
        default=["all"],
        choices=["all", "paper", "authors", "model_error"],
        help="presets to run (default: all)",
    )
    p.add_argument(
        "--controllers",
        nargs="+",
        default=["ctc", "sctc", "asctc"],
        choices=["ctc", "sctc", "asctc"],
        help="controllers (default: all three)",
    )
    p.add_argument("--duration", type=float, help="override the run length [s] (default 20)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--no-replay", action="store_true", help="skip the HTML replay")
    p.add_argument("--progress", action="store_true", default=None, help="show progress bars")
    p.set_defaults(func=cmd_paper)

    p = sub.add_parser(
        "replay",
        help="replay .npz results in meshcat (live, or --html for one offline file)",
        description="Show the robot of the first run moving, and every run's end-effector "
        "path as a coloured ghost (CTC green, SCTC blue, ASCTC red). Live in a local meshcat "
        "server by default (the URL is printed); --html writes one standalone HTML file "
        "with an animation and play controls.",
    )
    p.add_argument("runs", nargs="+", help="SimResult files (.npz) from paper or simulate")
    p.add_argument("--html", help="write a standalone HTML replay here instead")
    p.add_argument("--speed", type=float, default=1.0, help="playback speed (default 1)")
    p.add_argument("--loop", action="store_true", help="replay live until Ctrl-C")
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser(
        "simulate",
        help="one run, every setting from a preset, a TOML file or --set",
        description="One controller on one preset, with overrides from a TOML file "
        "(--config) and flags (--set KEY=VALUE, the value in TOML syntax). Writes the "
        ".npz, figures and metrics to --out.",
        epilog="configuration keys: " + ", ".join(SCHEMA),
    )
    p.add_argument("--controller", choices=["ctc", "sctc", "asctc"], help="default: asctc")
    p.add_argument(
        "--preset",
        choices=["paper", "authors", "model_error"],
        help="base settings (default: paper)",
    )
    p.add_argument("--config", help="TOML file of settings (see the keys below)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one setting, e.g. --set controller_params.Kp=80",
    )
    p.add_argument("--duration", type=float, help="run length [s]")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--progress", action="store_true", default=None, help="show a progress bar")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("info", help="parameters, kinematics round trip, loop closure on the circle")
    p.add_argument("--urdf", help="URDF of the equivalent open chain (default: the paper's)")
    p.add_argument(
        "--samples", type=int, default=121, help="samples along the circle (default 121)"
    )
    p.set_defaults(func=cmd_info)
    p = sub.add_parser("urdf", help="write the paper robot's URDF and platform mesh")
    p.add_argument(
        "--out", type=Path, default=PAPER_URDF, help=f"output file (default {PAPER_URDF})"
    )
    p.add_argument("--payload", type=float, default=0.0, help="payload mass at P [kg]")
    p.set_defaults(func=cmd_urdf)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; library errors print one line and exit with status 2."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except PlanarPMError as exc:
        print(f"planar-pm: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
