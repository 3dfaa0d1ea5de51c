"""Watchdog under random hangs, long version (issue 10): hangs at 1500 random instructions
of the main loop's callees on the AVR image (hil.watchdog), a ground station's traffic
running; the worst hang-to-reset time, the reset cause after, and the hangs never reset.

    python -m bench.watchdog [--out DIR] [--n 1500]
"""

from __future__ import annotations

import argparse
import json
import random
import time
from collections import Counter
from pathlib import Path

from hil import watchdog
from hil.backends.avr import AvrSim

REPO = Path(__file__).resolve().parent.parent
ELF = REPO / "build" / "avr" / "sur.elf"


def run(out: Path, n: int = 1500) -> dict:
    sites = random.Random(71).sample(watchdog.loop_sites(ELF), n)
    t0 = time.monotonic()
    with AvrSim(ELF) as sim:
        sim.run_seconds(1.1)
        results = [watchdog.hang_trial(sim, s) for s in sites]
    hit = [r for r in results if r.reached]
    reset = [r for r in hit if r.hang_to_reset_s is not None]
    never = [r for r in hit if r.hang_to_reset_s is None]
    res = {"sites": n, "reached": len(hit), "functions_reached": len({r.site.function for r in hit}),
           "reset": len(reset), "never_reset": len(never),
           "never_reset_after_cli": sum(r.site.irq_off for r in never),
           "never_reset_sites": [f"0x{r.site.address:x} {r.site.function}" for r in never],
           "worst_hang_to_reset_s": max((r.hang_to_reset_s for r in reset), default=None),
           "best_hang_to_reset_s": min((r.hang_to_reset_s for r in reset), default=None),
           "reset_causes": dict(Counter(r.reset_cause for r in reset)),
           "wall_s": time.monotonic() - t0}
    out.mkdir(parents=True, exist_ok=True)
    (out / "watchdog.json").write_text(json.dumps(res, indent=2))
    return res


def summary(r: dict) -> str:
    w = r["worst_hang_to_reset_s"]
    return (f"{r['sites']} random hang sites, {r['reached']} reached ({r['functions_reached']} functions): "
            f"{r['reset']} reset, worst hang-to-reset {w * 1e3:.1f} ms, causes {r['reset_causes']}; "
            f"never reset: {r['never_reset']} ({r['never_reset_after_cli']} with interrupts off) "
            f"({r['wall_s']:.0f} s wall)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "build" / "bench")
    ap.add_argument("--n", type=int, default=1500)
    a = ap.parse_args(argv)
    r = run(a.out, a.n)
    print(summary(r))
    return 0 if r["never_reset"] == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
