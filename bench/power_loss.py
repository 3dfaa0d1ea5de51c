"""Power loss, long version (issue 10): resets at random instants of uploads and of clears
of the mission on the AVR image (hil.power), 500 of each by default; counts the outcomes
(old mission, new mission, mixed: must be 0).

    python -m bench.power_loss [--out DIR] [--n 500]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from hil import power
from hil.backends.avr import AvrSim

REPO = Path(__file__).resolve().parent.parent
ELF = REPO / "build" / "avr" / "sur.elf"


def run(out: Path, n: int = 500) -> dict:
    res = {}
    for k, op in enumerate(("upload", "clear")):
        t0 = time.monotonic()
        with AvrSim(ELF) as sim:
            c = power.campaign(sim, op, n, seed=900 + k)
        res[op] = {"resets": n, "old": c["old"], "new": c["new"], "mixed": c["mixed"],
                   "wall_s": time.monotonic() - t0}
    out.mkdir(parents=True, exist_ok=True)
    (out / "power_loss.json").write_text(json.dumps(res, indent=2))
    return res


def summary(res: dict) -> str:
    return "\n".join(f"{r['resets']} resets at random instants of a {op} (AVR image): old {r['old']}, "
                     f"new {r['new']}, mixed {r['mixed']} ({r['wall_s']:.0f} s wall)" for op, r in res.items())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "build" / "bench")
    ap.add_argument("--n", type=int, default=500)
    a = ap.parse_args(argv)
    res = run(a.out, a.n)
    print(summary(res))
    return 0 if all(r["mixed"] == 0 for r in res.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
