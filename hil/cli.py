"""``sur-sim``: the simulator's command line (SCENARIO.md).

    sur-sim run SCENARIO.toml [--backend native|avr] [--out DIR] [--seed N] [--set KEY=VALUE]... [--no-plots]
    sur-sim campaign CAMPAIGN.toml --out DIR [--workers N | --scheduler tcp://HOST:PORT] [--keep-runs]
    sur-sim openmv SCRIPT.py [--scenario S.toml] [--frames N] [--seed N]
    sur-sim why RUN T [--window S] [--param NAME=VALUE]... [--png FILE | --no-plot]

Commands are a table, name -> (argparse factory, handler, help); add a row to add one.
Handlers raise ScenarioError or CommandError for bad input: ``main`` prints
``sur-sim: message`` and returns 2 (nothing is written). A camera script that fails, a
simulation failure (SimError) or any other exception is a failure of the run: the message
and 1. 0: simulated to the end.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hil.scenario import ScenarioError, load
from hil.sim.run import SimError

__all__ = ["main", "COMMANDS", "SimError", "CommandError"]

PROG = "sur-sim"


class CommandError(Exception):
    """Bad input the user can fix; the message names the problem (exit status 2)."""


# ------------------------------------------------------------------ openmv
def _openmv_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("script", type=Path, metavar="SCRIPT.py", help="the camera script (e.g. firmware/openmv/main.py)")
    p.add_argument("--scenario", type=Path, metavar="S.toml",
                   help="pool, robot start and obstacles (default: an empty pool, robot at the start)")
    p.add_argument("--frames", type=int, default=100, metavar="N", help="stop after N frames (default 100)")
    p.add_argument("--seed", type=int, default=None, help="noise seed (default: the scenario's sim.seed, else 1)")


def _cmd_openmv(args) -> int:
    from hil.camera.render import Renderer
    from hil.camera.runner import load_config
    from hil.camera.scene import Scene, SceneError, load_scene
    from hil.openmv.board import Board

    if not args.script.is_file():
        raise CommandError(f"{args.script}: no such script")
    if args.frames < 1:
        raise CommandError(f"--frames must be >= 1, not {args.frames}")
    seed = args.seed
    if args.scenario is not None:
        try:
            scene = load_scene(args.scenario)
        except SceneError as e:
            raise CommandError(str(e)) from None
        if seed is None:
            import tomllib
            seed = tomllib.loads(args.scenario.read_text()).get("sim", {}).get("seed", 1)
    else:
        scene = Scene()
    seed = 1 if seed is None else int(seed)
    cfg_dir = args.script.parent if (args.script.parent / "config.py").is_file() else None
    lens = load_config(cfg_dir)["LENS_OFFSET_B"] if cfg_dir else (0.0, 0.0, 0.0)
    renderer = Renderer(scene, seed=seed)
    import numpy as np
    from hil.camera.render import rot_zyx
    pose = scene.robot_pose()
    R = rot_zyx(*pose[3:])
    o = np.asarray(pose[:3]) + R @ np.asarray(lens, dtype=float)

    def frame(t_s):
        return renderer.render(o, R, scene.obstacle_states(t_s))

    board = Board(frame, fps=scene.camera.fps, max_frames=args.frames,
                  stdout=lambda text: (sys.stdout.write(text), sys.stdout.flush()))
    board.start(args.script)
    try:
        board.run_to_end()
    finally:
        board.close()
    tx = len(board.uart_tx)
    print(f"{PROG}: {board.frames} frames, {board.time_us / 1e6:.2f} s simulated, "
          f"{tx} bytes written to the UART", file=sys.stderr)
    return 0


# ---------------------------------------------------------------------- run
def _run_parser(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", metavar="SCENARIO.toml")
    p.add_argument("--backend", choices=("native", "avr"), help="override sim.backend")
    p.add_argument("--out", default="build/sim", metavar="DIR", help="output folder (default build/sim)")
    p.add_argument("--seed", type=int, help="override sim.seed")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key by its dotted path; VALUE is TOML (repeatable)")
    p.add_argument("--no-plots", action="store_true",
                   help="campaign mode: skip track.png (the other files are written as usual)")


def _run(args) -> int:
    overrides = list(args.sets)
    if args.seed is not None:
        overrides.append(("sim.seed", args.seed))
    if args.backend is not None:
        overrides.append(("sim.backend", args.backend))
    scn = load(args.scenario, overrides)
    from hil.sim.run import run_scenario
    bar = None
    progress = None
    if sys.stderr.isatty():
        from tqdm import tqdm
        bar = tqdm(total=round(scn.sim.duration_s), unit="sim s", desc=scn.path.name, leave=False)

        def progress(t, total):
            bar.n = min(round(t), bar.total)
            bar.refresh()
    try:
        report = run_scenario(scn, args.out, progress=progress, plots=not args.no_plots)
    finally:
        if bar is not None:
            bar.close()
    print(f"{report['result']}: {report['sim_time_s']:.1f} s simulated in {report['wall_time_s']:.1f} s; "
          f"files in {args.out}")
    return 0


# ----------------------------------------------------------------- campaign
def _campaign_parser(p: argparse.ArgumentParser) -> None:
    p.add_argument("campaign", metavar="CAMPAIGN.toml")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created; files replaced)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, metavar="N",
                   help="a LocalCluster of N worker processes, one thread each (default: the number of cores)")
    g.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on the dask cluster at this scheduler")
    p.add_argument("--keep-runs", action="store_true", help="also write every run's files under DIR/runs/")


def _campaign(args) -> int:
    from hil.campaign.spec import load_campaign
    if args.workers is not None and args.workers < 1:
        raise CommandError(f"--workers must be >= 1, not {args.workers}")
    camp = load_campaign(args.campaign)        # a bad file: exit 2 before anything is written
    from hil.campaign.runner import run_campaign
    try:
        fig = run_campaign(camp, args.out, workers=args.workers, scheduler=args.scheduler, keep_runs=args.keep_runs)
    except OSError as e:                       # e.g. no scheduler at --scheduler
        raise SimError(f"campaign: {type(e).__name__}: {e}") from None
    print(f"{fig['trials']} trials ({len(camp.cells)} cells x {camp.trials}) + {fig['baseline_runs']} baseline runs, "
          f"{fig['errors']} errors, in {fig['wall_s']:.1f} s ({fig['tasks_per_s_per_worker']} runs/s per worker); "
          f"files in {args.out}")
    return 0


# ---------------------------------------------------------------------- why
def _why_parser(p: argparse.ArgumentParser) -> None:
    p.add_argument("run", type=Path, metavar="RUN",
                   help="a run folder (sur-sim run --out) or a .tlog (sur monitor --tlog)")
    p.add_argument("t", type=float, metavar="T", help="the time to explain, s since the start (the tlog's clock)")
    p.add_argument("--window", type=float, default=10.0, metavar="S",
                   help="replay the avoidance from S seconds before T (default 10)")
    p.add_argument("--param", dest="params", action="append", default=[], metavar="NAME=VALUE",
                   help="a robot parameter the tlog does not hold (default: the firmware's; repeatable)")
    p.add_argument("--png", type=Path, metavar="FILE",
                   help="the picture (default RUN/why_T.png for a run folder)")
    p.add_argument("--no-plot", action="store_true", help="text only")


def _why(args) -> int:
    from hil.sim import why
    given = {}
    for kv in args.params:
        name, sep, value = kv.partition("=")
        try:
            given[name.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep:
            raise CommandError(f"--param {kv!r}: expected NAME=NUMBER")
    try:
        run = why.load_run(args.run, given)
        steps = why.replay(run, args.t, args.window)
        text = why.explain(run, steps, args.window)
        png = None
        if not args.no_plot:
            png = args.png or (args.run / f"why_{args.t:g}.png" if args.run.is_dir() else None)
            if png is not None:
                data = why.plot_png(run, steps)
                tmp = png.with_name(png.name + ".part")       # nothing half-written
                tmp.write_bytes(data)
                tmp.replace(png)
    except why.WhyError as e:
        raise CommandError(str(e)) from None
    except OSError as e:
        raise CommandError(f"{e.filename or args.run}: {e.strerror or e}") from None
    sys.stdout.write(text)
    if png is not None:
        print(f"picture: {png}")
    return 0


# name -> (argparse factory, handler, help)
COMMANDS = {
    "run": (_run_parser, _run, "simulate one pool run to its end: the firmware, the pool, the sensors and the "
                               "host tool in one simulated clock; report.json, truth.csv, obstacles.csv, "
                               "host.tlog, camera.tlog and track.png in DIR"),
    "campaign": (_campaign_parser, _campaign, "run many trials of a base scenario on dask.distributed; "
                                              "trials.csv, summary.csv, paired.csv and report.md in DIR"),
    "openmv": (_openmv_args, _cmd_openmv, "run a camera script under the OpenMV emulation on rendered frames"),
    "why": (_why_parser, _why, "explain the avoidance's decision at time T of a run: its own code (avoid.c) "
                               "replayed on the robot's telemetry in host.tlog, beside what the robot reported"),
}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description="The SUR IV pool simulator.")
    sub = p.add_subparsers(dest="cmd", required=True, metavar="COMMAND")
    for name, (factory, handler, help_) in COMMANDS.items():
        sp = sub.add_parser(name, help=help_, description=help_)
        factory(sp)
        sp.set_defaults(handler=handler)
    return p


def main(argv=None) -> int:
    from hil.openmv.board import ScriptError

    try:
        args = build_parser().parse_args(argv)
    except SystemExit as e:
        return e.code if isinstance(e.code, int) else 2
    try:
        return int(args.handler(args) or 0)
    except (ScenarioError, CommandError) as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return 2
    except (SimError, ScriptError) as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 1
    except Exception as e:  # a bug or a backend failure (e.g. the AVR core halted): exit 1
        import traceback
        traceback.print_exc()
        print(f"{PROG}: internal error: {type(e).__name__}: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
