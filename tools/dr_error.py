"""The robot's own position estimate against the truth over a `sur-sim run`: the horizontal
error of every LOCAL_POSITION_NED in host.tlog against truth.csv at its time.

    .venv/bin/python tools/dr_error.py build/run            # worst and mean, per minute too
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from hil.sim.hostlink import read_tlog


def errors(run: Path) -> np.ndarray:
    """(t_s, horizontal error m) rows."""
    truth = np.genfromtxt(run / "truth.csv", delimiter=",", names=True)
    out = []
    for _, m in read_tlog(run / "host.tlog"):
        if m.get_type() == "LOCAL_POSITION_NED":
            t = m.time_boot_ms / 1000.0
            j = min(int(np.searchsorted(truth["t_s"], t)), len(truth) - 1)
            out.append((t, float(np.hypot(m.x - truth["x_m"][j], m.y - truth["y_m"][j]))))
    return np.array(out).reshape(-1, 2)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path, help="a sur-sim run's output folder")
    a = ap.parse_args(argv)
    for f in ("truth.csv", "host.tlog"):
        if not (a.run / f).is_file():
            print(f"dr_error: {a.run / f}: no such file", file=sys.stderr)
            return 2
    e = errors(a.run)
    if not len(e):
        print(f"dr_error: {a.run}: no LOCAL_POSITION_NED in host.tlog", file=sys.stderr)
        return 1
    print(f"{a.run}: horizontal estimate error worst {e[:, 1].max():.3f} m, mean {e[:, 1].mean():.3f} m "
          f"over {e[-1, 0]:.0f} s")
    for t0 in range(0, int(e[-1, 0]) + 1, 60):
        s = e[(e[:, 0] >= t0) & (e[:, 0] < t0 + 60)]
        if len(s):
            print(f"  {t0:4d}-{t0 + 60:<4d} s: worst {s[:, 1].max():.3f} m, mean {s[:, 1].mean():.3f} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
