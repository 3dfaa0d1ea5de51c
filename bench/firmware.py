"""Firmware figures of issue 2, measured on the real AVR image in simavr (cycle-true):

- upload time of 100 items at 115200 baud in simulated time, beside the physical floor
  max(bytes on the wire at 115200 8N1, EEPROM programming at 3.4 ms a byte);
- flash, data+bss, measured stack high-water (the image paints its free RAM at boot);
- CPU cycles of one idle 50 Hz step (GPIOR0 markers around app_tick) and the worst step;
- the same upload on the native build, for comparison.

    python -m bench.firmware [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

from hil.backends.avr import marker_spans
from hil.simgcs import SimGcs, mavlink, pool_points

REPO = Path(__file__).resolve().parent.parent
ELF = REPO / "build" / "avr" / "sur.elf"
BAUD = 115200
BITS_PER_BYTE = 10          # 8N1 on the real wire
EEPROM_BYTE_S = 3.4e-3      # ATmega2560 datasheet, EEPROM programming time
ITEM_BYTES = 14             # mstore.h: one stored item
SLOT_OVERHEAD = 1 + 8       # invalidation byte + header
PAINT = 0xC5


class TimedGcs(SimGcs):
    """SimGcs that notes when each item was requested."""

    def __init__(self, robot):
        super().__init__(robot, step_s=0.0005)
        self.requests: list[tuple[float, int]] = []

    def recv(self, types, timeout_s: float = 2.0, pred=None):
        m = super().recv(types, timeout_s, pred)
        if m is not None and m.get_type() == "MISSION_REQUEST_INT":
            self.requests.append((self.robot.time_s, m.seq))
        return m


def upload_figures(robot, n: int = 100) -> dict:
    items = pool_points(n, seed=100)
    gcs = TimedGcs(robot)
    gcs.run(1.1)  # boot, first heartbeats
    gcs.drain()
    up0, down0, t0 = gcs.bytes_up, gcs.bytes_down, robot.time_s
    result = gcs.upload(items)
    t = robot.time_s - t0
    assert result == mavlink.MAV_MISSION_ACCEPTED, result
    wire_bytes = (gcs.bytes_up - up0) + (gcs.bytes_down - down0)
    protocol_up = gcs.bytes_up - up0
    # Both directions share no wire, so the wire floor is the busier direction.
    wire_s = max(gcs.bytes_up - up0, gcs.bytes_down - down0) * BITS_PER_BYTE / BAUD
    ee_bytes = n * ITEM_BYTES + SLOT_OVERHEAD
    ee_s = ee_bytes * EEPROM_BYTE_S
    floor = max(wire_s, ee_s)
    back = gcs.download()
    assert len(back) == n
    return {"requests": [(tr - t0, seq) for tr, seq in gcs.requests], "items": n, "upload_s": t, "wire_bytes_total": wire_bytes, "wire_bytes_up": protocol_up,
            "wire_floor_s": wire_s, "eeprom_bytes": ee_bytes, "eeprom_floor_s": ee_s, "floor_s": floor,
            "ratio_to_floor": t / floor}


def step_figures(sim, seconds: float = 3.0) -> dict:
    sim.markers()
    sim.run_seconds(seconds)
    steps = [d for _, d in marker_spans(sim.markers())]
    steps_sorted = sorted(steps)
    return {"steps": len(steps), "idle_step_cycles": statistics.median(steps_sorted),
            "min_step_cycles": steps_sorted[0], "max_step_cycles": steps_sorted[-1],
            "idle_step_us": statistics.median(steps_sorted) / 16.0,
            "step_budget_cycles": 16_000_000 // 50}


def sizes() -> dict:
    out = subprocess.run(["avr-size", "-A", str(ELF)], check=True, capture_output=True, text=True).stdout
    s = {f[0]: int(f[1]) for f in (line.split() for line in out.splitlines()) if len(f) >= 3 and f[0].startswith(".")
         and f[1].isdigit()}
    return {"flash_bytes": s.get(".text", 0) + s.get(".data", 0), "flash_budget": 65536,
            "static_ram_bytes": s.get(".data", 0) + s.get(".bss", 0) + s.get(".noinit", 0), "static_ram_budget": 4096}


def run(out: Path) -> dict:
    from hil.backends.avr import AvrSim
    from hil.backends.native import NativeSim

    res = {"image": str(ELF.relative_to(REPO))}
    res.update(sizes())
    with AvrSim(ELF) as sim:
        sim.run_seconds(1.0)
        res["step_idle"] = step_figures(sim)
        res["avr_upload"] = upload_figures(sim)
        # Deepest stack after boot, a 100-item upload and download, params, status messages.
        gcs = SimGcs(sim)
        gcs.send(mavlink.MAVLink_param_request_list_message(1, 1))
        gcs.run(1.5)
        res["stack_high_water_bytes"] = sim.stack_high_water(PAINT)
        gcs.drain()
        gcs.run(2.1)  # two whole idle seconds: the status reports the last one
        st = [m for m in gcs.inbox if m.get_type() == "SUR_STATUS"]
        if st:
            res["status_cpu_load_permille"] = st[-1].cpu_load
            res["status_step_cycles_max"] = st[-1].step_cycles
            res["status_stack_free_bytes"] = st[-1].stack_free
        res["ram_free_for_stack_bytes"] = 8192 - res["static_ram_bytes"]
    with NativeSim() as nsim:
        res["native_upload"] = upload_figures(nsim)
    out.mkdir(parents=True, exist_ok=True)
    plot_upload(res, out / "upload.png")
    for k in ("avr_upload", "native_upload"):
        res[k].pop("requests")
    (out / "firmware.json").write_text(json.dumps(res, indent=2) + "\n")
    return res


def plot_upload(res: dict, path: Path) -> None:
    """Items requested over simulated time, AVR and native, beside the EEPROM floor."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for key, label in (("avr_upload", "AVR image in simavr"), ("native_upload", "native build")):
        r = res[key]
        t = [a for a, _ in r["requests"]] + [r["upload_s"]]
        k = [b for _, b in r["requests"]] + [r["items"]]
        ax.step(t, k, where="post", label=f"{label}: {r['upload_s']:.3f} s")
    u = res["avr_upload"]
    ax.plot([0, u["eeprom_floor_s"]], [0, u["items"]], "k--", lw=1,
            label=f"EEPROM floor, 3.4 ms/byte: {u['eeprom_floor_s']:.3f} s")
    ax.plot([0, u["wire_floor_s"]], [0, u["items"]], "k:", lw=1, label=f"wire floor, 115200 8N1: {u['wire_floor_s']:.3f} s")
    ax.set_xlabel("simulated time since MISSION_COUNT (s)")
    ax.set_ylabel("items requested")
    ax.set_title(f"Upload of {u['items']} items: {u['ratio_to_floor']:.3f} x the physical floor")
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def summary(r: dict) -> str:
    u, n, s = r["avr_upload"], r["native_upload"], r["step_idle"]
    return "\n".join([
        "Firmware (build/avr/sur.elf, simavr, cycle-true)",
        f"  flash {r['flash_bytes']} B of {r['flash_budget']}; static RAM {r['static_ram_bytes']} B of "
        f"{r['static_ram_budget']}; stack high-water {r['stack_high_water_bytes']} B "
        f"(of {r['ram_free_for_stack_bytes']} B free above .bss)",
        f"  idle 50 Hz step: {s['idle_step_cycles']:.0f} cycles ({s['idle_step_us']:.1f} us) median of "
        f"{s['steps']}, min {s['min_step_cycles']}, max {s['max_step_cycles']} (the 1 Hz status step), "
        f"budget {s['step_budget_cycles']}",
        f"  CPU load idle (SUR_STATUS): {r.get('status_cpu_load_permille', 'n/a')} per mille",
        f"  upload of {u['items']} items at 115200 baud: {u['upload_s']:.3f} s simulated; floor "
        f"{u['floor_s']:.3f} s = max(wire {u['wire_floor_s']:.3f} s for {u['wire_bytes_up']} B up, "
        f"EEPROM {u['eeprom_floor_s']:.3f} s for {u['eeprom_bytes']} B); ratio {u['ratio_to_floor']:.3f} (goal <= 1.5)",
        f"  same on the native build: {n['upload_s']:.3f} s, ratio {n['ratio_to_floor']:.3f}",
    ])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="firmware figures of issue 2")
    ap.add_argument("--out", type=Path, default=REPO / "build" / "bench")
    a = ap.parse_args(argv)
    print(summary(run(a.out)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
