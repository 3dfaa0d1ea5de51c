"""The camera's reports against the truth over a `sur-sim run` (rendered or model camera): each
SUR_OBSTACLE of camera.tlog, turned into W with the robot's true pose at its frame's time,
matched to the nearest true obstacle (obstacles.csv) within 0.3 m, and its position and
velocity error, by the age of its track (its count of reports so far).

    .venv/bin/python tools/camera_errors.py build/run
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from hil.sim.hostlink import read_tlog

AGES = ((1, 5), (5, 10), (10, 20), (20, 40), (40, 100000))


def rows(run: Path) -> np.ndarray:
    """(track age, position error m, velocity error m/s, sigma_pos, sigma_vel) per matched report."""
    truth = np.genfromtxt(run / "truth.csv", delimiter=",", names=True)
    obst = np.genfromtxt(run / "obstacles.csv", delimiter=",", names=True, dtype=None, encoding="utf-8")
    paths = {}
    for oid in sorted(set(obst["id"].tolist())):
        o = obst[obst["id"] == oid]
        paths[oid] = (o["t_s"], o["x_m"], o["y_m"])
    age: dict[int, int] = {}
    out = []
    for _, m in read_tlog(run / "camera.tlog"):
        if m.get_type() != "SUR_OBSTACLE" or m.flags & 2:  # 2: LOST
            continue
        t = m.time_boot_ms / 1000.0
        i = min(int(np.searchsorted(truth["t_s"], t)), len(truth) - 1)
        c, s = math.cos(truth["yaw_rad"][i]), math.sin(truth["yaw_rad"][i])
        px, py = truth["x_m"][i] + c * m.x - s * m.y, truth["y_m"][i] + s * m.x + c * m.y
        vx, vy = c * m.vx - s * m.vy, s * m.vx + c * m.vy
        best = None
        for ts, xs, ys in paths.values():
            j = min(int(np.searchsorted(ts, t)), len(ts) - 1)
            d = math.hypot(xs[j] - px, ys[j] - py)
            if best is None or d < best[0]:
                j0, j1 = max(j - 5, 0), min(j + 5, len(ts) - 1)
                span = ts[j1] - ts[j0]
                tv = ((xs[j1] - xs[j0]) / span, (ys[j1] - ys[j0]) / span) if span > 0 else (0.0, 0.0)
                best = (d, tv)
        age[m.id] = age.get(m.id, 0) + 1
        if best is None or best[0] > 0.3:
            continue
        out.append((age[m.id], best[0], math.hypot(vx - best[1][0], vy - best[1][1]), m.sigma_pos, m.sigma_vel))
    return np.array(out).reshape(-1, 5)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", type=Path, help="a sur-sim run's folder (truth.csv, obstacles.csv, camera.tlog)")
    a = ap.parse_args(argv)
    for f in ("truth.csv", "obstacles.csv", "camera.tlog"):
        if not (a.run / f).is_file():
            print(f"camera_errors: {a.run / f} is missing", file=sys.stderr)
            return 2
    r = rows(a.run)
    if not len(r):
        print("camera_errors: no report matched a true obstacle", file=sys.stderr)
        return 1
    print(f"{len(r)} reports matched; position error median {np.median(r[:, 1]):.3f} m, 90 % "
          f"{np.percentile(r[:, 1], 90):.3f} m; velocity error rms {np.sqrt(np.mean(r[:, 2] ** 2)):.3f} m/s, "
          f"median {np.median(r[:, 2]):.3f}; error / sigma_vel median {np.median(r[:, 2] / r[:, 4]):.2f}")
    print("track age (reports)   n   vel err rms  median   sigma_vel median")
    for lo, hi in AGES:
        s = (r[:, 0] >= lo) & (r[:, 0] < hi)
        if s.any():
            print(f"{lo:5d}-{min(hi, 9999):<5d}    {int(s.sum()):6d}   {np.sqrt(np.mean(r[s, 2] ** 2)):8.3f}  "
                  f"{np.median(r[s, 2]):6.3f}   {np.median(r[s, 4]):8.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
