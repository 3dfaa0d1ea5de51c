"""Hangs injected at random instructions of the main loop's callees on the AVR image, and
how long the watchdog takes to reset it (hang to reset, in simulated time).

    sites = loop_sites(elf)                 # instruction addresses of app_poll, app_tick and callees
    r = hang_trial(sim, site)               # reached?, hang-to-reset upper bound, reset cause after

A site is an instruction boundary from `avr-objdump -d`; the patch (AvrSim.inject_hang_at)
makes the code loop there forever once it gets there. Sites on paths the idle robot never
takes (error branches) are not reached: they are counted apart, not as resets.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from hil.simgcs import SimGcs, item_int, mavlink, pool_points

ROOTS = ("app_poll", "app_tick")
_FUNC = re.compile(r"^([0-9a-f]+) <([^>]+)>:$")
_INSN = re.compile(r"^\s+([0-9a-f]+):\t((?:[0-9a-f]{2} )+)\s*\t(\S+)\s*(.*)$")
_CALL = re.compile(r"<([A-Za-z_][\w.]*)(\+0x[0-9a-f]+)?>")
# Library code and helpers whose hang is no different from a hang in their caller but whose
# sites would dominate the sample (the soft-float library is most of the image).
_SKIP = re.compile(r"^(__|_?f?mul|_?div|memcpy|memset|memcmp|strn?cmp|strncpy|strlen)")


@dataclass(frozen=True)
class Site:
    address: int
    function: str
    original: bytes   # the instruction's first word, to restore
    irq_off: bool = False  # after a `cli`, up to the next `sei` / `out 0x3f` (SREG) in the listing
    #                        (a function called inside an ATOMIC_BLOCK runs with interrupts off too)


@dataclass
class HangResult:
    site: Site
    reached: bool
    hang_to_reset_s: float | None  # upper bound: from the last poll before the hang began;
    #                                None when no reset came within 1 s
    reset_cause: int | None        # SUR_STATUS.reset_cause after the reboot


def disassemble(elf) -> dict[str, list[tuple[int, bytes, str, str]]]:
    """function -> [(address, bytes, mnemonic, operands)] from avr-objdump -d."""
    tool = shutil.which("avr-objdump")
    if tool is None:
        raise RuntimeError("avr-objdump not found (install binutils-avr)")
    text = subprocess.run([tool, "-d", str(elf)], capture_output=True, text=True, check=True).stdout
    funcs: dict[str, list] = {}
    cur = None
    for line in text.splitlines():
        m = _FUNC.match(line)
        if m:
            cur = m[2]
            funcs[cur] = []
            continue
        m = _INSN.match(line)
        if m and cur is not None:
            funcs[cur].append((int(m[1], 16), bytes.fromhex(m[2].replace(" ", "")), m[3], m[4]))
    return funcs


def loop_functions(funcs, roots=ROOTS, depth: int = 3) -> list[str]:
    """The roots and what they call (call/rcall/jmp targets), depth levels down."""
    seen, frontier = set(), list(roots)
    for _ in range(depth + 1):
        nxt = []
        for f in frontier:
            if f in seen or f not in funcs or _SKIP.match(f):
                continue
            seen.add(f)
            for _, _, mnem, ops in funcs[f]:
                if mnem in ("call", "rcall", "jmp", "rjmp"):
                    m = _CALL.search(ops)
                    if m and not m[2]:
                        nxt.append(m[1])
        frontier = nxt
    return sorted(seen)


def loop_sites(elf, roots=ROOTS, depth: int = 3) -> list[Site]:
    funcs = disassemble(elf)
    out = []
    for f in loop_functions(funcs, roots, depth):
        off = False
        for a, raw, mnem, ops in funcs[f]:
            out.append(Site(a, f, raw[:2], off))  # a hang at the sei / SREG restore: still off
            if mnem == "cli":
                off = True
            elif mnem == "sei" or (mnem == "out" and ops.startswith("0x3f")):
                off = False
    return out


def traffic() -> bytes:
    """What a ground station sends in a busy second, back to back: the parameter list, a
    parameter set, a 3-item upload, a download, a command: so the hang can land in the
    handlers and the EEPROM code, not only in the idle loop."""
    tx = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    msgs = [mavlink.MAVLink_param_request_list_message(1, 1),
            mavlink.MAVLink_param_set_message(1, 1, b"CRUISE_SPD", 0.15, 9),
            mavlink.MAVLink_mission_count_message(1, 1, 3, 0)]
    msgs += [item_int(k, p) for k, p in enumerate(pool_points(3, seed=90))]
    msgs += [mavlink.MAVLink_mission_request_list_message(1, 1, 0),
             mavlink.MAVLink_mission_request_int_message(1, 1, 1, 0),
             mavlink.MAVLink_mission_set_current_message(1, 1, 1),
             mavlink.MAVLink_command_long_message(1, 1, 400, 0, 0, 0, 0, 0, 0, 0, 0)]
    return b"".join(m.pack(tx) for m in msgs)


def _cause(gcs: SimGcs) -> int | None:
    gcs.drain()
    st = gcs.recv("SUR_STATUS", timeout_s=1.5)
    return None if st is None else st.reset_cause


def hang_trial(sim, site: Site, reach_s: float = 0.3, poll_s: float = 0.0002,
               busy: bytes | None = None) -> HangResult:
    """Patches site, feeds busy (default: traffic()) into USART0, runs until the PC sits at
    site (the hang began since the last poll) or reach_s passes; then until the watchdog
    resets (at most 1 s); restores the flash, lets the robot boot and reads the reset cause
    from its SUR_STATUS."""
    gcs = SimGcs(sim)
    sim.inject_hang_at(site.address)
    sim.feed(0, traffic() if busy is None else busy)
    n = sim.resets
    t_last_free = sim.time_s
    reached = False
    t_end = sim.time_s + reach_s
    while sim.time_s < t_end:
        if sim.pc == site.address:
            reached = True
            break
        t_last_free = sim.time_s
        sim.run_seconds(poll_s)
        if sim.resets > n:  # hung and reset between two polls (cannot be: 128 ms >> poll)
            reached = True
            break
    if not reached:
        sim.restore_flash(site.address, site.original)
        sim.run_until(lambda: sim.rx_pending(0) == 0, timeout_s=1.0)
        gcs.run(0.3)  # the traffic's answers and the commit are over
        return HangResult(site, False, None, None)
    try:
        sim.run_until(lambda: sim.resets > n, timeout_s=1.0, step_s=poll_s)
    except TimeoutError:
        # Never reset: restore and press the reset button, so a campaign goes on.
        sim.restore_flash(site.address, site.original)
        sim.reset()
        gcs.run(0.3)
        return HangResult(site, True, None, None)
    hang_to_reset = sim.time_s - t_last_free
    sim.restore_flash(site.address, site.original)
    return HangResult(site, True, hang_to_reset, _cause(gcs))
