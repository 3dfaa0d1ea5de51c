"""What the camera needs of a scenario, as small dataclasses, and a minimal TOML loader.

:class:`Scene` can be built from the full scenario loader (``hil.scenario``) as well: it
only needs the pool, the robot's start pose, the camera settings and the obstacles.
Frames and units: SCENARIO.md (W: origin at the start, x along the pool, y across, z down).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

SHAPES = ("sphere", "hemisphere", "cylinder")


class SceneError(ValueError):
    """A scenario the camera cannot use; the message names the file and the key."""


@dataclass(frozen=True)
class CameraSpec:
    fps: float = 20.0
    hfov_deg: float = 90.0
    resolution: tuple[int, int] = (320, 240)
    velocity_sigma_mps: float = 0.0


@dataclass(frozen=True)
class Obstacle:
    shape: str = "sphere"
    position_m: tuple[float, float, float] = (1.5, 0.0, 0.2)
    radius_m: float = 0.125
    height_m: float | None = None          # cylinder only; None: surface to floor
    velocity_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    path: tuple[tuple[float, float, float, float], ...] = ()
    color_rgb: tuple[int, int, int] = (220, 40, 40)

    def position_at(self, t_s: float) -> tuple[float, float, float]:
        if self.path:
            p = self.path
            if t_s <= p[0][0]:
                return tuple(p[0][1:])
            for a, b in zip(p, p[1:]):
                if t_s <= b[0]:
                    s = (t_s - a[0]) / (b[0] - a[0]) if b[0] > a[0] else 1.0
                    return tuple(a[k] + s * (b[k] - a[k]) for k in (1, 2, 3))
            return tuple(p[-1][1:])
        return tuple(self.position_m[k] + self.velocity_mps[k] * t_s for k in range(3))

    def velocity_at(self, t_s: float, dt: float = 1e-3) -> tuple[float, float, float]:
        if not self.path:
            return tuple(self.velocity_mps)
        a, b = self.position_at(t_s - dt), self.position_at(t_s + dt)
        return tuple((b[k] - a[k]) / (2 * dt) for k in range(3))


@dataclass(frozen=True)
class ObstacleState:
    """An obstacle at one instant, as the renderer and the truth comparisons need it.
    ``center_m`` is the sphere's centre, the hemisphere's flat-face centre, or the
    cylinder's axis point at the middle of its height."""
    id: int
    shape: str
    center_m: tuple[float, float, float]
    radius_m: float
    half_height_m: float
    color_rgb: tuple[int, int, int]
    velocity_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def extent_center_m(self) -> tuple[float, float, float]:
        """The centre of the vertical extent (what SUR_OBSTACLE reports with half_height):
        the centre itself, but for a hemisphere, half_height below its flat face."""
        if self.shape == "hemisphere":
            return (self.center_m[0], self.center_m[1], self.center_m[2] + self.half_height_m)
        return self.center_m


@dataclass(frozen=True)
class Scene:
    pool_size_m: tuple[float, float, float] = (3.6, 2.6, 1.0)
    start_from_corner_m: tuple[float, float] = (0.5, 0.5)
    robot_start_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    robot_yaw_deg: float = 0.0
    camera: CameraSpec = field(default_factory=CameraSpec)
    obstacles: tuple[Obstacle, ...] = ()

    def pool_box(self) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
        """((x_min, x_max), (y_min, y_max), (z_min, z_max)) of the water in W."""
        L, Wd, D = self.pool_size_m
        cx, cy = self.start_from_corner_m
        return ((-cx, L - cx), (-cy, Wd - cy), (0.0, D))

    def obstacle_states(self, t_s: float) -> list[ObstacleState]:
        out = []
        depth = self.pool_size_m[2]
        for i, o in enumerate(self.obstacles):
            c = o.position_at(t_s)
            if o.shape == "sphere":
                half = o.radius_m
            elif o.shape == "hemisphere":
                half = o.radius_m / 2.0
            elif o.height_m is None:
                half = depth / 2.0
                c = (c[0], c[1], depth / 2.0)
            else:
                half = o.height_m / 2.0
            out.append(ObstacleState(i, o.shape, tuple(c), o.radius_m, half, o.color_rgb,
                                     o.velocity_at(t_s)))
        return out

    def robot_pose(self) -> tuple[float, float, float, float, float, float]:
        x, y, z = self.robot_start_m
        return (x, y, z, 0.0, 0.0, math.radians(self.robot_yaw_deg))


# ---------------------------------------------------------------- minimal TOML loader
def _vec(tbl, key, n, where, default):
    if key not in tbl:
        return default
    v = tbl[key]
    if not isinstance(v, list) or len(v) != n or not all(isinstance(a, (int, float)) and not isinstance(a, bool) for a in v):
        raise SceneError(f"{where}.{key}: expected a list of {n} numbers, got {v!r}")
    return tuple(float(a) for a in v)


def _num(tbl, key, where, default, lo=None, positive=False):
    if key not in tbl:
        return default
    v = tbl[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise SceneError(f"{where}.{key}: expected a number, got {v!r}")
    v = float(v)
    if positive and not v > 0:
        raise SceneError(f"{where}.{key}: must be > 0, got {v}")
    if lo is not None and v < lo:
        raise SceneError(f"{where}.{key}: must be >= {lo}, got {v}")
    return v


def scene_from_dict(doc: dict, name: str = "scenario") -> Scene:
    """The camera's part of a parsed scenario; other keys are left to the full loader."""
    pool = doc.get("pool", {})
    robot = doc.get("robot", {})
    cam = doc.get("sensors", {}).get("camera", {})
    for tbl, label in ((pool, "pool"), (robot, "robot"), (cam, "sensors.camera")):
        if not isinstance(tbl, dict):
            raise SceneError(f"{name}: [{label}] must be a table")
    size = _vec(pool, "size_m", 3, f"{name}: pool", (3.6, 2.6, 1.0))
    if min(size) <= 0:
        raise SceneError(f"{name}: pool.size_m: every size must be > 0, got {list(size)}")
    corner = _vec(pool, "start_from_corner_m", 2, f"{name}: pool", (0.5, 0.5))
    res = cam.get("resolution", [320, 240])
    if not (isinstance(res, list) and len(res) == 2 and all(isinstance(a, int) and a > 0 for a in res)):
        raise SceneError(f"{name}: sensors.camera.resolution: expected [width, height] integers, got {res!r}")
    hfov = _num(cam, "hfov_deg", f"{name}: sensors.camera", 90.0, positive=True)
    if hfov >= 180:
        raise SceneError(f"{name}: sensors.camera.hfov_deg: must be < 180, got {hfov}")
    spec = CameraSpec(fps=_num(cam, "fps", f"{name}: sensors.camera", 20.0, positive=True),
                      hfov_deg=hfov, resolution=(res[0], res[1]),
                      velocity_sigma_mps=_num(cam, "velocity_sigma_mps", f"{name}: sensors.camera", 0.0, lo=0.0))
    obs = []
    lst = doc.get("obstacle", [])
    if not isinstance(lst, list):
        raise SceneError(f"{name}: obstacle: expected [[obstacle]] tables")
    for i, o in enumerate(lst):
        where = f"{name}: obstacle.{i}"
        shape = o.get("shape", "sphere")
        if shape not in SHAPES:
            raise SceneError(f"{where}.shape: one of {', '.join(SHAPES)}, got {shape!r}")
        path = ()
        if "path" in o:
            p = o["path"]
            if not isinstance(p, list) or not p or not all(isinstance(r, list) and len(r) == 4 for r in p):
                raise SceneError(f"{where}.path: expected a list of [t_s, x, y, z] points")
            path = tuple(tuple(float(a) for a in r) for r in p)
            if any(b[0] < a[0] for a, b in zip(path, path[1:])):
                raise SceneError(f"{where}.path: times must not decrease")
            if "velocity_mps" in o:
                raise SceneError(f"{where}: give velocity_mps or path, not both")
        col = o.get("color_rgb", [220, 40, 40])
        if not (isinstance(col, list) and len(col) == 3 and all(isinstance(c, int) and 0 <= c <= 255 for c in col)):
            raise SceneError(f"{where}.color_rgb: expected three integers 0..255, got {col!r}")
        h = _num(o, "height_m", where, None, positive=True) if shape == "cylinder" else None
        obs.append(Obstacle(shape=shape, position_m=_vec(o, "position_m", 3, where, (1.5, 0.0, 0.2)),
                            radius_m=_num(o, "radius_m", where, 0.125, positive=True), height_m=h,
                            velocity_mps=_vec(o, "velocity_mps", 3, where, (0.0, 0.0, 0.0)),
                            path=path, color_rgb=tuple(col)))
    return Scene(pool_size_m=size, start_from_corner_m=corner,
                 robot_start_m=_vec(robot, "start_m", 3, f"{name}: robot", (0.0, 0.0, 0.0)),
                 robot_yaw_deg=_num(robot, "yaw_deg", f"{name}: robot", 0.0),
                 camera=spec, obstacles=tuple(obs))


def load_scene(path) -> Scene:
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise SceneError(f"{path}: no such scenario file") from None
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"{path}: not valid TOML: {e}") from None
    return scene_from_dict(doc, str(path))
