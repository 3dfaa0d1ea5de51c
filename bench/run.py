"""`make bench`: every benchmark, its figures printed and written under --out.

    python -m bench.run --out build/bench [--quick]

- firmware: bench.firmware (issue 2: upload time against its floor, sizes, stack, step cycles)
- planners: `sur bench planners` (issue 3: tour length and time against the LKH optimum)
- camera: bench.camera (issue 8: errors and detection vs range, per-frame cost, render speed)
- swim: bench.swim (issue 7: the 12-target tour on both backends: step cycles, sizes, stack,
  simulation speed, path, time and errors against the plan and the paper)
- sim speed: bench.sim_speed (`sur-sim run` on the native backend, real-time factor: the
  12-target tour, and a short obstacle encounter with camera "model", with and without plots)
- holding up (issue 10): bench.abuse (1 MiB random per UART), bench.link_faults (100 trials
  per fault setting), bench.power_loss (500 resets in uploads and in clears), bench.watchdog
  (1500 random hang sites), bench.signing (MAVLink 2 signing: flash, RAM, cycles per
  verified packet and per signed frame on the AVR image)
- avoidance: bench.avoidance (issue 9: the encounter campaigns on every geometry, pooled, and
  the paper's scenarios with the camera rendered, beside the paper's figures)
- campaign: bench.campaign (issue 9: `sur-sim campaign` trials per second per worker with 1 and
  2 workers on a subset of the encounter campaigns, and the full grid's cost at that rate)
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

from bench import abuse, avoidance, camera, campaign, firmware, link_faults, power_loss, signing, sim_speed, swim, watchdog

REPO = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "build" / "bench")
    ap.add_argument("--quick", action="store_true", help="smaller planner runs (a smoke test)")
    a = ap.parse_args(argv)
    print("== firmware", flush=True)
    print(firmware.summary(firmware.run(a.out)), flush=True)
    print(f"   (written to {a.out / 'firmware.json'})\n", flush=True)
    print("== swim", flush=True)
    print(swim.summary(swim.run(a.out / "swim")), flush=True)
    print(f"   (written to {a.out / 'swim' / 'swim.json'})\n", flush=True)
    print("== sim speed", flush=True)
    print(sim_speed.summary(sim_speed.run(a.out / "sim_speed", repeat=1 if a.quick else 3)), flush=True)
    print(f"   (written to {a.out / 'sim_speed' / 'sim_speed.json'})\n", flush=True)
    print("== camera", flush=True)
    print(camera.summary(camera.run(a.out / "camera", quick=a.quick)), flush=True)
    print(f"   (written to {a.out / 'camera'}: camera.json, camera_errors.png)\n", flush=True)
    for name, mod in (("abuse", abuse), ("link faults", link_faults), ("power loss", power_loss),
                      ("watchdog", watchdog), ("signing", signing)):
        print(f"== {name}", flush=True)
        res = mod.run(a.out)
        print(mod.summary(res), flush=True)
        print(f"   (written to {a.out})\n", flush=True)
    print("== campaign", flush=True)
    cres = campaign.run(a.out / "campaign", trials=2 if a.quick else 4)
    print(campaign.summary(cres), flush=True)
    print(f"   (written to {a.out / 'campaign' / 'campaign.json'})\n", flush=True)
    print("== avoidance", flush=True)
    avoidance.main(["--out", str(a.out / "avoidance"), "--trials", "3" if a.quick else "12"])
    print(f"   (written to {a.out / 'avoidance' / 'avoidance.md'})\n", flush=True)
    print("== planners", flush=True)
    cmd = [sys.executable, "-m", "sur", "bench", "planners", "--out", str(a.out / "planners")]
    if a.quick:
        cmd.append("--quick")
    return subprocess.run(cmd).returncode


if __name__ == "__main__":
    sys.exit(main())
