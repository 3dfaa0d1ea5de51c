"""`make demo`: the main job, end to end, as a person at the pool would run it.

1. The paper's 12-target pool mission (section 4.3: the ten listed points, start and end at
   the origin), converted to the world frame W (z down, metres), as a targets CSV.
2. `sur plan` plans the closed tour (improved ACO + local search) and writes the mission.
3. The real robot image (build/avr/sur.elf) runs in simavr, paced to the wall clock, with
   USART0 on a pty (`python -m hil avr`).
4. `sur upload` sends the mission through the pty; `sur download` reads it back.
5. A table of what went up and what came back.
6. The robot swims that mission among the obstacles of the paper's Figs. 32-33 (two static,
   three moving; hil/scenarios/avoid_mission_32.toml): `sur-sim run` with the same AVR image
   in simavr, the pool model, the sensors, the camera scripts on rendered frames and the host
   tool in one simulated clock, avoiding with the paper's timing; the targets it reached
   (from the truth, not its own estimate), the skipped ones, the clearance, beside the
   paper's figures, the plots (track, avoidance states, clearance) and a report under --out.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

from hil.campaign.spec import toml_text
from sur import wpl

REPO = Path(__file__).resolve().parent.parent

# Paper section 4.3, 12-target experiment, cm with depth negative -> W metres, z down.
PAPER_12 = [(125, 0, 0), (125, 0, -30), (250, 0, -30), (250, 0, 0), (250, 150, 0), (250, 150, -30),
            (125, 150, -30), (125, 150, 0), (0, 150, -30), (0, 0, -30)]
LABELS = "ABCDEFGHIK"


def paper_targets_w() -> list[tuple[float, float, float]]:
    return [(x / 100.0, y / 100.0, -z / 100.0) for x, y, z in PAPER_12]


def run(cmd: list[str], what: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    t0 = time.monotonic()
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    r.elapsed = time.monotonic() - t0
    if r.returncode != 0:
        raise SystemExit(f"demo: {what} failed (exit {r.returncode}):\n{r.stderr.strip()}")
    return r


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="plan, upload and read back the paper's pool mission")
    ap.add_argument("--out", type=Path, default=REPO / "build" / "demo")
    ap.add_argument("--elf", type=Path, default=REPO / "build" / "avr" / "sur.elf")
    a = ap.parse_args(argv)
    out: Path = a.out
    out.mkdir(parents=True, exist_ok=True)
    py = sys.executable

    targets = out / "targets.csv"
    targets.write_text("x_m,y_m,z_m\n" + "".join(f"{x:g},{y:g},{z:g}\n" for x, y, z in paper_targets_w()))
    mission = out / "mission.waypoints"
    print("== 1. plan the tour: sur plan (improved ACO + local search)")
    r = run([py, "-m", "sur", "plan", str(targets), "--algo", "improved-aco", "--seed", "1", "-o", str(mission),
             "--plot", str(out / "tour.png"), "--json"], "sur plan")
    plan = json.loads(r.stdout)
    exact = json.loads(run([py, "-m", "sur", "plan", str(targets), "--algo", "exact", "--json"], "exact").stdout)
    order = " -> ".join(["Start"] + [LABELS[i] for i in plan["order"]] + ["End"])
    print(f"   tour {order}")
    print(f"   length {plan['length_m']:.4f} m (Held-Karp optimum {exact['length_m']:.4f} m), "
          f"planned in {plan['elapsed_s'] * 1000:.0f} ms")

    print("== 2. start the robot image in simavr (python -m hil avr), USART0 on a pty")
    link = out / "robot.pty"
    link.unlink(missing_ok=True)
    eeprom = out / "eeprom.bin"
    eeprom.unlink(missing_ok=True)  # a fresh robot: erased EEPROM
    sim = subprocess.Popen([py, "-m", "hil", "avr", "--elf", str(a.elf), "--pace", "1.0", "--eeprom", str(eeprom),
                            "--link-file", str(link)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.monotonic()
        while not link.exists():
            if sim.poll() is not None or time.monotonic() - t0 > 20:
                raise SystemExit(f"demo: the simulator did not start:\n{sim.stderr.read()}")
            time.sleep(0.05)
        port = link.read_text().strip()
        print(f"   robot on {port}")

        print(f"== 3. sur upload {mission.name} --port {port}")
        up = run([py, "-m", "sur", "upload", str(mission), "--port", port], "sur upload")
        print(f"   {up.stderr.strip().splitlines()[-1] if up.stderr.strip() else 'uploaded'} ({up.elapsed:.2f} s)")
        back = out / "downloaded.waypoints"
        print(f"== 4. sur download --port {port} -o {back.name}")
        dn = run([py, "-m", "sur", "download", "--port", port, "-o", str(back)], "sur download")
        print(f"   downloaded ({dn.elapsed:.2f} s)")
    finally:
        sim.send_signal(signal.SIGTERM)
        try:
            _, err = sim.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            sim.kill()
            _, err = sim.communicate()
    speed = (err or "").strip().splitlines()[-1] if err and err.strip() else ""

    sent, got = wpl.read(mission), wpl.read(back)
    rows = []
    print("\n  seq  target      x_m      y_m      z_m   | downloaded x, y, z         same")
    for i, s in enumerate(sent):
        g = got[i] if i < len(got) else None
        label = LABELS[plan["order"][i]] if i < len(plan["order"]) else "End"
        same = g is not None and s.same_as(g)
        rows.append((i, label, s, g, same))
        gtxt = f"{g.x:7.4f}, {g.y:7.4f}, {g.z:7.4f}" if g else "missing"
        print(f"  {i:3d}  {label:6s} {s.x:8.4f} {s.y:8.4f} {s.z:8.4f}   | {gtxt:26s} {'yes' if same else 'NO'}")
    ok = len(sent) == len(got) and all(r[4] for r in rows)
    print(f"\n  {len(sent)} items sent, {len(got)} read back, {'all identical' if ok else 'MISMATCH'}")
    print(f"  upload {up.elapsed:.2f} s and download {dn.elapsed:.2f} s wall time, each including the "
          f"process start and the wait for the robot's 1 Hz heartbeat")
    if speed:
        print(f"  simulator: {speed}")

    print("\n== 5. swim it with the obstacles of Figs. 32-33: sur-sim run, the AVR image in simavr, the pool"
          "\n      model, the camera scripts on rendered frames, the paper's avoidance timing (simulated time)")
    scen = out / "swim.toml"
    paper = tomllib.loads((REPO / "hil" / "scenarios" / "avoid_mission_32.toml").read_text())
    params = ", ".join(f"{k} = {v!r}" for k, v in paper["robot"]["params"].items())
    text = ('[sim]\nduration_s = 300.0\nseed = 1\nbackend = "avr"\ncamera = "render"\navoid = "timing"\n\n'
            f'[robot]\nparams = {{ {params} }}\n\n[mission]\nwaypoints = "{mission.name}"\n')
    for o in paper["obstacle"]:
        text += "\n[[obstacle]]\n" + "".join(f"{k} = {toml_text(v)}\n" for k, v in o.items())
    scen.write_text(text)
    swim_out = out / "swim"
    sw = run([py, "-m", "hil.cli", "run", str(scen), "--out", str(swim_out)], "sur-sim run", timeout=1800.0)
    rep = json.loads((swim_out / "report.json").read_text())
    print(f"   {sw.stdout.strip()}")
    print("\n  seq  target   reached   t_s     true miss   acceptance")
    for i, t in enumerate(rep["targets"]):
        label = LABELS[plan["order"][i]] if i < len(plan["order"]) else "End"
        tt = f"{t['t_s']:6.1f}" if t["t_s"] is not None else "     -"
        print(f"  {t['seq']:3d}  {label:6s}   {'yes' if t['reached'] else 'NO ':3s}    {tt}   {t['miss_m']:7.3f} m   "
              f"{t['accept_m']:.2f} m")
    err = rep["end_position_error_m"] or [float("nan")] * 3
    pct = [abs(e) / 0.54 * 100 for e in err]
    print(f"\n  {'':28s} {'this run':>12s} {'paper (Table 3)':>16s}")
    print(f"  {'path length':28s} {rep['path_length_m'] * 100:10.1f} cm {'1215 cm':>16s}   (planned "
          f"{plan['length_m'] * 100:.2f} cm)")
    print(f"  {'mission time':28s} {rep['mission_time_s']:11.1f} s {'63.7 s':>16s}")
    print(f"  {'end error x, y, z (% of 54 cm)':28s} {pct[0]:5.1f} {pct[1]:4.1f} {pct[2]:4.1f}   {'8.5 2.5 6.3':>16s}")
    print(f"  {'50 Hz step, worst / mean':28s} {rep['firmware']['step_cycles_max']} / "
          f"{rep['firmware']['step_cycles_mean']:.0f} cycles (of 320000)")
    skipped = [t for _, t in rep["statustext"] if "skipped" in t]
    fw = rep["firmware"]
    print(f"  {'obstacles: collisions':28s} {rep['collisions']:>12d} {'0':>16s}")
    print(f"  {'min surface clearance':28s} {rep['min_clearance_m'] * 100:10.1f} cm {'27 cm':>16s}")
    print(f"  {'with obstacles: time, path':28s} {rep['mission_time_s']:6.1f} s {rep['path_length_m'] * 100:6.0f} cm"
          f" {'76 s, 1057 cm':>16s}")
    print(f"  {'targets skipped (occupied)':28s} {'; '.join(skipped) or 'none'}")
    if fw.get("avoid_update_cycles_max"):
        print(f"  {'avoidance update, worst/mean':28s} {fw['avoid_update_cycles_max']} / "
              f"{fw['avoid_update_cycles_mean']:.0f} cycles (worst single call {fw['avoid_call_cycles_max']})")

    report = out / "report.md"
    lines = ["# SUR IV demo: the paper's 12-target pool mission", "",
             f"Tour ({plan['algo']}, seed {plan['seed']}): {order}", "",
             f"Length {plan['length_m']:.4f} m; Held-Karp optimum {exact['length_m']:.4f} m.", "",
             "![tour](tour.png)", "",
             f"Uploaded to build/avr/sur.elf in simavr through {port} with `sur upload` "
             f"({up.elapsed:.2f} s), read back with `sur download` ({dn.elapsed:.2f} s): "
             f"{'identical' if ok else 'MISMATCH'}.", "",
             "| seq | target | x_m | y_m | z_m | read back |", "|---|---|---|---|---|---|"]
    lines += [f"| {i} | {label} | {s.x:.4f} | {s.y:.4f} | {s.z:.4f} | {'same' if same else 'DIFFERENT'} |"
              for i, label, s, g, same in rows]
    lines += ["", "## The swim (sur-sim run, AVR image in simavr, pool model)", "",
              f"Result: {rep['result']}; path {rep['path_length_m'] * 100:.1f} cm (paper 1215 cm, planned "
              f"{plan['length_m'] * 100:.2f} cm); mission time {rep['mission_time_s']:.1f} s (paper 63.7 s); end error of "
              f"the robot's own estimate {pct[0]:.1f} / {pct[1]:.1f} / {pct[2]:.1f} % of 54 cm (paper 8.5 / 2.5 / 6.3 %); "
              f"50 Hz step worst {rep['firmware']['step_cycles_max']} cycles.", "",
              "| seq | target | reached | t_s | true miss m | acceptance m |", "|---|---|---|---|---|---|"]
    lines += [f"| {t['seq']} | {LABELS[plan['order'][i]] if i < len(plan['order']) else 'End'} | "
              f"{'yes' if t['reached'] else 'no'} | {t['t_s'] if t['t_s'] is not None else '-'} | {t['miss_m']:.3f} | "
              f"{t['accept_m']:.2f} |" for i, t in enumerate(rep["targets"])]
    lines += ["", f"Obstacles (Figs. 32-33, our reading in hil/scenarios/avoid_mission_32.toml): "
              f"{rep['collisions']} collisions, smallest true surface clearance {rep['min_clearance_m'] * 100:.1f} cm "
              f"(paper 27 cm); skipped: {'; '.join(skipped) or 'none'}; with obstacles {rep['mission_time_s']:.1f} s "
              f"and {rep['path_length_m'] * 100:.0f} cm (paper 76 s, 1057 cm).", "",
              "![track](swim/track.png)", "", "![avoidance](swim/avoid.png)"]
    report.write_text("\n".join(lines) + "\n")
    print(f"\n  report: {report.relative_to(REPO) if report.is_relative_to(REPO) else report}")
    reached = sum(t["reached"] for t in rep["targets"])
    if rep["result"] != "complete":
        # The chain ran: what the swim achieved is a result, reported, not a failure of the
        # demo (a swim that did not run raises above; a mission that did not read back
        # identical fails here). "collision" wins over a mission completed with contacts.
        done = rep.get("mission_complete_t_s")
        how = (f"the mission completed at {done:.1f} s, but with contacts" if done is not None
               else f"the swim did not complete the mission: {rep['result']}")
        print(f"  {how}: {reached} of {len(rep['targets'])} targets reached in truth, {rep['collisions']} "
              f"collisions (docs/avoidance.md, 'What is not achieved')")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
