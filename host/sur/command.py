"""The MAVLink command protocol, ground-station side (https://mavlink.io/en/services/command.html).

    result = command(link, "MAV_CMD_COMPONENT_ARM_DISARM", 1)     COMMAND_LONG -> COMMAND_ACK
    arm(link), disarm(link), start(link), hold(link)             the robot's four commands

:func:`command` sends one COMMAND_LONG and waits ``timeout_s`` for the COMMAND_ACK that
answers it (same command id, addressed to us); on silence it sends it again with
``confirmation`` counted up, ``retries`` times, then raises :class:`~sur.errors.LinkTimeout`.
A MAV_RESULT_IN_PROGRESS ack (a long-running command) extends the wait for the final ack to
``(retries + 1) * timeout_s`` from then, without resending. Every STATUSTEXT the robot
sends from the first send until ``text_linger_s`` after the final ack is kept in the result:
the firmware names the cause of a refusal that way. :func:`command` returns the
:class:`CommandResult` whatever the result; :func:`check` raises
:class:`~sur.errors.CommandRejected` unless it is MAV_RESULT_ACCEPTED.

A resend after a lost ACK can be answered differently from the first (a second hold when the
first already took effect is DENIED by the firmware, the robot being in hold already).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from .errors import CommandRejected, LinkTimeout, UsageError

TIMEOUT_S = 1.0  # per try; the firmware answers within one 50 Hz tick
RETRIES = 3
HEARTBEAT_TIMEOUT_S = 3.0
TEXT_LINGER_S = 0.25  # how long STATUSTEXTs that follow the ack are still collected


@dataclass
class CommandResult:
    command: int
    command_name: str
    result: int
    result_name: str
    texts: list[str] = field(default_factory=list)  # STATUSTEXTs the robot sent meanwhile

    @property
    def accepted(self) -> bool:
        return self.result_name == "MAV_RESULT_ACCEPTED"


def enum_name(mav, enum: str, value: int) -> str:
    entry = mav.enums[enum].get(value)
    return entry.name if entry is not None and not entry.name.endswith("ENUM_END") else f"{enum} {value}"


def _command_id(mav, cmd) -> int:
    if isinstance(cmd, int):
        return cmd
    value = getattr(mav, cmd, None)
    if not isinstance(value, int):
        raise UsageError(f"unknown MAVLink command {cmd!r}")
    return value


def command(link, cmd, *params: float, timeout_s: float = TIMEOUT_S, retries: int = RETRIES,
            heartbeat_timeout_s: float = HEARTBEAT_TIMEOUT_S,
            text_linger_s: float = TEXT_LINGER_S) -> CommandResult:
    """Send COMMAND_LONG ``cmd`` (a MAV_CMD_* name or id) with up to seven ``params`` to the
    robot and return its answer (see the module docstring)."""
    mav = link.dialect
    cid = _command_id(mav, cmd)
    if len(params) > 7:
        raise UsageError(f"COMMAND_LONG takes 7 parameters, got {len(params)}")
    p = [float(v) for v in params] + [0.0] * (7 - len(params))
    if link.target_system is None:
        link.wait_heartbeat(heartbeat_timeout_s)
    ts, tc = link.target_system, link.target_component
    name = enum_name(mav, "MAV_CMD", cid)
    texts: list[str] = []

    def wanted(m):
        return m.get_type() == "STATUSTEXT" or m.command == cid

    ack = None
    for confirmation in range(retries + 1):
        link.send(mav.MAVLink_command_long_message(ts, tc, cid, min(confirmation, 255), *p))
        deadline = time.monotonic() + timeout_s
        while ack is None:
            left = deadline - time.monotonic()
            if left <= 0:
                break
            m = link.recv(("COMMAND_ACK", "STATUSTEXT"), left, pred=wanted)
            if m is None:
                break
            if m.get_type() == "STATUSTEXT":
                texts.append(_text(m))
            elif m.result == mav.MAV_RESULT_IN_PROGRESS:
                deadline = time.monotonic() + timeout_s * (retries + 1)
            else:
                ack = m
        if ack is not None:
            break
    if ack is None:
        raise LinkTimeout(f"{link.name}: timeout: no COMMAND_ACK for {name} from the robot after "
                          f"{retries + 1} tries of {timeout_s:g} s each")
    end = time.monotonic() + text_linger_s
    while (left := end - time.monotonic()) > 0:
        m = link.recv("STATUSTEXT", left)
        if m is None:
            break
        texts.append(_text(m))
    return CommandResult(cid, name, ack.result, enum_name(mav, "MAV_RESULT", ack.result), texts)


def _text(m) -> str:
    t = m.text
    if isinstance(t, bytes):
        t = t.decode("utf-8", "replace")
    return t.rstrip("\x00").strip()


def check(result: CommandResult) -> CommandResult:
    """``result`` when accepted; otherwise raises CommandRejected naming the result and what
    the robot said."""
    if not result.accepted:
        said = "".join(f"; robot says: {t}" for t in result.texts)
        raise CommandRejected(f"robot refused {result.command_name}: {result.result_name}{said}",
                              result=result)
    return result


def arm(link, **kw) -> CommandResult:
    return command(link, "MAV_CMD_COMPONENT_ARM_DISARM", 1, **kw)


def disarm(link, **kw) -> CommandResult:
    return command(link, "MAV_CMD_COMPONENT_ARM_DISARM", 0, **kw)


def start(link, **kw) -> CommandResult:
    """Start the stored mission (the robot must be armed and have one)."""
    return command(link, "MAV_CMD_MISSION_START", 0, 0, **kw)


def hold(link, **kw) -> CommandResult:
    """Pause the mission: hold position and depth (MAV_CMD_DO_PAUSE_CONTINUE, param1 0)."""
    return command(link, "MAV_CMD_DO_PAUSE_CONTINUE", 0, **kw)
