"""``sur-sim``: the simulator's command line (SCENARIO.md).

    sur-sim openmv SCRIPT.py [--scenario S.toml] [--frames N] [--seed N]

Commands are a table, name -> (argparse factory, handler, help); add a row to add one (the
lead adds ``run`` and ``campaign``). Handlers raise :class:`CommandError` for bad input (a
library's input error is turned into one where it is caught): ``main`` prints
``sur-sim: message`` and returns 2; a camera script that fails, or any other exception, is a
failure of the run: the message and 1.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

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


# name -> (argparse factory, handler, help)
COMMANDS = {
    "openmv": (_openmv_args, _cmd_openmv, "run a camera script under the OpenMV emulation on rendered frames"),
}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description="SUR IV simulator")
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
    except CommandError as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return 2
    except ScriptError as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # internal failure: say what, exit 1
        print(f"{PROG}: internal error: {type(e).__name__}: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
