"""The encounter campaigns of hil/scenarios/campaigns/: writes a base scenario and a campaign
file per geometry, every obstacle on a collision course.

    python -m hil.campaign.encounters            # measure the leg, rewrite the files
    python -m hil.campaign.encounters --check    # exit 1 if the files differ from what it writes

The leg: the robot starts at W's origin (the pool is 3.6 x 2.6 x 1.0 m as the paper's other
scenarios use, the start 0.5 m from the end wall and in the middle of the width) and swims one
waypoint 2.5 m ahead at 0.30 m depth, CRUISE_SPD 0.15 m/s, WP_RADIUS 0.10 m. The meeting point
is where the robot's centre crosses x = 1.25 m in a run without obstacles (the generator
measures it: time t_m and the robot's y, z there), so that without avoidance the obstacle's
centre is at the robot's centre at t_m: a collision course. Obstacles are red spheres of
r = 0.125 m, written as a ``path`` held still until the mission starts (measured too: the
host's setup, today 3 s per parameter the firmware does not know) and moving at constant
velocity after it; a turning obstacle has a corner in its path. Each trial shifts the whole
path by a uniform offset of up to 5 cm in x and y from its seed (``[jitter]``).

The geometries, with the obstacle's course angle to the robot's course (0 = the same way):
head-on (180), crossing at 45 / 90 / 135 degrees from the left (-y, the robot's port side) and
from the right, overtaking (the robot overtakes: the obstacle goes the same way at half the
axis speed, 0.025 .. 0.075 m/s, so the robot closes at 0.125 .. 0.075 m/s), being overtaken
(the obstacle comes from behind at 0.15 + the axis speed, closing at the axis speed), static
on the track, head-on and static 0.20 m deeper than the robot ("offset depth": still inside
R_B + R_O = 0.395 m, so still a collision), and an obstacle that turns: it crosses from the
left and turns onto the track 0.6 m ahead of the meeting point (less at low speed), coming
head-on. Speeds 0.05 / 0.10 / 0.15 m/s (axis ``speed``), velocity noise 0 / 0.02 / 0.05 m/s
(grid ``sensors.camera.velocity_sigma_mps``), and the 6 methods (``[[variant]]``): timing with
k = 1.2, 1.5, 2.0 (the issue's) and 2.5 (the firmware's default), immediate, none. Every variant sets AVOID_K (immediate and none the
firmware's default 1.5, unused there) so that the host's setup, and so the timing of the
encounter, is the same for every method.

When the firmware learns AVOID_MODE / AVOID_K the setup gets shorter (no PARAM_SET timeouts):
rerun this module to move the obstacles onto the new collision course.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import tempfile
from pathlib import Path

from .spec import toml_text

__all__ = ["GEOMETRIES", "measure_leg", "write_all", "OUT"]

OUT = Path(__file__).resolve().parents[1] / "scenarios" / "campaigns"
LEG_X, DEPTH, MEET_X = 2.5, 0.30, 1.25
DURATION_S = 45.0
RADIUS = 0.125
SPEEDS = (0.05, 0.10, 0.15)
SIGMAS = (0.0, 0.02, 0.05)
DEEP_M = 0.20
TURN_AHEAD_M = 0.6
DEFAULT_K = 1.5
# the k = 1.2, 1.5, 2.0, and the firmware's default 2.5 (docs/avoidance.md)
METHODS = [("timing k=1.2", "timing", 1.2), ("timing k=1.5", "timing", 1.5), ("timing k=2.0", "timing", 2.0),
           ("timing k=2.5", "timing", 2.5), ("immediate", "immediate", DEFAULT_K), ("none", "none", DEFAULT_K)]

BASE_HEAD = f"""[sim]
duration_s = {DURATION_S!r}        # the run ends 10 s after the mission completes
seed = 1
camera = "model"
avoid = "timing"

[pool]
size_m = [3.6, 2.6, 1.0]
start_from_corner_m = [0.5, 1.3]

[robot]
start_m = [0.0, 0.0, 0.0]
# the work volume: where the robot's centre may go (the walls less its 0.27 m radius), which
# bounds the avoidance's escapes
params = {{ WP_RADIUS = 0.10, CRUISE_SPD = 0.15, AVOID_K = {DEFAULT_K!r}, WV_X_MIN = -0.23, WV_X_MAX = 2.83, WV_Y_MIN = -1.03, WV_Y_MAX = 1.03, WV_Z_MAX = 0.73 }}

[mission]
waypoints = "leg.waypoints"      # one waypoint: ({LEG_X}, 0, {DEPTH})

[sensors.camera]
velocity_sigma_mps = 0.0
"""


def leg_waypoints() -> str:
    return f"QGC WPL 110\n0\t0\t1\t16\t0.0\t0.1\t0.0\t0.0\t{LEG_X}\t0.0\t{DEPTH}\t1\n"


def measure_leg(out_dir: Path | None = None) -> dict:
    """A run of the leg without obstacles (seed 1): the mission start, and the time and place
    the robot's centre crosses x = MEET_X."""
    from hil.scenario import loads
    from hil.sim.run import run_scenario
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "leg.waypoints").write_text(leg_waypoints())
        scn = loads(BASE_HEAD, tmp / "leg.toml")
        rep = run_scenario(scn, tmp / "run")
        with open(tmp / "run" / "truth.csv") as f:
            rows = list(csv.DictReader(f))
    t_s = rep["mission_start_t_s"]
    for r in rows:
        if float(r["x_m"]) >= MEET_X:
            return {"t_start": round(t_s, 3), "t_meet": round(float(r["t_s"]), 3), "y": round(float(r["y_m"]), 3),
                    "z": round(float(r["z_m"]), 3), "result": rep["result"],
                    "mission_time_s": rep["mission_time_s"]}
    raise RuntimeError(f"the robot never reached x = {MEET_X} m (result {rep['result']}): cannot place obstacles")


def _r(v):
    return [round(float(x), 4) + 0.0 for x in v]


def straight_path(leg: dict, v) -> list:
    """Held at its start until the mission starts, then at constant velocity v, through the
    meeting point at t_meet."""
    pm = (MEET_X, leg["y"], leg["z"])
    ts, tm, te = leg["t_start"], leg["t_meet"], DURATION_S
    p0 = [pm[i] + v[i] * (ts - tm) for i in range(3)]
    p1 = [pm[i] + v[i] * (te - tm) for i in range(3)]
    return [[0.0] + _r(p0), [ts] + _r(p0), [te] + _r(p1)]


def turning_path(leg: dict, s: float) -> list:
    """From the left (-y) across, then a corner onto the track ahead, then head-on."""
    pm = (MEET_X, leg["y"], leg["z"])
    ts, tm, te = leg["t_start"], leg["t_meet"], DURATION_S
    d = min(TURN_AHEAD_M, 0.7 * s * (tm - ts))
    tt = tm - d / s
    corner = [pm[0] + d, pm[1], pm[2]]
    start = [corner[0], corner[1] - s * (tt - ts), corner[2]]
    end = [pm[0] - s * (te - tm), pm[1], pm[2]]
    return [[0.0] + _r(start), [ts] + _r(start), [round(tt, 3)] + _r(corner), [te] + _r(end)]


def _course(theta_deg, side):
    th = math.radians(theta_deg)
    return (math.cos(th), side * math.sin(th), 0.0)


GEOMETRIES = {
    "head_on": ("straight", (-1.0, 0.0, 0.0), 0.0, "head-on: the obstacle comes down the track"),
    "head_on_deep": ("straight", (-1.0, 0.0, 0.0), DEEP_M, "head-on, 0.20 m deeper than the robot"),
    "overtaking": ("overtaking", (1.0, 0.0, 0.0), 0.0, "the robot overtakes a slower obstacle on the track"),
    "overtaken": ("overtaken", (1.0, 0.0, 0.0), 0.0, "a faster obstacle comes from behind on the track"),
    "static": ("static", None, 0.0, "a static obstacle on the track"),
    "static_deep": ("static", None, DEEP_M, "a static obstacle on the track, 0.20 m deeper"),
    "turning": ("turning", None, 0.0, "crosses from the left, turns onto the track, comes head-on"),
}
for _th in (45, 90, 135):
    GEOMETRIES[f"cross{_th}_left"] = ("straight", _course(_th, +1), 0.0,
                                      f"crossing at {_th} deg from the left (-y side, moving to +y)")
    GEOMETRIES[f"cross{_th}_right"] = ("straight", _course(_th, -1), 0.0,
                                       f"crossing at {_th} deg from the right (+y side, moving to -y)")


def _speed_entries(kind, course, leg, dz):
    entries = []
    lg = dict(leg, z=leg["z"] + dz)
    for s in SPEEDS:
        if kind == "turning":
            path = turning_path(lg, s)
            name = f"{s:.2f}"
        else:
            speed = s / 2 if kind == "overtaking" else (0.15 + s if kind == "overtaken" else s)
            path = straight_path(lg, [c * speed for c in course])
            name = f"{s:.2f}" if speed == s else f"{s:.2f} (obstacle {speed:.3f} m/s)"
        entries.append((name, path))
    return entries


def campaign_text(name: str, leg: dict, trials: int = 300) -> tuple[str, str]:
    """(base scenario TOML, campaign TOML) of one geometry."""
    kind, course, dz, what = GEOMETRIES[name]
    base = [f"# Encounter '{name}': {what}. Written by `python -m hil.campaign.encounters` "
            f"(measured leg: mission start {leg['t_start']} s, x = {MEET_X} m reached at {leg['t_meet']} s, "
            f"y {leg['y']}, z {leg['z']}).", BASE_HEAD, "[[obstacle]]", 'shape = "sphere"',
            f"radius_m = {RADIUS!r}", "color_rgb = [220, 40, 40]"]
    pm = [MEET_X, leg["y"], round(leg["z"] + dz, 4)]
    if kind == "static":
        base.append(f"position_m = {toml_text(pm)}")
    else:
        ent = _speed_entries(kind, course, leg, dz)
        base.append(f"path = {toml_text(ent[1][1])}      # the 0.10 m/s entry of the campaign's speed axis")
    camp = [f"# Encounter campaign '{name}': {what} (hil/campaign/encounters.py; docs/scenarios.md).",
            f'base = "{name}.toml"', f"trials = {trials}", "seed = 1", "timeout_s = 120.0", "",
            "[grid]", f'"sensors.camera.velocity_sigma_mps" = {toml_text(list(SIGMAS))}', "",
            "[jitter]                  # per trial, from its seed: up to 5 cm in x and y"]
    camp.append(f'"obstacle.0.{"position_m" if kind == "static" else "path"}" = '
                + ("[0.05, 0.05, 0.0]" if kind == "static" else "[0.0, 0.05, 0.05, 0.0]"))
    camp.append("")
    for nm, avoid, k in METHODS:
        camp += ["[[variant]]", f'name = "{nm}"', f'"sim.avoid" = "{avoid}"', f'"robot.params.AVOID_K" = {k!r}', ""]
    if kind != "static":
        for nm, path in _speed_entries(kind, course, leg, dz):
            camp += ["[[axis.speed]]", f'name = "{nm}"', f'"obstacle.0.path" = {toml_text(path)}', ""]
    return "\n".join(base) + "\n", "\n".join(camp).rstrip("\n") + "\n"


def write_all(out: Path = OUT, leg: dict | None = None, check: bool = False) -> list[Path]:
    leg = leg or measure_leg()
    files = {out / "leg.waypoints": leg_waypoints(),
             out / "leg.json": json.dumps(leg, indent=2) + "\n"}
    for name in GEOMETRIES:
        b, c = campaign_text(name, leg)
        files[out / f"{name}.toml"] = b
        files[out / f"{name}.campaign.toml"] = c
    changed = [p for p, text in files.items() if not p.is_file() or p.read_text() != text]
    if not check:
        out.mkdir(parents=True, exist_ok=True)
        for p in changed:
            p.write_text(files[p])
    return changed


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--check", action="store_true", help="only say whether the files are up to date")
    a = ap.parse_args(argv)
    changed = write_all(a.out, check=a.check)
    for p in changed:
        print(("differs: " if a.check else "wrote: ") + str(p))
    return 1 if (a.check and changed) else 0


if __name__ == "__main__":
    sys.exit(main())
