"""`sur-sim`: the simulator's command line (SCENARIO.md).

    sur-sim run SCENARIO.toml [--backend native|avr] [--out DIR] [--seed N] [--set KEY=VALUE]...

Commands are a table (name -> argparse factory, handler); add a row to add one. Handlers
raise SimError (or ScenarioError) with a message; main() prints `sur-sim: message` to stderr.
Exit status: 0 simulated to the end, 2 a bad scenario (the message names the key and the
file; nothing is written), 1 any other failure.
"""

from __future__ import annotations

import argparse
import sys

from hil.scenario import ScenarioError, load
from hil.sim.run import SimError

__all__ = ["main", "COMMANDS", "SimError"]


# ---------------------------------------------------------------------- run
def _run_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("run", help="simulate one scenario to its end",
                       description="Simulate one pool run: the firmware, the pool, the sensors and the host "
                                   "tool in one simulated clock; write report.json, truth.csv, obstacles.csv, "
                                   "host.tlog, camera.tlog and track.png into DIR.")
    p.add_argument("scenario", metavar="SCENARIO.toml")
    p.add_argument("--backend", choices=("native", "avr"), help="override sim.backend")
    p.add_argument("--out", default="build/sim", metavar="DIR", help="output folder (default build/sim)")
    p.add_argument("--seed", type=int, help="override sim.seed")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key by its dotted path; VALUE is TOML (repeatable)")
    return p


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
        report = run_scenario(scn, args.out, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    print(f"{report['result']}: {report['sim_time_s']:.1f} s simulated in {report['wall_time_s']:.1f} s; "
          f"files in {args.out}")
    return 0


COMMANDS = {
    "run": (_run_parser, _run),
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="sur-sim", description="The SUR IV pool simulator.")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for factory, handler in COMMANDS.values():
        factory(sub).set_defaults(handler=handler)
    args = ap.parse_args(argv)
    try:
        return args.handler(args)
    except ScenarioError as e:
        print(f"sur-sim: {e}", file=sys.stderr)
        return 2
    except SimError as e:
        print(f"sur-sim: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("sur-sim: interrupted", file=sys.stderr)
        return 1
    except Exception as e:     # a bug or a backend failure (e.g. the AVR core halted): exit 1
        import traceback
        traceback.print_exc()
        print(f"sur-sim: internal error: {type(e).__name__}: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
