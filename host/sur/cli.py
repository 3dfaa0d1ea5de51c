"""The ``sur`` command: a thin layer over the library (sur.mission, sur.link, sur.wpl, sur.plan).

    sur upload MISSION --port URL [--baud 115200] [--timeout S] [--retries N]
    sur download --port URL -o MISSION
    sur clear --port URL
    sur camera deploy --drive PATH             (the OpenMV scripts onto the camera's USB drive)
    sur plan ... / sur bench planners ...      (from sur.plan.cli)

URL is anything pyserial's ``serial_for_url`` opens: /dev/ttyUSB0, /dev/pts/N, socket://host:port.
Every expected failure is a :class:`~sur.errors.SurError`, caught once in :func:`main`, printed
as ``sur: message`` on stderr, and turned into its exit code.
"""

from __future__ import annotations

import argparse
import functools
import os
import sys

from . import mission, wpl
from .errors import InputFileError, SurError, UsageError
from .link import DEFAULT_BAUD, Link
from .plan import cli as plan_cli

PROG = "sur"


class Session:
    """What a command opened; :func:`main` closes it in ``finally``."""

    def __init__(self):
        self.link: Link | None = None

    def open(self, args) -> Link:
        self.link = Link(args.port, baudrate=args.baud)
        return self.link

    def close(self) -> None:
        if self.link is not None:
            self.link.close()
            self.link = None


# ---------------------------------------------------------------------- progress on stderr
class ProgressBar:
    """``progress(done, total)`` as a bar on a tty, else one final line."""

    WIDTH = 30

    def __init__(self, label: str, stream=None):
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.total = None
        self.done = 0

    def __call__(self, done: int, total: int) -> None:
        self.done, self.total = done, total
        if self.tty:
            filled = self.WIDTH * done // total if total else self.WIDTH
            bar = "#" * filled + "." * (self.WIDTH - filled)
            self.stream.write(f"\r{self.label} [{bar}] {done}/{total}")
            self.stream.flush()

    def finish(self) -> None:
        if self.tty and self.total is not None:
            self.stream.write("\n")
            self.stream.flush()


def _transfer_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--port", required=True, metavar="URL",
                   help="serial port or pyserial URL (/dev/ttyUSB0, /dev/pts/N, socket://host:port)")
    p.add_argument("--baud", type=int, default=DEFAULT_BAUD, help="baud rate (default %(default)s)")
    p.add_argument("--timeout", type=_positive, default=mission.TIMEOUT_S, metavar="S",
                   help="seconds to wait for each answer before resending (default %(default)s)")
    p.add_argument("--retries", type=_nonneg_int, default=mission.RETRIES, metavar="N",
                   help="resends after a timeout (default %(default)s)")
    p.add_argument("--heartbeat-timeout", type=_positive, default=None, metavar="S",
                   help="seconds to wait for the robot's first HEARTBEAT (it sends one a second; "
                        f"default: (retries + 1) x timeout, at most {mission.HEARTBEAT_TIMEOUT_S:g})")


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not v > 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive number of seconds, got {text}")
    return v


def _nonneg_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {v}")
    return v


def _timing(args) -> dict:
    hb = args.heartbeat_timeout
    if hb is None:
        hb = min(mission.HEARTBEAT_TIMEOUT_S, (args.retries + 1) * args.timeout)
    return dict(timeout_s=args.timeout, retries=args.retries, heartbeat_timeout_s=hb)


# ---------------------------------------------------------------------- commands
def do_upload(args, session: Session) -> int:
    items = wpl.read(args.mission)  # a bad file fails before the port is touched
    link = session.open(args)
    bar = ProgressBar("upload")
    try:
        mission.upload(link, items, progress=bar, **_timing(args))
    finally:
        bar.finish()
    print(f"uploaded {len(items)} items to system {link.target_system} on {args.port}")
    return 0


def do_download(args, session: Session) -> int:
    out = os.path.abspath(args.output)
    folder = os.path.dirname(out)
    if not os.path.isdir(folder):
        raise InputFileError(f"{args.output}: cannot write: no such folder {folder}")
    if not os.access(folder, os.W_OK):
        raise InputFileError(f"{args.output}: cannot write: permission denied on {folder}")
    link = session.open(args)
    bar = ProgressBar("download")
    try:
        items = mission.download(link, progress=bar, **_timing(args))
    finally:
        bar.finish()
    try:
        wpl.write(args.output, items)
    except OSError as e:
        raise InputFileError(f"{args.output}: cannot write: {e.strerror or e}") from None
    print(f"downloaded {len(items)} items from system {link.target_system} to {args.output}")
    return 0


def do_clear(args, session: Session) -> int:
    link = session.open(args)
    mission.clear(link, **_timing(args))
    print(f"cleared the mission of system {link.target_system} on {args.port}")
    return 0


def _upload_parser(p):
    p.add_argument("mission", metavar="MISSION", help="QGC WPL 110 mission file (MAV_FRAME_LOCAL_NED)")
    _transfer_args(p)


def _download_parser(p):
    _transfer_args(p)
    p.add_argument("-o", "--output", required=True, metavar="MISSION",
                   help="QGC WPL 110 file to write (written only when the whole mission arrived)")


def do_camera_deploy(args, session: Session) -> int:
    from . import camera
    written = camera.deploy(args.drive)
    print(f"copied {len(written)} scripts to {args.drive} (compiled with {camera.mpy_cross_version()}); "
          "reset the camera or power-cycle it to run main.py")
    return 0


def _camera_parser(p):
    sub = p.add_subparsers(dest="camera_cmd", required=True, metavar="ACTION")
    d = sub.add_parser("deploy", help="copy firmware/openmv/*.py to the camera's USB drive",
                       description="check that every script compiles with mpy-cross 1.26, then copy "
                                   "them to the OpenMV's USB drive (temporary file, then rename)")
    d.add_argument("--drive", required=True, metavar="PATH",
                   help="the mounted camera drive, e.g. /media/$USER/OPENMV")


def do_camera(args, session: Session) -> int:
    return do_camera_deploy(args, session)


# name -> (handler, argparse factory, help)
COMMANDS = {
    "upload": (do_upload, _upload_parser, "write a mission file to the robot"),
    "download": (do_download, _download_parser, "read the robot's mission into a file"),
    "clear": (do_clear, _transfer_args, "erase the robot's mission"),
    "camera": (do_camera, _camera_parser, "the OpenMV camera's scripts (deploy)"),
}


def build_parser(session: Session) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description="SUR IV host tools: plan, upload and read back missions.")
    from . import __version__
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="cmd", required=True, metavar="COMMAND")
    for name, (handler, factory, help_) in COMMANDS.items():
        sp = sub.add_parser(name, help=help_, description=help_)
        factory(sp)
        sp.set_defaults(func=functools.partial(handler, session=session))
    plan_cli.register(sub)
    return p


def main(argv=None) -> int:
    session = Session()
    try:
        parser = build_parser(session)
        try:
            args = parser.parse_args(argv)
        except SystemExit as e:  # argparse: usage errors (2) and --help (0)
            return e.code if isinstance(e.code, int) else 2
        return int(args.func(args) or 0)
    except SurError as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    finally:
        session.close()


if __name__ == "__main__":
    sys.exit(main())
