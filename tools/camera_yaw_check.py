"""The camera scripts' velocity error for a still sphere while the robot yaws in place: the
camera (rendered frames, `main.py` under the OpenMV emulation) gets ATTITUDE and
LOCAL_POSITION_NED at a chosen rate, as the autopilot sends them, and its reports' velocity
in W (the truth is 0) is summarised. It isolates the pose stream's rate from the rest of a
closed-loop run.

    .venv/bin/python tools/camera_yaw_check.py --pose-hz 10 --amp 0.4 --omega 2.0
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from hil.camera.runner import SCRIPT_DIR, CameraRunner
from hil.camera.scene import Obstacle, Scene
from sur import dialect


def run(pose_hz: float, amp: float, omega: float, vy: float = 0.0, range_m: float = 1.5, t_end: float = 12.0):
    """(velocity error, sigma_vel) per report after the camera has settled (t > 4 s)."""
    mav = dialect.load()
    sc = Scene(robot_start_m=(0, 0, 0.3),
               obstacles=(Obstacle("sphere", (range_m, 0.0, 0.3), 0.125, color_rgb=(220, 40, 40)),))
    ap = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    rx = mav.MAVLink(None)
    rx.robust_parsing = True

    def pose(t):  # still for the camera's 2 s settle, then yawing (and moving along y)
        tt = max(0.0, t - 2.0)
        rate = amp * omega * math.cos(omega * tt) if t > 2.0 else 0.0
        return (0.0, vy * tt, 0.3, 0.0, 0.0, amp * math.sin(omega * tt)), rate

    cam = CameraRunner(SCRIPT_DIR, sc, seed=1)
    out, t, next_pose = [], 0.0, 0.0
    try:
        while t < t_end:
            t = round(t + 0.01, 4)
            p, r = pose(t)
            if t >= next_pose - 1e-9:
                next_pose += 1.0 / pose_hz
                ms = int(round(t * 1000))
                cam.from_autopilot(ap.attitude_encode(ms, 0, 0, p[5], 0, 0, r).pack(ap))
                cam.from_autopilot(ap.local_position_ned_encode(ms, p[0], p[1], p[2], 0, vy if t > 2 else 0, 0).pack(ap))
            cam.advance(t, p, sc.obstacle_states(t))
            for m in rx.parse_buffer(cam.to_autopilot()) or []:
                if m.get_type() == "SUR_OBSTACLE" and m.time_boot_ms > 4000:
                    pf, _ = pose(m.time_boot_ms / 1000)
                    c, s = math.cos(pf[5]), math.sin(pf[5])
                    out.append((math.hypot(c * m.vx - s * m.vy, s * m.vx + c * m.vy), m.sigma_vel))
    finally:
        cam.close()
    return np.array(out).reshape(-1, 2)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pose-hz", type=float, default=10.0, help="ATTITUDE / LOCAL_POSITION_NED rate (Hz)")
    ap.add_argument("--amp", type=float, default=0.4, help="yaw amplitude (rad)")
    ap.add_argument("--omega", type=float, default=2.0, help="yaw frequency (rad/s); peak rate amp x omega")
    ap.add_argument("--vy", type=float, default=0.0, help="the robot's speed along y (m/s)")
    a = ap.parse_args(argv)
    if not (a.pose_hz > 0 and a.amp >= 0 and a.omega >= 0):
        ap.error("--pose-hz must be > 0, --amp and --omega >= 0")
    r = run(a.pose_hz, a.amp, a.omega, a.vy)
    if not len(r):
        print("camera_yaw_check: the camera reported nothing", file=sys.stderr)
        return 1
    print(f"pose {a.pose_hz:g} Hz, yaw +-{a.amp:g} rad at up to {a.amp * a.omega:.2f} rad/s: {len(r)} reports, "
          f"velocity error rms {np.sqrt(np.mean(r[:, 0] ** 2)):.3f} m/s, 90 % {np.percentile(r[:, 0], 90):.3f}, "
          f"sigma_vel median {np.median(r[:, 1]):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
