"""Cost of MAVLink 2 signing on the AVR image (issue 10, item 6): flash and RAM of the
signing code and state, and CPU cycles per verified packet and per signed outgoing frame,
measured cycle-true in simavr.

    python -m bench.signing [--out DIR]

Cycles: the firmware marks every core step (GPIOR0 1..2) and every app_poll (3..4); the
busy cycles of a run are the sum of those spans. Three runs of the same 4 s, same inputs
(simavr is deterministic), a PARAM_REQUEST_READ by name every 50 ms (80 requests, each
answered by a PARAM_VALUE; two SHA-256 blocks to verify, as any message that changes state): (A) key set, requests signed: verified, answers signed; (B) key set, requests
unsigned: answers signed; (C) no key, unsigned. (A - B) / 80 is one verification (with the 13
more bytes to parse), (B - C) minus the telemetry's share over the frames sent is one
signed frame. Flash: the sizes of the symbols whose source is sign.c or sha256.c, plus
mavlink_sign_packet (the generated helper); RAM: sizeof(sign_t) (compiled probe).
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import tempfile
from pathlib import Path

from hil.backends.avr import AvrSim, marker_spans
from hil.simgcs import SimGcs, mavlink, signing_now

REPO = Path(__file__).resolve().parent.parent
ELF = REPO / "build" / "avr" / "sur.elf"
FW = REPO / "firmware" / "atmega2560"
GEN = REPO / "build" / "gen" / "c"
KEY = bytes(range(7, 39))
REQUESTS = 80
NAMES = [b"WP_RADIUS", b"CRUISE_SPD", b"YAW_PID_EN", b"FS_HOST_MS", b"TEL_ATT_HZ", b"MIS_RETRIES"]
PERIOD_S = 0.05


def _busy(sim: AvrSim) -> int:
    mk = sim.markers()
    return sum(d for _, d in marker_spans(mk, 1, 2)) + sum(d for _, d in marker_spans(mk, 3, 4))


def _run(key: bool, signed: bool) -> dict:
    with AvrSim(ELF) as sim:
        gcs = SimGcs(sim)
        plain = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        if key:
            ts = signing_now()
            gcs.send_raw(mavlink.MAVLink_setup_signing_message(1, 1, KEY, ts).pack(plain))
            gcs.sign(KEY, timestamp=ts + 1)
            assert gcs.recv("SUR_SIGNING", 3.0, pred=lambda m: m.state == 1) is not None
        else:
            gcs.run(1.5)
        gcs.run(1.0 - sim.time_s % 1.0 + 0.01)  # the same phase of the 1 Hz streams in every run
        gcs.drain()
        sim.markers()
        frames_before = gcs.bytes_down
        answers = 0
        for i in range(REQUESTS):
            # by name: 13..20 payload bytes, so the signed data (51 + payload) takes two SHA-256
            # blocks, as every message that changes state does (PARAM_SET 23, COMMAND_LONG 33)
            msg = mavlink.MAVLink_param_request_read_message(1, 1, NAMES[i % len(NAMES)], -1)
            gcs.send_raw(msg.pack(gcs.tx if signed else plain))
            gcs.run(PERIOD_S)
        gcs.run(0.05)
        busy = _busy(sim)
        kinds = [m.get_type() for m in gcs.inbox]
        answers = kinds.count("PARAM_VALUE")
        frames = len(kinds)
        stack = [m.stack_free for m in gcs.inbox if m.get_type() == "SUR_STATUS"]
        return {"busy_cycles": busy, "answers": answers, "frames_in": frames, "stack_free_min": min(stack),
                "bytes_down": gcs.bytes_down - frames_before, "seconds": REQUESTS * PERIOD_S + 0.05}


def _symbol_sizes() -> dict:
    out = subprocess.run(["avr-nm", "-S", "-l", "--size-sort", str(ELF)], capture_output=True, text=True,
                         check=True).stdout
    sizes = {"sign.c": 0, "sha256.c": 0, "mavlink_sign_packet": 0}
    for line in out.splitlines():
        f = line.split()
        if len(f) < 4:
            continue
        size = int(f[1], 16)
        where = f[4] if len(f) > 4 else ""
        if f[3] == "mavlink_sign_packet":
            sizes["mavlink_sign_packet"] += size
        elif f[2].lower() in "tr" and re.search(r"/core/sign\.c:", where):
            sizes["sign.c"] += size
        elif f[2].lower() in "tr" and re.search(r"/core/sha256\.c:", where):
            sizes["sha256.c"] += size
    return sizes


def _sizeof_sign_t() -> int:
    with tempfile.TemporaryDirectory() as d:
        src = Path(d) / "probe.c"
        src.write_text('#include "sign.h"\nconst char sign_t_size[sizeof(sign_t)] = {0};\n')
        obj = Path(d) / "probe.o"
        subprocess.run(["avr-gcc", "-mmcu=atmega2560", "-std=gnu99", "-Os", "-fshort-enums", f"-I{FW}",
                        f"-I{FW / 'core'}", "-isystem", str(GEN), "-isystem", str(GEN / "sur"), "-c", str(src),
                        "-o", str(obj)], check=True)
        out = subprocess.run(["avr-nm", "-S", str(obj)], capture_output=True, text=True, check=True).stdout
        return int(next(l.split()[1] for l in out.splitlines() if l.endswith("sign_t_size")), 16)


def _image_sizes() -> dict:
    out = subprocess.run(["avr-size", "-A", str(ELF)], capture_output=True, text=True, check=True).stdout
    sec = {f[0]: int(f[1]) for f in (l.split() for l in out.splitlines()) if len(f) >= 2 and f[1].isdigit()}
    return {"flash": sec.get(".text", 0) + sec.get(".data", 0),
            "ram": sec.get(".data", 0) + sec.get(".bss", 0) + sec.get(".noinit", 0)}


def run(out: Path) -> dict:
    a, b, c = _run(True, True), _run(True, False), _run(False, False)
    verify = (a["busy_cycles"] - b["busy_cycles"]) / REQUESTS
    # frames the robot sent in each run (B and C send the same frames, B signs them all)
    per_frame = (b["busy_cycles"] - c["busy_cycles"]) / max(1, b["frames_in"])
    sizes = _symbol_sizes()
    img = _image_sizes()
    res = {
        "image_flash_bytes": img["flash"], "image_ram_bytes": img["ram"],
        "flash_sign_c": sizes["sign.c"], "flash_sha256_c": sizes["sha256.c"],
        "flash_sign_packet": sizes["mavlink_sign_packet"],
        "flash_signing_total": sum(sizes.values()),
        "ram_sign_t": _sizeof_sign_t(),
        "stack_free_min_signed": a["stack_free_min"], "stack_free_min_no_key": c["stack_free_min"],
        "cycles_per_verified_packet": round(verify), "cycles_per_signed_frame": round(per_frame),
        "frames_per_s": round(b["frames_in"] / b["seconds"], 1),
        "cpu_signing_outgoing_percent": round(100 * (b["busy_cycles"] - c["busy_cycles"]) / (16e6 * b["seconds"]), 1),
        "runs": {"A_key_signed": a, "B_key_unsigned": b, "C_no_key": c},
    }
    assert a["answers"] == b["answers"] == c["answers"] == REQUESTS, res
    out.mkdir(parents=True, exist_ok=True)
    (out / "signing.json").write_text(json.dumps(res, indent=2))
    return res


def summary(r: dict) -> str:
    return (f"image {r['image_flash_bytes']} B flash, {r['image_ram_bytes']} B RAM; signing code "
            f"{r['flash_signing_total']} B (sign.c {r['flash_sign_c']}, sha256.c {r['flash_sha256_c']}, "
            f"mavlink_sign_packet {r['flash_sign_packet']}), sign_t {r['ram_sign_t']} B RAM; "
            f"{r['cycles_per_verified_packet']} cycles per verified packet "
            f"({r['cycles_per_verified_packet'] / 16e3:.1f} ms), {r['cycles_per_signed_frame']} per signed frame; "
            f"signing every outgoing frame ({r['frames_per_s']}/s) costs {r['cpu_signing_outgoing_percent']} % CPU; "
            f"stack never touched: {r['stack_free_min_signed']} B signed, {r['stack_free_min_no_key']} B without key")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "build" / "bench")
    a = ap.parse_args(argv)
    print(summary(run(a.out)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
