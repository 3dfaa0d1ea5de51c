"""The AVR image under abuse, long version (issue 10): 1 MiB of random bytes into each of
its three UARTs at their full line rates at once, then the checks of tests/test_avr_abuse.py
(mission kept, HEARTBEAT, every parameter, 10 items up and down), the stack high-water and
the CPU load under the flood.

    python -m bench.abuse [--out DIR] [--mib 1]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from hil import abuse
from hil.backends.avr import AvrSim
from hil.simgcs import SimGcs, expect_items, mavlink, pool_points

REPO = Path(__file__).resolve().parent.parent
ELF = REPO / "build" / "avr" / "sur.elf"


def run(out: Path, mib: float = 1.0) -> dict:
    n = int(mib * (1 << 20))
    with AvrSim(ELF) as sim:
        gcs = SimGcs(sim)
        gcs.run(0.3)
        mission = pool_points(10, seed=50)
        assert gcs.upload(mission) == mavlink.MAV_MISSION_ACCEPTED
        gcs.run(0.1)
        before = sim.eeprom_read()
        idle_used = sim.stack_high_water(abuse.STACK_PAINT)
        t0 = time.monotonic()
        r = abuse.flood(sim, {0: n, 1: n, 2: n}, seed=51)
        wall = time.monotonic() - t0
        res = {"bytes_per_uart": n, "sim_s": r.sim_s, "wall_s": wall,
               "heartbeats": len(r.heartbeats_t),
               "max_heartbeat_gap_s": max(b - a for a, b in zip(r.heartbeats_t, r.heartbeats_t[1:])),
               "max_cpu_load_permille": r.max_cpu_load_permille,
               "rx_errors_reported": max((st.rx_errors for st in r.statuses), default=0),
               "eeprom_unchanged": sim.eeprom_read() == before,
               "mission_kept": gcs.download() == expect_items(mission),
               "stack_used_idle_bytes": idle_used,
               "stack_used_bytes": sim.stack_high_water(abuse.STACK_PAINT),
               "stack_free_bytes": abuse.stack_free(sim)}
        s = abuse.serves(sim)
        res.update(heartbeat=s["heartbeat"], params=len(s["params"]),
                   upload_accepted=s["upload_ack"] == mavlink.MAV_MISSION_ACCEPTED, download_ok=s["download_ok"])
    out.mkdir(parents=True, exist_ok=True)
    (out / "abuse.json").write_text(json.dumps(res, indent=2))
    return res


def summary(r: dict) -> str:
    return (f"{r['bytes_per_uart'] >> 10} KiB random into each of USART0/1/2: {r['sim_s']:.0f} s simulated "
            f"({r['wall_s']:.0f} s wall), {r['heartbeats']} heartbeats (max gap {r['max_heartbeat_gap_s']:.2f} s), "
            f"CPU load max {r['max_cpu_load_permille'] / 10:.1f} %, rx_errors {r['rx_errors_reported']}\n"
            f"   mission kept {r['mission_kept']} (EEPROM unchanged {r['eeprom_unchanged']}); after: heartbeat "
            f"{r['heartbeat']}, {r['params']}/{abuse.PARAM_COUNT} parameters, upload {r['upload_accepted']}, "
            f"download {r['download_ok']}\n"
            f"   stack used {r['stack_used_bytes']} B (idle {r['stack_used_idle_bytes']} B), "
            f"{r['stack_free_bytes']} B never touched")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "build" / "bench")
    ap.add_argument("--mib", type=float, default=1.0)
    a = ap.parse_args(argv)
    print(summary(run(a.out, a.mib)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
