"""Camera figures (issue 8): errors and detection rate against range on the render path,
per-frame cost, render+emulation speed, and the table the camera model reads.

    python -m bench.camera --out build/bench/camera [--table hil/camera/model_table.json] [--quick]

- Errors vs range: a red sphere (r 0.125 m) crossing the view at 0.1 m/s at each range,
  main.py under the OpenMV emulation on rendered frames (hil.camera.measure), reports after
  1 s of tracking: range error (relative), bearing error, velocity error (norm), their bias
  and 1-sigma; goal at 2 m: range <= 10 %, bearing <= 2 deg, velocity <= 0.03 m/s.
- Detection rate vs range: the fraction of frames, with the sphere wholly in view, in which
  find_blobs (main.py's arguments) gives a measurable blob of its class.
- Clipped views vs range: the sphere cut by the left or the right border
  (camgeom.measure_clipped), at the bearing in the middle of the window where the camera
  measures it so (hil.camera.model.side_clip), approaching the lens at 0.05 m/s along that
  bearing: the same errors (range relative to the lens distance, bearing in the lens frame)
  over the reports whose truth is such a view, and the detection rate on such frames; the
  table's ``clipped_*`` columns.
- Cost per frame: find_blobs (emulated, CPython), track + pack under CPython and under
  MicroPython 1.26 (WebAssembly port), and an estimate for the H7 at 480 MHz; the same with
  a near sphere cut by the frame, which the pipeline fits (camgeom.measure_cut) every frame.
- Render + emulation: frames per wall second of CameraRunner (render, main.py) for a still
  and for a moving robot with three obstacles.
``--table`` writes the camera model's table (what ``camera = "model"`` draws from).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
RED = (220, 40, 40)
RANGES = (0.5, 0.75, 1.0, 1.5, 2.0, 2.5, 3.0)

# OpenMV H7 estimate (see h7_estimate): the figures it rests on
H7_HZ = 480e6
SENSOR_MAX_FPS = 75.0          # OV7725 at QVGA RGB565 (OpenMV's camera specification)
FORUM_FIND_BLOBS_MS = 3.0      # find_blobs on an M7 (216 MHz), QQVGA grayscale, one threshold
FORUM_HZ, FORUM_PIXELS = 216e6, 160 * 120    # (forums.openmv.io, topic 496)
H7_PER_WASM = (6.0, 15.0)      # assumed: MicroPython on the H7 vs the WebAssembly port on this PC


def _scene(range_m, seed_offset=0.0):
    from hil.camera.scene import Obstacle, Scene
    # crosses the optical axis at t = 4 s
    return Scene(robot_start_m=(0.0, 0.0, 0.2), obstacles=(
        Obstacle("sphere", (range_m, -0.4 + seed_offset, 0.2), 0.125, velocity_mps=(0.0, 0.1, 0.0), color_rgb=RED),))


def errors_vs_range(ranges=RANGES, seeds=(1, 2), duration_s=7.0):
    from hil.camera import measure
    rows = []
    for r in ranges:
        late = []
        for s in seeds:
            pairs, _ = measure.run(_scene(r), duration_s, seed=s)
            first = {}
            for p in pairs:
                first.setdefault(p.msg.id, p.t_s)
            late += [p for p in pairs if p.t_s - first[p.msg.id] >= 1.0 and not p.msg.flags & 2]
        if not late:
            rows.append({"range_m": r, "n": 0})
            continue
        rel = np.array([p.range_error() / r for p in late])
        brg = np.array([p.bearing_error_deg() for p in late])
        vel = np.array([p.velocity_error() for p in late])
        rows.append({
            "range_m": r, "n": len(late),
            "range_bias_rel": float(rel.mean()), "range_sigma_rel": float(rel.std()),
            "range_rms_rel": float(np.sqrt(np.mean(rel ** 2))),
            "bearing_bias_deg": float(brg.mean()), "bearing_sigma_deg": float(brg.std()),
            "bearing_rms_deg": float(np.sqrt(np.mean(brg ** 2))),
            "velocity_rms_mps": float(np.sqrt(np.mean(vel ** 2))),
            "dynamic_fraction": float(np.mean([bool(p.msg.flags & 1) for p in late])),
            "sigma_pos_reported_m": float(np.mean([p.msg.sigma_pos for p in late])),
            "sigma_vel_reported_mps": float(np.mean([p.msg.sigma_vel for p in late])),
        })
    return rows


CLIP_SPEED_MPS = 0.05


def clip_window_deg(range_m, radius_m=0.125, step_deg=0.05):
    """(lo, hi) bearings from the lens (degrees, right of the axis) at which a sphere at the
    lens's depth and ``range_m`` from it is measured as clipped at the right border."""
    from hil.camera.model import side_clip
    from hil.camera.runner import SCRIPT_DIR, load_config
    cfg = load_config(SCRIPT_DIR)
    ok = [b for b in np.arange(25.0, 55.0, step_deg)
          if side_clip(np.array([range_m * math.cos(math.radians(b)), range_m * math.sin(math.radians(b)), 0.0]),
                       radius_m, cfg)]
    return (float(min(ok)), float(max(ok))) if ok else None


def _clip_scene(range_m, side, start_ahead_m=0.2):
    """A sphere at ``side`` (-1 left, 1 right) x the middle of the clip window, at the lens's
    depth, ``range_m + start_ahead_m`` from the lens and approaching it at CLIP_SPEED_MPS; a
    pool large enough to hold the geometry."""
    from hil.camera.runner import lens_view
    lo, hi = clip_window_deg(range_m)
    return lens_view(range_m + start_ahead_m, side * 0.5 * (lo + hi), speed=CLIP_SPEED_MPS, color=RED)[0]


def errors_clipped_vs_range(ranges=RANGES, seeds=(1, 2), duration_s=6.0):
    from hil.camera import measure
    from hil.camera.model import side_clip
    from hil.camera.runner import SCRIPT_DIR, load_config
    cfg = load_config(SCRIPT_DIR)
    lens = np.asarray(cfg["LENS_OFFSET_B"], dtype=float)
    rows = []
    for r in ranges:
        late = []
        for side in (-1, 1):
            for s in seeds:
                pairs, _ = measure.run(_clip_scene(r, side), duration_s, seed=s)
                first = {}
                for p in pairs:
                    first.setdefault(p.msg.id, p.t_s)
                late += [p for p in pairs if p.t_s - first[p.msg.id] >= 1.0 and not p.msg.flags & 2
                         and side_clip(p.p_true_b - lens, p.radius_true, cfg)]
        if not late:
            rows.append({"range_m": r, "n": 0})
            continue
        d_true = np.array([np.linalg.norm(p.p_true_b - lens) for p in late])
        d_rep = np.array([np.linalg.norm(p.p_b - lens) for p in late])
        rel = d_rep / d_true - 1.0
        brg = np.array([math.degrees(math.remainder(math.atan2(*(p.p_b - lens)[[1, 0]]) - math.atan2(*(p.p_true_b - lens)[[1, 0]]),
                                                    2 * math.pi)) for p in late])
        vel = np.array([p.velocity_error() for p in late])
        rows.append({
            "range_m": r, "n": len(late), "window_deg": list(clip_window_deg(r)),
            "range_bias_rel": float(rel.mean()), "range_sigma_rel": float(rel.std()),
            "range_rms_rel": float(np.sqrt(np.mean(rel ** 2))),
            "bearing_bias_deg": float(brg.mean()), "bearing_sigma_deg": float(brg.std()),
            "bearing_rms_deg": float(np.sqrt(np.mean(brg ** 2))),
            "velocity_rms_mps": float(np.sqrt(np.mean(vel ** 2))),
            "sigma_pos_reported_m": float(np.mean([p.msg.sigma_pos for p in late])),
            "sigma_vel_reported_mps": float(np.mean([p.msg.sigma_vel for p in late])),
        })
    return rows


class _B:
    """A recorded blob ([x, y, w, h, pixels, cxf, cyf, code]) with the blob's methods."""
    def __init__(self, v):
        self.v = v
    def x(self): return self.v[0]
    def y(self): return self.v[1]
    def w(self): return self.v[2]
    def h(self): return self.v[3]
    def pixels(self): return self.v[4]
    def cxf(self): return self.v[5]
    def cyf(self): return self.v[6]
    def code(self): return self.v[7]


def detection_clipped_vs_range(ranges=RANGES, frames=40, seed=3):
    """Per frame whose truth is a clipped view (model.side_clip): a blob of the sphere's class
    that camgeom.measure_clipped measures; the sphere of errors_clipped_vs_range, both sides."""
    from hil.camera import replay
    from hil.camera.model import side_clip
    from hil.camera.runner import SCRIPT_DIR, load_config
    from hil.openmv.board import Board
    cfg = load_config(SCRIPT_DIR)
    geom = Board(lambda t: None).load_module(SCRIPT_DIR, "camgeom").Pinhole(cfg["WIDTH"], cfg["HEIGHT"], cfg["HFOV_DEG"])
    cls = cfg["CLASSES"][0]
    lens = np.asarray(cfg["LENS_OFFSET_B"], dtype=float) + np.array([0.0, 0.0, 0.5])
    out = []
    for r in ranges:
        seen = n = 0
        for side in (-1, 1):
            sc = _clip_scene(r, side)
            doc = replay.record(sc, frames, seed=seed)
            for t_ms, _, blobs in doc["frames"]:
                o = sc.obstacle_states(t_ms / 1000.0)[0]
                if not side_clip(np.asarray(o.center_m) - lens, o.radius_m, cfg):
                    continue
                n += 1
                seen += any(b[7] == 1 and geom.measure_clipped(_B(b), cls, cfg["CLIP_EDGE_SIGMA_PX"], cfg["CLIP_MIN_W_PX"],
                                                               cfg["CLIP_MIN_H_PX"], cfg["BORDER_PX"]) is not None for b in blobs)
        out.append({"range_m": r, "frames": n, "detection_rate": seen / n if n else float("nan")})
    return out


def detection_vs_range(ranges=RANGES, frames=60, seed=3):
    """Per frame: a blob of the sphere's class, measurable (not truncated), while the sphere
    is wholly in view; the sphere sweeps the middle of the view."""
    from hil.camera import replay
    from hil.camera.runner import SCRIPT_DIR, load_config
    from hil.openmv.board import Board
    cfg = load_config(SCRIPT_DIR)
    geom = Board(lambda t: None).load_module(SCRIPT_DIR, "camgeom").Pinhole(cfg["WIDTH"], cfg["HEIGHT"], cfg["HFOV_DEG"])
    out = []
    for r in ranges:
        doc = replay.record(_scene(r, seed_offset=0.2), frames, seed=seed)
        seen = 0
        for _, _, blobs in doc["frames"]:
            ok = [b for b in blobs if b[7] == 1 and not geom.truncated(_B(b), cfg["BORDER_PX"])]
            seen += bool(ok)
        out.append({"range_m": r, "frames": frames, "detection_rate": seen / frames})
    return out


def cost_per_frame(frames=60):
    from hil.camera import replay
    from hil.camera.render import Renderer
    from hil.camera.runner import SCRIPT_DIR, find_blobs, lens_pose, load_config
    from hil.camera.scene import Obstacle, Scene
    from hil.openmv import image
    cfg = load_config(SCRIPT_DIR)
    sc = Scene(robot_start_m=(0.0, 0.0, 0.2), obstacles=(
        Obstacle("sphere", (1.5, -0.3, 0.2), 0.125, velocity_mps=(0, 0.1, 0), color_rgb=RED),
        Obstacle("cylinder", (2.0, 0.5, 0.5), 0.10, color_rgb=(40, 200, 60)),
        Obstacle("hemisphere", (1.2, -0.6, 0.3), 0.15, color_rgb=(230, 220, 40))))
    rend = Renderer(sc, seed=1)
    o, R = lens_pose(sc.robot_pose(), cfg["LENS_OFFSET_B"])
    imgs = [image.Image.from_array(rend.render(o, R, sc.obstacle_states(2 + k / 20))) for k in range(frames)]
    t0 = time.perf_counter()
    for img in imgs:
        img._lab = None
        find_blobs(img, cfg)
    fb_ms = (time.perf_counter() - t0) / frames * 1000
    doc = replay.record(sc, frames, seed=1, robot=lambda t: (0.05 * t, 0, 0.2, 0, 0, math.radians(3) * t))
    with tempfile.TemporaryDirectory() as tmp:
        path = replay.write_inputs(doc, Path(tmp) / "in.json")
        cpy = replay.replay_cpython(path)
        why = replay.wasm_available()
        mpy = None if why else replay.replay_micropython(path)
    link_bytes = sum(len(b) for b in cpy.out) / len(cpy.out)
    res = {"frames": frames, "obstacles": 3, "link_bytes_per_frame": link_bytes,
           "find_blobs_cpython_emulated_ms": fb_ms,
           "track_pack_cpython_ms": cpy.cost_us / cpy.frames / 1000,
           "track_pack_micropython_wasm_ms": None if mpy is None else mpy.cost_us / mpy.frames / 1000,
           "same_bytes_cpython_micropython": None if mpy is None else cpy.out == mpy.out}
    res["h7"] = h7_estimate(res["track_pack_micropython_wasm_ms"], link_bytes)
    return res


def cost_near_cut(frames=40):
    """Track + pack per frame with a near sphere at the edge of the view (the fit,
    camgeom.measure_cut, in every frame): 0.75 m from the lens at 47 deg right and 0.15 m
    above it, coming at the lens at 0.1 m/s (tests/test_camera_cut.py's pipeline case), under
    CPython and the WebAssembly MicroPython, and the H7 estimate of that part."""
    from hil.camera import replay
    from hil.camera.runner import lens_view
    sc, _ = lens_view(0.75, 47.0, dz=-0.15, speed=0.1, color=RED)
    doc = replay.record(sc, frames, seed=2)
    with tempfile.TemporaryDirectory() as tmp:
        path = replay.write_inputs(doc, Path(tmp) / "near.json")
        cpy = replay.replay_cpython(path)
        why = replay.wasm_available()
        mpy = None if why else replay.replay_micropython(path)
    wasm_ms = None if mpy is None else mpy.cost_us / mpy.frames / 1000
    return {"frames": frames, "track_pack_cpython_ms": cpy.cost_us / cpy.frames / 1000,
            "track_pack_micropython_wasm_ms": wasm_ms,
            "h7_track_pack_ms_range": None if wasm_ms is None else [wasm_ms * k for k in H7_PER_WASM]}


def h7_estimate(wasm_ms, link_bytes=0.0):
    """Frame rate of main.py on the H7 at 480 MHz, as an estimate (not a measurement).
    find_blobs: OpenMV's forum figure (3 ms, QQVGA grayscale, one threshold, 216 MHz M7) is
    ~34 cycles per pixel; QVGA RGB565 with 3 thresholds at x_stride 2 scans half the pixels
    per threshold, each through the LAB table: 3 x 76800 / 2 x 34 cycles at 480 MHz (the same
    Cortex-M7 core). Track + pack: the WebAssembly time on this PC times a factor for the
    H7's MicroPython (assumed 6..15). The UART write (blocking, 25000 bytes/s at 250000 8N1)
    of the frame's bytes. Capped by the sensor's 75 fps."""
    cyc_px = FORUM_FIND_BLOBS_MS * 1e-3 * FORUM_HZ / FORUM_PIXELS
    fb_ms = 3 * (320 * 240 / 2) * cyc_px / H7_HZ * 1000
    link_ms = link_bytes / 25000.0 * 1000.0
    out = {"find_blobs_ms": fb_ms, "cycles_per_pixel": cyc_px, "uart_write_ms": link_ms}
    if wasm_ms is not None:
        lo, hi = (wasm_ms * k for k in H7_PER_WASM)
        out["track_pack_ms_range"] = [lo, hi]
        out["fps_range"] = [min(SENSOR_MAX_FPS, 1000 / (fb_ms + hi + link_ms)),
                            min(SENSOR_MAX_FPS, 1000 / (fb_ms + lo + link_ms))]
    return out


def render_speed(frames=100):
    from hil.camera.runner import SCRIPT_DIR, CameraRunner
    from hil.camera.scene import Obstacle, Scene
    sc = Scene(robot_start_m=(0.0, 0.0, 0.2), obstacles=(
        Obstacle("sphere", (1.5, -0.3, 0.2), 0.125, velocity_mps=(0, 0.1, 0), color_rgb=RED),
        Obstacle("cylinder", (2.0, 0.5, 0.5), 0.10, color_rgb=(40, 200, 60)),
        Obstacle("hemisphere", (1.2, -0.6, 0.3), 0.15, color_rgb=(230, 220, 40))))
    res = {}
    for name, robot in (("still", lambda t: sc.robot_pose()),
                        ("moving", lambda t: (0.1 * t, 0.0, 0.2, 0.0, 0.0, math.radians(5) * t))):
        cam = CameraRunner(SCRIPT_DIR, sc, seed=1)
        try:
            for k in range(1, 41):  # the 2 s settle, not timed
                cam.advance(k * 0.05, robot(k * 0.05), sc.obstacle_states(k * 0.05))
            t0 = time.perf_counter()
            for k in range(41, 41 + frames):
                t = k * 0.05
                cam.advance(t, robot(t), sc.obstacle_states(t))
                cam.to_autopilot()
            res[f"{name}_fps"] = frames / (time.perf_counter() - t0)
        finally:
            cam.close()
    return res


def model_table(rows, det, clip_rows, clip_det):
    ok = [r for r in rows if r.get("n")]
    rates = {d["range_m"]: d["detection_rate"] for d in det}
    ranges = [r["range_m"] for r in ok]
    cok = [r for r in clip_rows if r.get("n")]
    crates = {d["range_m"]: d["detection_rate"] for d in clip_det if d["frames"]}
    cx = [r["range_m"] for r in cok]

    def clip(key, f=None):  # on the whole view's ranges (held at the ends)
        f = f or (lambda r: r[key])
        return [float(np.interp(x, cx, [f(r) for r in cok])) for x in ranges]

    return {
        "about": "Camera error statistics measured on the render path by bench/camera.py (a red "
                 "sphere crossing at 0.1 m/s, reports after 1 s of tracking; clipped_*: the "
                 "sphere cut by the left or right border, approaching at 0.05 m/s, measured by "
                 "camgeom.measure_clipped); read by hil/camera/model.py for camera = \"model\".",
        "command": "python -m bench.camera --out build/bench/camera --table hil/camera/model_table.json",
        "ranges_m": [r["range_m"] for r in ok],
        "p_detect": [rates.get(r["range_m"], 1.0) for r in ok],
        "range_bias_rel": [r["range_bias_rel"] for r in ok],
        "range_sigma_rel": [r["range_sigma_rel"] for r in ok],
        "bearing_sigma_deg": [math.hypot(r["bearing_bias_deg"], r["bearing_sigma_deg"]) for r in ok],
        "velocity_sigma_mps": [r["velocity_rms_mps"] / math.sqrt(3) for r in ok],
        "sigma_pos_reported_m": [r["sigma_pos_reported_m"] for r in ok],
        "sigma_vel_reported_mps": [r["sigma_vel_reported_mps"] for r in ok],
        "clipped_p_detect": [float(np.interp(x, sorted(crates), [crates[k] for k in sorted(crates)])) for x in ranges],
        "clipped_range_bias_rel": clip("range_bias_rel"),
        "clipped_range_sigma_rel": clip("range_sigma_rel"),
        "clipped_bearing_sigma_deg": clip("", lambda r: math.hypot(r["bearing_bias_deg"], r["bearing_sigma_deg"])),
        "clipped_velocity_sigma_mps": clip("", lambda r: r["velocity_rms_mps"] / math.sqrt(3)),
        "clipped_sigma_pos_reported_m": clip("sigma_pos_reported_m"),
        "clipped_sigma_vel_reported_mps": clip("sigma_vel_reported_mps"),
    }


def plot(rows, det, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ok = [r for r in rows if r.get("n")]
    x = [r["range_m"] for r in ok]
    fig, ax = plt.subplots(2, 2, figsize=(10, 7))
    ax[0, 0].errorbar(x, [100 * r["range_bias_rel"] for r in ok], yerr=[100 * r["range_sigma_rel"] for r in ok], marker="o")
    ax[0, 0].axhline(10, ls="--", c="r"); ax[0, 0].axhline(-10, ls="--", c="r")
    ax[0, 0].set_ylabel("range error, % (bias +- 1 sigma)")
    ax[0, 1].errorbar(x, [r["bearing_bias_deg"] for r in ok], yerr=[r["bearing_sigma_deg"] for r in ok], marker="o")
    ax[0, 1].axhline(2, ls="--", c="r"); ax[0, 1].axhline(-2, ls="--", c="r")
    ax[0, 1].set_ylabel("bearing error, deg")
    ax[1, 0].plot(x, [r["velocity_rms_mps"] for r in ok], marker="o", label="actual (rms)")
    ax[1, 0].plot(x, [r["sigma_vel_reported_mps"] for r in ok], marker="x", label="reported sigma_vel")
    ax[1, 0].axhline(0.03, ls="--", c="r")
    ax[1, 0].set_ylabel("velocity error, m/s"); ax[1, 0].legend()
    ax[1, 1].plot([d["range_m"] for d in det], [d["detection_rate"] for d in det], marker="o")
    ax[1, 1].set_ylim(0, 1.05); ax[1, 1].set_ylabel("detection rate")
    for a in ax.ravel():
        a.set_xlabel("range, m"); a.grid(True, alpha=0.3)
    fig.suptitle("SUR IV camera on the render path: sphere r=0.125 m at 0.1 m/s, after 1 s of tracking")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def run(out: Path, table: Path | None = None, quick: bool = False) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    ranges = (0.5, 1.5, 2.5) if quick else RANGES
    seeds = (1,) if quick else (1, 2)
    rows = errors_vs_range(ranges, seeds)
    det = detection_vs_range(ranges, frames=30 if quick else 60)
    clip_rows = errors_clipped_vs_range(ranges, seeds)
    clip_det = detection_clipped_vs_range(ranges, frames=20 if quick else 40)
    res = {"errors_vs_range": rows, "detection_vs_range": det,
           "clipped_errors_vs_range": clip_rows, "clipped_detection_vs_range": clip_det,
           "cost": cost_per_frame(30 if quick else 60), "cost_near_cut": cost_near_cut(20 if quick else 40),
           "render": render_speed(40 if quick else 100)}
    at2 = [r for r in rows if r["range_m"] == 2.0 and r.get("n")]
    if at2:
        r = at2[0]
        res["goal_2m"] = {"range_rms_rel": r["range_rms_rel"], "range_ok": r["range_rms_rel"] <= 0.10,
                          "bearing_rms_deg": r["bearing_rms_deg"], "bearing_ok": r["bearing_rms_deg"] <= 2.0,
                          "velocity_rms_mps": r["velocity_rms_mps"], "velocity_ok": r["velocity_rms_mps"] <= 0.03}
    plot(rows, det, out / "camera_errors.png")
    (out / "camera.json").write_text(json.dumps(res, indent=2))
    if table is not None:
        table.write_text(json.dumps(model_table(rows, det, clip_rows, clip_det), indent=2) + "\n")
    return res


def summary(res: dict) -> str:
    lines = ["range m   n  range err % (bias, sd)  bearing deg (bias, sd)  vel rms m/s  sigma_vel  dyn  detect"]
    det = {d["range_m"]: d["detection_rate"] for d in res["detection_vs_range"]}
    for r in res["errors_vs_range"]:
        if not r.get("n"):
            lines.append(f"{r['range_m']:6.2f}  none")
            continue
        lines.append(f"{r['range_m']:6.2f} {r['n']:4d}  {100 * r['range_bias_rel']:+6.2f} {100 * r['range_sigma_rel']:5.2f}"
                     f"            {r['bearing_bias_deg']:+6.2f} {r['bearing_sigma_deg']:5.2f}"
                     f"            {r['velocity_rms_mps']:.4f}      {r['sigma_vel_reported_mps']:.4f}   {r['dynamic_fraction']:.2f}"
                     f"  {det.get(r['range_m'], float('nan')):.2f}")
    cdet = {d["range_m"]: d["detection_rate"] for d in res.get("clipped_detection_vs_range", [])}
    if res.get("clipped_errors_vs_range"):
        lines.append("clipped at the side (window deg from the lens)   n  range err % (bias, sd)  bearing deg (bias, sd)"
                     "  vel rms m/s  sigma_pos  detect")
    for r in res.get("clipped_errors_vs_range", []):
        if not r.get("n"):
            lines.append(f"{r['range_m']:6.2f}  none")
            continue
        lines.append(f"{r['range_m']:6.2f} ({r['window_deg'][0]:.1f}..{r['window_deg'][1]:.1f})"
                     f"                      {r['n']:4d}  {100 * r['range_bias_rel']:+6.2f} {100 * r['range_sigma_rel']:5.2f}"
                     f"            {r['bearing_bias_deg']:+6.2f} {r['bearing_sigma_deg']:5.2f}"
                     f"            {r['velocity_rms_mps']:.4f}      {r['sigma_pos_reported_m']:.4f}"
                     f"  {cdet.get(r['range_m'], float('nan')):.2f}")
    g = res.get("goal_2m")
    if g:
        lines.append(f"goal at 2 m: range {100 * g['range_rms_rel']:.2f} % (<= 10), bearing {g['bearing_rms_deg']:.2f} deg (<= 2), "
                     f"velocity {g['velocity_rms_mps']:.4f} m/s (<= 0.03): "
                     + ("met" if g["range_ok"] and g["bearing_ok"] and g["velocity_ok"] else "NOT met"))
    c = res["cost"]
    lines.append(f"per frame ({c['obstacles']} obstacles): find_blobs emulated {c['find_blobs_cpython_emulated_ms']:.2f} ms, "
                 f"track+pack CPython {c['track_pack_cpython_ms']:.3f} ms, MicroPython wasm "
                 + (f"{c['track_pack_micropython_wasm_ms']:.3f} ms" if c["track_pack_micropython_wasm_ms"] is not None else "n/a"))
    h = c["h7"]
    if "fps_range" in h:
        lines.append(f"H7 estimate: find_blobs {h['find_blobs_ms']:.1f} ms + track/pack {h['track_pack_ms_range'][0]:.1f}..{h['track_pack_ms_range'][1]:.1f} ms"
                     f" + UART write {h['uart_write_ms']:.1f} ms ({c['link_bytes_per_frame']:.0f} B)"
                     f" -> {h['fps_range'][0]:.0f}..{h['fps_range'][1]:.0f} fps (sensor cap {SENSOR_MAX_FPS:.0f})")
    n = res.get("cost_near_cut")
    if n:
        lines.append(f"with a near sphere cut by the frame (fitted every frame): track+pack CPython {n['track_pack_cpython_ms']:.3f} ms"
                     + (f", MicroPython wasm {n['track_pack_micropython_wasm_ms']:.3f} ms, H7 estimate"
                        f" {n['h7_track_pack_ms_range'][0]:.1f}..{n['h7_track_pack_ms_range'][1]:.1f} ms"
                        if n["track_pack_micropython_wasm_ms"] is not None else ""))
    rs = res["render"]
    lines.append(f"render + emulation + main.py (QVGA, 3 obstacles): still robot {rs['still_fps']:.0f} fps, moving robot {rs['moving_fps']:.0f} fps")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "build" / "bench" / "camera")
    ap.add_argument("--table", type=Path, help="write the camera model's table here")
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args(argv)
    res = run(a.out, a.table, a.quick)
    print(summary(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
