"""The ``sur`` command: a thin layer over the library (sur.mission, sur.link, sur.wpl, sur.plan).

    sur upload MISSION --port URL [--baud 115200] [--timeout S] [--retries N] [--no-reset]
    sur download --port URL -o MISSION
    sur clear --port URL
    sur arm | disarm | start --port URL         COMMAND_LONG, waits for the COMMAND_ACK
    sur stop --port URL [--disarm]              hold (MAV_CMD_DO_PAUSE_CONTINUE 0), then disarm
    sur monitor --port URL [--tlog FILE] [--duration S] [--reset]
    sur key new FILE [--force]                  a random MAVLink 2 signing key (hex, mode 0600)
    sur key install --port URL --key FILE [--old-key FILE]   SETUP_SIGNING, proven by a signed round trip
    sur key remove --port URL --key FILE        the robot's key removed (a SETUP_SIGNING of zeros)
    every command that talks to the robot takes --key FILE: it then signs what it sends and
    checks the robot's signatures (FILE: 64 hex digits, or a passphrase as MAVProxy's
    `signing setup PASSPHRASE`, whose SHA-256 is the key)
    sur camera deploy --drive PATH             (the OpenMV scripts onto the camera's USB drive)
    sur plan ... / sur bench planners ...      (from sur.plan.cli)

URL is anything pyserial's ``serial_for_url`` opens: /dev/ttyUSB0, /dev/pts/N, socket://host:port.
upload, download and clear open the port as pyserial does by default (DTR raised: a Mega
resets); arm, disarm, start, stop and monitor open it with DTR and RTS low (``--no-reset``),
and every command takes ``--reset`` / ``--no-reset``. With --no-reset on a real serial
device, a robot that rebooted anyway (a Linux tty open raises DTR) is reported on stderr.
Every expected failure is a :class:`~sur.errors.SurError`, caught once in :func:`main`, printed
as ``sur: message`` on stderr, and turned into its exit code.
"""

from __future__ import annotations

import argparse
import functools
import os
import signal
import sys
import tempfile
import threading

from . import command, keys, mission, monitor, wpl
from .errors import InputFileError, LinkTimeout, SurError, UsageError
from .link import DEFAULT_BAUD, Link
from .plan import cli as plan_cli

PROG = "sur"


def warn(text: str) -> None:
    print(f"{PROG}: warning: {text}", file=sys.stderr, flush=True)


REBOOT_HINT = ("the OS raised DTR when it opened the port; see README, 'Connecting without a reset', "
               "for the hardware fix")


def reboot_warning(info) -> str:
    up = info.uptime_at_open_s
    when = f"it booted {-up:.1f} s after the port opened" if up <= 0 else f"it had been up {up:.1f} s"
    return f"the robot rebooted when the port opened ({when}; reset cause: {info.cause}); {REBOOT_HINT}"


class Session:
    """What a command opened; :func:`main` closes it in ``finally``."""

    def __init__(self):
        self.link: Link | None = None
        self.tlog: monitor.Tlog | None = None
        self.boot_checked = False

    def open(self, args, heartbeat_timeout_s: float | None = None) -> Link:
        """Open the port. With --no-reset on a device where DTR applies, also wait for the
        robot (HEARTBEAT, then SUR_STATUS) and warn when it rebooted anyway."""
        key = keys.read_key_file(args.key) if getattr(args, "key", None) else None  # before the port
        self.link = Link(args.port, baudrate=args.baud, reset=args.reset)
        if key is not None:
            self.link.setup_signing(key)
        if heartbeat_timeout_s is not None and not self.link.reset and self.link.dtr_applies:
            self.link.wait_heartbeat(heartbeat_timeout_s)
            self.check_boot(wait_s=1.5)
        return self.link

    def check_boot(self, wait_s: float = 0.0) -> None:
        """Warn once when the robot's first SUR_STATUS says it booted as the port opened."""
        link = self.link
        if self.boot_checked or link is None or link.reset or not link.dtr_applies:
            return
        info = link.boot_info(wait_s)
        if info is None:
            return
        self.boot_checked = True
        if info.fresh:
            warn(reboot_warning(info))

    def close(self) -> None:
        if self.tlog is not None:
            self.tlog.close()
            self.tlog = None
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


def _port_args(p: argparse.ArgumentParser, reset: bool, key: bool = True) -> None:
    p.add_argument("--port", required=True, metavar="URL",
                   help="serial port or pyserial URL (/dev/ttyUSB0, /dev/pts/N, socket://host:port)")
    if key:
        p.add_argument("--key", metavar="FILE", default=None,
                       help="MAVLink 2 signing key file (64 hex digits, or a passphrase as MAVProxy's "
                            "`signing setup`): sign what we send, check what the robot sends")
    p.add_argument("--baud", type=int, default=DEFAULT_BAUD, help="baud rate (default %(default)s)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--reset", dest="reset", action="store_true",
                   help="open the port with DTR raised, which resets an Arduino Mega"
                        + (" (default)" if reset else ""))
    g.add_argument("--no-reset", dest="reset", action="store_false",
                   help="open the port with DTR and RTS low, so the robot keeps running where the OS "
                        "and adapter allow it (warns when it rebooted anyway)" + ("" if reset else " (default)"))
    p.set_defaults(reset=reset)


def _transfer_args(p: argparse.ArgumentParser, timeout_s: float = mission.TIMEOUT_S,
                   retries: int = mission.RETRIES, reset: bool = True) -> None:
    _port_args(p, reset)
    p.add_argument("--timeout", type=_positive, default=timeout_s, metavar="S",
                   help="seconds to wait for each answer before resending (default %(default)s)")
    p.add_argument("--retries", type=_nonneg_int, default=retries, metavar="N",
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
    link = session.open(args, _timing(args)["heartbeat_timeout_s"])
    bar = ProgressBar("upload")
    stats = mission.TransferStats()
    try:
        mission.upload(link, items, progress=bar, stats=stats, **_timing(args))
    finally:
        bar.finish()
    print(f"uploaded {len(items)} items to system {link.target_system} on {args.port} ({_retries(stats)})")
    return 0


def _retries(stats: mission.TransferStats) -> str:
    n = stats.retries
    return f"{n} {'retry' if n == 1 else 'retries'}"


def check_output(path: str) -> None:
    """UsageError before any transfer when ``path`` cannot be written: it is a folder, its
    folder does not exist, or a file cannot be created there (tried, and removed again)."""
    out = os.path.abspath(path)
    folder = os.path.dirname(out)
    if os.path.isdir(out):
        raise UsageError(f"{path}: cannot write: it is a folder (give a file name, "
                         f"e.g. {os.path.join(path, 'mission.waypoints')})")
    if not os.path.isdir(folder):
        raise UsageError(f"{path}: cannot write: no such folder {folder}")
    try:
        fd, probe = tempfile.mkstemp(prefix=".sur-probe-", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise UsageError(f"{path}: cannot write in {folder}: {e.strerror or e}") from None


def do_download(args, session: Session) -> int:
    check_output(args.output)
    link = session.open(args, _timing(args)["heartbeat_timeout_s"])
    bar = ProgressBar("download")
    stats = mission.TransferStats()
    try:
        items = mission.download(link, progress=bar, stats=stats, **_timing(args))
    finally:
        bar.finish()
    try:
        wpl.write(args.output, items)
    except OSError as e:
        raise InputFileError(f"{args.output}: cannot write: {e.strerror or e}") from None
    print(f"downloaded {len(items)} items from system {link.target_system} to {args.output} ({_retries(stats)})")
    return 0


def do_clear(args, session: Session) -> int:
    link = session.open(args, _timing(args)["heartbeat_timeout_s"])
    stats = mission.TransferStats()
    mission.clear(link, stats=stats, **_timing(args))
    print(f"cleared the mission of system {link.target_system} on {args.port} ({_retries(stats)})")
    return 0


def _command_timing(args) -> dict:
    t = _timing(args)
    return dict(timeout_s=t["timeout_s"], retries=t["retries"], heartbeat_timeout_s=t["heartbeat_timeout_s"])


def _report_command(res) -> None:
    print(f"{res.command_name}: {res.result_name}")
    for t in res.texts:
        print(f"  robot says: {t}")


def _do_command(fn, args, session: Session) -> int:
    link = session.open(args, _timing(args)["heartbeat_timeout_s"])
    res = fn(link, **_command_timing(args))
    session.check_boot()
    if res.accepted:
        _report_command(res)
    command.check(res)
    return 0


def do_arm(args, session: Session) -> int:
    return _do_command(command.arm, args, session)


def do_disarm(args, session: Session) -> int:
    return _do_command(command.disarm, args, session)


def do_start(args, session: Session) -> int:
    return _do_command(command.start, args, session)


def do_stop(args, session: Session) -> int:
    """Hold; with --disarm, disarm afterwards whatever the hold's answer (a robot that was not
    swimming refuses the hold), and succeed when the disarm is accepted."""
    link = session.open(args, _timing(args)["heartbeat_timeout_s"])
    held = command.hold(link, **_command_timing(args))
    session.check_boot()
    if not args.disarm:
        if held.accepted:
            _report_command(held)
        command.check(held)
        return 0
    _report_command(held)
    off = command.disarm(link, **_command_timing(args))
    if off.accepted:
        _report_command(off)
    command.check(off)
    return 0


def _command_parser(p):
    _transfer_args(p, timeout_s=command.TIMEOUT_S, retries=command.RETRIES, reset=False)


def _stop_parser(p):
    _command_parser(p)
    p.add_argument("--disarm", action="store_true",
                   help="disarm after the hold (thrusters off), even when the robot refused the hold")


def do_monitor(args, session: Session) -> int:
    if args.tlog:
        check_output(args.tlog)
    link = session.open(args)
    if args.tlog:
        session.tlog = monitor.Tlog(args.tlog)
        link.add_listener(session.tlog.write)
    state = monitor.MonitorState(link.dialect)
    tty = sys.stdout.isatty()
    shown = {"lines": 0}

    def show(st, now):
        session.check_boot()
        if tty:
            text = st.render(now)
            up = f"\x1b[{shown['lines']}F" if shown["lines"] else ""
            sys.stdout.write(up + "\x1b[J" + text + "\n")
            shown["lines"] = text.count("\n") + 1
        else:
            sys.stdout.write(st.line(now) + "\n")
        sys.stdout.flush()

    # Ctrl-C (SIGINT) is how the monitor ends, also when started with SIGINT ignored (a
    # script's background job, some IDEs and test runners: Python would leave it ignored and
    # nothing but SIGKILL would stop it). The first one ends the watch between two messages:
    # raised as KeyboardInterrupt wherever it fell, it could fall between the .tlog's write of
    # a packet and its count, and the count said one packet less than the file held. A second
    # one interrupts whatever runs.
    stop = threading.Event()
    previous = None

    def on_sigint(signum, frame):
        if stop.is_set():
            raise KeyboardInterrupt
        stop.set()

    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        monitor.watch(link, state, duration_s=args.duration, refresh_s=0.5 if tty else 1.0, on_refresh=show,
                      stop=stop)
    except KeyboardInterrupt:
        pass  # Ctrl-C is how a person ends the monitor
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
    if args.tlog:
        print(f"{PROG}: {session.tlog.packets} packets recorded to {args.tlog}", file=sys.stderr)
    if "HEARTBEAT" not in state.counts and args.duration is not None:
        raise LinkTimeout(f"{link.name}: timeout: no HEARTBEAT from the robot within {args.duration:g} s "
                          f"(is it powered, on this port, at this baud rate?)")
    return 0


def _monitor_parser(p):
    _port_args(p, reset=False)
    p.add_argument("--tlog", metavar="FILE", help="record every packet received as a MAVProxy-style .tlog")
    p.add_argument("--duration", type=_positive, default=None, metavar="S",
                   help="stop after S seconds (default: run until Ctrl-C)")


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


def do_key(args, session: Session) -> int:
    if args.key_cmd == "new":
        keys.write_key_file(args.file, keys.new_key(), force=args.force)
        print(f"wrote a new signing key to {args.file} (mode 0600); install it with "
              f"`sur key install --port URL --key {args.file}`")
        return 0
    key = keys.read_key_file(args.key)
    old = keys.read_key_file(args.old_key) if getattr(args, "old_key", None) else None
    session.link = link = Link(args.port, baudrate=args.baud, reset=args.reset)
    t = dict(timeout_s=args.timeout, retries=args.retries, heartbeat_timeout_s=args.heartbeat_timeout or 3.0)
    if args.key_cmd == "install":
        keys.install(link, key, old_key=old, **t)
        print(f"installed the signing key of {args.key} on system {link.target_system} ({args.port}); "
              "a signed command was accepted")
        return 0
    link.setup_signing(key, allow_unsigned=True)
    keys.remove(link, **t)
    print(f"removed the signing key of system {link.target_system} ({args.port}): it obeys unsigned messages again")
    return 0


def _key_parser(p):
    sub = p.add_subparsers(dest="key_cmd", required=True, metavar="ACTION")
    n = sub.add_parser("new", help="write a random 32-byte signing key (64 hex digits, mode 0600)")
    n.add_argument("file", metavar="FILE")
    n.add_argument("--force", action="store_true", help="replace an existing file")
    for name, text in (("install", "send the key with SETUP_SIGNING; a signed round trip proves it took"),
                       ("remove", "remove the robot's key (SETUP_SIGNING of zeros, signed with --key)")):
        i = sub.add_parser(name, help=text, description=text)
        _port_args(i, reset=False, key=False)
        i.add_argument("--key", required=True, metavar="FILE",
                       help="the key file (64 hex digits, or a passphrase as MAVProxy's `signing setup`)")
        if name == "install":
            i.add_argument("--old-key", metavar="FILE", default=None,
                           help="the key the robot holds now (a new key must be signed with it)")
        i.add_argument("--timeout", type=_positive, default=3.0, metavar="S",
                       help="seconds to wait for the proof before resending (default %(default)s)")
        i.add_argument("--retries", type=_nonneg_int, default=2, metavar="N", help="resends (default %(default)s)")
        i.add_argument("--heartbeat-timeout", type=_positive, default=None, metavar="S",
                       help="seconds to wait for the robot's first HEARTBEAT (default 3)")


# name -> (handler, argparse factory, help)
COMMANDS = {
    "upload": (do_upload, _upload_parser, "write a mission file to the robot"),
    "download": (do_download, _download_parser, "read the robot's mission into a file"),
    "clear": (do_clear, _transfer_args, "erase the robot's mission"),
    "arm": (do_arm, _command_parser, "arm the robot (MAV_CMD_COMPONENT_ARM_DISARM 1)"),
    "disarm": (do_disarm, _command_parser, "disarm the robot: thrusters off (MAV_CMD_COMPONENT_ARM_DISARM 0)"),
    "start": (do_start, _command_parser, "start the stored mission (MAV_CMD_MISSION_START)"),
    "stop": (do_stop, _stop_parser, "hold position and depth (MAV_CMD_DO_PAUSE_CONTINUE 0)"),
    "monitor": (do_monitor, _monitor_parser, "live telemetry view; sends nothing to the robot"),
    "camera": (do_camera, _camera_parser, "the OpenMV camera's scripts (deploy)"),
    "key": (do_key, _key_parser, "MAVLink 2 signing keys: new, install, remove"),
}


def build_parser(session: Session) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description="SUR IV host tools: plan, upload and read back missions; command and watch the robot.")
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
        text = str(e)
        hint = session.link.signing_hint() if isinstance(e, LinkTimeout) and session.link is not None else ""
        if hint and hint not in text:
            text += f" ({hint})"
        print(f"{PROG}: {text}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    finally:
        session.close()


if __name__ == "__main__":
    sys.exit(main())
