"""The camera in the closed loop: ``main.py`` under the OpenMV emulation, in lock-step with
the simulator's clock (or, with ``camera_mode="model"``, the statistical camera model).

    cam = CameraRunner(REPO / "firmware/openmv", scene, camera_mode="render", seed=1)
    cam.advance(t_s, (x, y, z, roll, pitch, yaw), scene.obstacle_states(t_s))
    robot.feed_camera_uart(cam.to_autopilot())
    cam.from_autopilot(robot_bytes_for_the_camera)
    ...
    cam.close()

``advance`` runs the camera until its clock reaches ``t_s``: every frame it takes in
between is rendered at the frame's own time, the robot pose and the obstacle centres being
interpolated linearly between the previous ``advance`` and this one (the first call holds
its values from time 0). ``time.ticks_ms()`` in the script is this simulated time; the
script's processing takes no simulated time. Deterministic for a seed; no wall-clock waits.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from hil.openmv.board import Board

from .render import Renderer, rot_zyx
from .scene import Obstacle, ObstacleState, Scene

REPO = Path(__file__).resolve().parents[2]
SCRIPT_DIR = REPO / "firmware" / "openmv"


def find_blobs(img, cfg: dict):
    """The blobs main.py finds in ``img``: its find_blobs arguments from ``cfg`` (load_config),
    blobs of one class merged."""
    return img.find_blobs([c["lab"] for c in cfg["CLASSES"]], x_stride=cfg["X_STRIDE"], y_stride=cfg["Y_STRIDE"],
                          pixels_threshold=cfg["PIXELS_THRESHOLD"], area_threshold=cfg["AREA_THRESHOLD"],
                          merge=True, margin=cfg["MERGE_MARGIN"], merge_cb=lambda a, b: a.code() == b.code())


def lens_view(range_m, bearing_deg, dz=0.0, shape="sphere", radius=0.125, color=(220, 40, 40), speed=0.0):
    """A still, level robot at 0.5 m depth and one obstacle ``range_m`` from its lens
    (config.LENS_OFFSET_B) at ``bearing_deg`` (right positive), ``dz`` below the lens, coming
    at the lens at ``speed``, in a pool large enough to hold it: (scene, the obstacle's
    centre relative to the lens). The camera tests' and bench's views near the edge."""
    lens = np.asarray(load_config(SCRIPT_DIR)["LENS_OFFSET_B"], dtype=float)
    b = math.radians(bearing_deg)
    u = np.array([math.cos(b), math.sin(b), 0.0])
    rel = range_m * u + np.array([0.0, 0.0, dz])
    c = np.array([0.0, 0.0, 0.5]) + lens + rel
    sc = Scene(pool_size_m=(6.0, 8.0, 1.2), start_from_corner_m=(1.0, 4.0), robot_start_m=(0.0, 0.0, 0.5),
               obstacles=(Obstacle(shape, tuple(c), radius, velocity_mps=tuple(-speed * u), color_rgb=color),))
    return sc, rel


def load_config(script_dir) -> dict:
    """The camera's config.py as a dict (plain Python, executed in isolation)."""
    path = Path(script_dir) / "config.py"
    ns: dict = {}
    exec(compile(path.read_text(), str(path), "exec"), ns)
    return ns


def _lerp_pose(a, b, s):
    out = [a[k] + s * (b[k] - a[k]) for k in range(3)]
    for k in range(3, 6):
        d = math.remainder(b[k] - a[k], 2 * math.pi)
        out.append(a[k] + s * d)
    return tuple(out)


def _lerp_obstacles(a, b, s):
    prev = {o.id: o for o in a}
    out = []
    for o in b:
        p = prev.get(o.id)
        if p is None:
            out.append(o)
            continue
        c = tuple(p.center_m[k] + s * (o.center_m[k] - p.center_m[k]) for k in range(3))
        out.append(dataclasses.replace(o, center_m=c))
    return out


def lens_pose(pose, lens_b):
    """(lens position in W, R_WB) of a robot pose (x, y, z, roll, pitch, yaw)."""
    R = rot_zyx(pose[3], pose[4], pose[5])
    return np.asarray(pose[:3], dtype=np.float64) + R @ np.asarray(lens_b, dtype=np.float64), R


class CameraRunner:
    """One camera. ``camera_mode`` "render" runs ``script_dir/main.py`` on rendered frames;
    "model" draws reports from ``hil/camera/model_table.json`` (see :mod:`.model`)."""

    def __init__(self, script_dir=SCRIPT_DIR, scene: Scene | None = None, camera_mode: str = "render",
                 seed: int = 0, stdout=None):
        self.script_dir = Path(script_dir)
        self.scene = scene or Scene()
        self.mode = camera_mode
        self.cfg = load_config(self.script_dir)
        self.lens_b = np.asarray(self.cfg["LENS_OFFSET_B"], dtype=np.float64)
        self._prev = None   # (t, pose, obstacles)
        self._cur = None
        self.log: list[str] = []
        if camera_mode == "render":
            self.renderer = Renderer(self.scene, seed=seed)
            self.board = Board(self._frame, fps=self.scene.camera.fps,
                               stdout=stdout or self.log.append)
            self.board.start(self.script_dir / "main.py")
            self.model = None
        elif camera_mode == "model":
            from .model import CameraModel
            self.board = None
            self.model = CameraModel(self.scene, self.cfg, seed=seed, script_dir=self.script_dir)
        else:
            raise ValueError(f"camera_mode must be 'render' or 'model', not {camera_mode!r}")

    # ------------------------------------------------------------ world at a frame time
    def world_at(self, t_s: float):
        """(robot pose, obstacle states) at t_s, interpolated between the advance() calls."""
        if self._cur is None:
            return self.scene.robot_pose(), self.scene.obstacle_states(t_s)
        t1, p1, o1 = self._cur
        if self._prev is None or t_s >= t1:
            return p1, o1
        t0, p0, o0 = self._prev
        s = 0.0 if t1 <= t0 else max(0.0, (t_s - t0) / (t1 - t0))
        return _lerp_pose(p0, p1, s), _lerp_obstacles(o0, o1, s)

    def _frame(self, t_s: float) -> np.ndarray:
        pose, obs = self.world_at(t_s)
        o, R = lens_pose(pose, self.lens_b)
        return self.renderer.render(o, R, obs)

    # ------------------------------------------------------------ the interface
    def advance(self, t_s: float, robot_pose_w, obstacles_truth) -> None:
        """Run the camera until its clock reaches t_s. ``robot_pose_w`` = (x, y, z, roll,
        pitch, yaw) of the robot's centre in W (m, rad); ``obstacles_truth``: the
        :class:`~hil.camera.scene.ObstacleState` list at t_s."""
        pose = tuple(float(v) for v in robot_pose_w)
        obs = list(obstacles_truth)
        if not all(isinstance(o, ObstacleState) for o in obs):
            raise TypeError("obstacles_truth must be ObstacleState values (Scene.obstacle_states)")
        if self._cur is None:
            self._cur = (0.0, pose, obs)
        self._prev = self._cur
        self._cur = (float(t_s), pose, obs)
        if self.board is not None:
            self.board.run_until(t_s)
        else:
            self.model.advance(t_s, self.world_at)

    def to_autopilot(self) -> bytes:
        """The UART bytes the camera sent since the last call."""
        if self.board is not None:
            data = bytes(self.board.uart_tx)
            self.board.uart_tx.clear()
            return data
        return self.model.take_output()

    def from_autopilot(self, data: bytes) -> None:
        """Bytes for the camera's UART (ATTITUDE, LOCAL_POSITION_NED); it reads them at its
        next frame."""
        if self.board is not None:
            self.board.uart_rx.extend(data)
        else:
            self.model.feed(bytes(data))

    def close(self) -> None:
        if self.board is not None:
            self.board.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
