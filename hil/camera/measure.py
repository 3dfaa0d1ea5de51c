"""Camera reports against ground truth: the shared harness of the tests and the bench.

:func:`run` drives a :class:`~hil.camera.runner.CameraRunner` through a scene at the
camera's frame rate (optionally with a moving robot whose ATTITUDE / LOCAL_POSITION_NED the
autopilot would send at 10 Hz), decodes the camera's UART bytes with pymavlink and the
project dialect, and pairs every SUR_OBSTACLE with the truth at its ``time_boot_ms``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .render import rot_zyx
from .runner import SCRIPT_DIR, CameraRunner


@dataclass
class Paired:
    t_s: float             # the report's frame time (autopilot clock = simulation time)
    msg: object            # the decoded SUR_OBSTACLE
    truth_id: int          # nearest true obstacle
    p_true_b: np.ndarray   # its centre relative to the robot, body axes
    v_true_b: np.ndarray   # its velocity over the water, body axes
    radius_true: float
    half_height_true: float

    @property
    def p_b(self):
        m = self.msg
        return np.array([m.x, m.y, m.z])

    @property
    def v_b(self):
        m = self.msg
        return np.array([m.vx, m.vy, m.vz])

    def range_error(self):
        """Error of the horizontal distance from the robot centre, m."""
        return float(np.hypot(*self.p_b[:2]) - np.hypot(*self.p_true_b[:2]))

    def bearing_error_deg(self):
        a = math.atan2(self.p_b[1], self.p_b[0]) - math.atan2(self.p_true_b[1], self.p_true_b[0])
        return math.degrees(math.remainder(a, 2 * math.pi))

    def velocity_error(self):
        return float(np.linalg.norm(self.v_b - self.v_true_b))

    def position_error(self):
        return float(np.linalg.norm(self.p_b - self.p_true_b))


def _truth_b(scene, pose, t_s):
    R = rot_zyx(*pose[3:])
    out = []
    for o in scene.obstacle_states(t_s):
        p = R.T @ (np.asarray(o.extent_center_m()) - np.asarray(pose[:3]))
        v = R.T @ np.asarray(o.velocity_mps)
        out.append((o, p, v))
    return out


def run(scene, duration_s, seed=0, robot=None, send_pose=True, script_dir=SCRIPT_DIR,
        camera_mode="render", hide=None, dialect=None, step_s=None):
    """Run the camera for ``duration_s``. ``robot(t) -> (x, y, z, roll, pitch, yaw)`` and its
    velocity by finite difference (default: the scene's start pose, still). ``hide(t)``
    returns ids of obstacles removed from the world at t (missed frames, removal).
    Returns (pairs, messages) where messages are all decoded (t_s, msg)."""
    if dialect is None:
        from sur import dialect as _d
        dialect = _d.load()
    robot = robot or (lambda t: scene.robot_pose())
    step = step_s or 1.0 / scene.camera.fps
    mav_rx = dialect.MAVLink(None)
    mav_rx.robust_parsing = True
    ap = dialect.MAVLink(None, srcSystem=1, srcComponent=1)
    cam = CameraRunner(script_dir, scene, camera_mode=camera_mode, seed=seed)
    pairs, msgs = [], []
    next_pose_t = 0.0
    n = int(round(duration_s / step))
    try:
        for k in range(1, n + 1):
            t = k * step
            pose = robot(t)
            if send_pose:
                while next_pose_t <= t + 1e-9:
                    tp = next_pose_t
                    pp = robot(tp)
                    pn = robot(tp + 0.01)
                    ms = int(round(tp * 1000))
                    vel = [(pn[i] - pp[i]) / 0.01 for i in range(3)]
                    rates = [(pn[i] - pp[i]) / 0.01 for i in range(3, 6)]
                    cam.from_autopilot(ap.attitude_encode(ms, pp[3], pp[4], pp[5], *rates).pack(ap))
                    cam.from_autopilot(ap.local_position_ned_encode(ms, pp[0], pp[1], pp[2], *vel).pack(ap))
                    next_pose_t += 0.1
            obs = scene.obstacle_states(t)
            if hide is not None:
                gone = set(hide(t))
                obs = [o for o in obs if o.id not in gone]
            cam.advance(t, pose, obs)
            for m in mav_rx.parse_buffer(cam.to_autopilot()) or []:
                msgs.append((t, m))
                if m.get_type() != "SUR_OBSTACLE":
                    continue
                tr = m.time_boot_ms / 1000.0
                truth = _truth_b(scene, robot(tr), tr)
                if not truth:
                    continue
                p = np.array([m.x, m.y, m.z])
                o, pt, vt = min(truth, key=lambda x: float(np.linalg.norm(x[1] - p)))
                pairs.append(Paired(tr, m, o.id, pt, vt, o.radius_m, o.half_height_m))
    finally:
        cam.close()
    return pairs, msgs
