"""`python -m hil COMMAND ...`: the simulator entry points a person runs.

Commands are a table (name -> argparse factory, handler); add a row to add one.
Handlers raise CommandError (or a library error) with a message; main() prints
`hil: message` to stderr and returns 1.
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import time
from pathlib import Path

from sur.fileio import write_atomic

REPO_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_ELF = REPO_ROOT / "build" / "avr" / "sur.elf"


class CommandError(Exception):
    """A failure the user can act on; the message names the cause."""


def _write_atomic(path: Path, data: bytes) -> None:
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, data)


# ------------------------------------------------------------------ avr
def _avr_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--elf", type=Path, default=DEFAULT_ELF,
                   help="AVR image (default: build/avr/sur.elf)")
    _common_args(p)


def _common_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--pace", type=float, default=1.0,
                   help="simulated/wall time ratio; 1.0 = real time, 0 = as fast as possible")
    p.add_argument("--eeprom", type=Path, metavar="FILE",
                   help="EEPROM image: loaded at start if it exists, saved on exit")
    p.add_argument("--link-file", type=Path, metavar="PATH",
                   help="write the pty path (/dev/pts/N) into this file once it is ready")
    p.add_argument("--seconds", type=float, metavar="S",
                   help="stop after S simulated seconds (default: run until SIGINT/SIGTERM)")


def _check_common(args: argparse.Namespace) -> None:
    if args.pace < 0:
        raise CommandError(f"--pace must be >= 0, not {args.pace}")
    if args.seconds is not None and args.seconds <= 0:
        raise CommandError(f"--seconds must be > 0, not {args.seconds}")


def _serve(sim, args: argparse.Namespace, eeprom_size: int, run_chunk, interrupt=None) -> None:
    """Loads the EEPROM file, opens the pty, runs paced until a signal or --seconds, and
    saves the EEPROM file; the same for every simulator (AvrSim, NativeSim)."""
    stop = {"signal": None}
    if args.eeprom is not None and args.eeprom.exists():
        image = args.eeprom.read_bytes()
        if len(image) != eeprom_size:
            raise CommandError(f"{args.eeprom}: {len(image)} bytes, the EEPROM holds {eeprom_size}")
        sim.eeprom_write(image)
        sim.reset()
    pty = sim.open_pty(0)

    def on_signal(signum, frame):
        stop["signal"] = signum
        if interrupt is not None:
            interrupt()

    old = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        if args.link_file is not None:
            _write_atomic(args.link_file, (pty + "\n").encode())
        print(f"robot on {pty}", flush=True)
        t0 = sim.time_s
        while stop["signal"] is None:
            left = None if args.seconds is None else args.seconds - (sim.time_s - t0)
            if left is not None and left <= 1e-9:
                break
            run_chunk(0.01 if left is None else min(0.01, left), args.pace or None)
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
        if args.eeprom is not None:
            _write_atomic(args.eeprom, sim.eeprom_read())
        if args.link_file is not None:
            try:
                if args.link_file.read_text().strip() == pty:
                    args.link_file.unlink()
            except FileNotFoundError:
                pass


def _cmd_avr(args: argparse.Namespace) -> int:
    from hil.backends.avr import AvrSim

    _check_common(args)
    with AvrSim(args.elf) as sim:
        t_start, c_start = time.monotonic(), sim.cycle
        _serve(sim, args, sim.eeprom_size, lambda s, pace: sim.run_seconds(s, pace=pace), sim.interrupt)
        host_s = time.monotonic() - t_start
        ran = sim.cycle - c_start
        print(f"stopped at {sim.time_s:.3f} s simulated ({sim.cycle} cycles); "
              f"{ran / max(host_s, 1e-9) / 1e6:.1f} M cycles per host second "
              f"({ran / sim.frequency / max(host_s, 1e-9):.2f}x real time)", file=sys.stderr)
    return 0


def _cmd_native(args: argparse.Namespace) -> int:
    from hil.backends.native import EEPROM_SIZE, NativeSim

    _check_common(args)
    with NativeSim() as sim:
        _serve(sim, args, EEPROM_SIZE, lambda s, pace: sim.run_seconds(s, pace=pace))
        print(f"stopped at {sim.time_s:.3f} s simulated", file=sys.stderr)
    return 0


# ------------------------------------------------------------------ table
COMMANDS = {
    "avr": (_avr_args, _cmd_avr,
            "run the AVR image in simavr with USART0 on a pty (for `sur upload --port`)"),
    "native": (_common_args, _cmd_native,
               "run the native firmware build with USART0 on a pty (same protocol, no simavr)"),
}


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m hil", description="SUR IV simulators")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (add_args, handler, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        add_args(p)
        p.set_defaults(handler=handler)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from hil.backends.avr import AvrError
    from hil.backends.avr_build import BuildError

    try:
        return args.handler(args)
    except (CommandError, AvrError, BuildError, OSError, subprocess.CalledProcessError) as exc:
        print(f"hil: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
