"""Rendered views of one obstacle near the edge of the camera's view, shared by the camera
tests (tests/test_camera_clipped.py, tests/test_camera_cut.py): a still, level robot, the
obstacle at a range and bearing from the lens, and the blobs main.py's find_blobs gives."""

from __future__ import annotations

import math

import numpy as np

from hil.camera.render import Renderer
from hil.camera.runner import SCRIPT_DIR, find_blobs, lens_pose, load_config
from hil.camera.scene import Obstacle, Scene
from hil.openmv import image
from hil.openmv.board import Board

RED = (220, 40, 40)
YELLOW = (230, 220, 40)
CFG = load_config(SCRIPT_DIR)
CAMGEOM = Board(lambda t: None).load_module(SCRIPT_DIR, "camgeom")
GEOM = CAMGEOM.Pinhole(CFG["WIDTH"], CFG["HEIGHT"], CFG["HFOV_DEG"])
SPHERE = CFG["CLASSES"][0]
ROBOT = (0.0, 0.0, 0.5)
LENS = np.asarray(CFG["LENS_OFFSET_B"], dtype=float)   # the robot is level, yaw 0


def scene(range_m, bearing_deg, dz=0.0, shape="sphere", radius=0.125, color=RED, speed=0.0):
    """A still robot at 0.5 m depth and one obstacle ``range_m`` from the lens at
    ``bearing_deg`` (right positive), ``dz`` below the lens, approaching it at ``speed``; a
    pool large enough to hold it."""
    b = math.radians(bearing_deg)
    u = np.array([math.cos(b), math.sin(b), 0.0])
    rel = range_m * u + np.array([0.0, 0.0, dz])
    c = np.asarray(ROBOT) + LENS + rel
    sc = Scene(pool_size_m=(6.0, 8.0, 1.2), start_from_corner_m=(1.0, 4.0), robot_start_m=ROBOT,
               obstacles=(Obstacle(shape, tuple(c), radius, velocity_mps=tuple(-speed * u), color_rgb=color),))
    return sc, rel


def blobs(sc, seed=1, code=1):
    rend = Renderer(sc, seed=seed)
    o, R = lens_pose(sc.robot_pose(), CFG["LENS_OFFSET_B"])
    img = image.Image.from_array(rend.render(o, R, sc.obstacle_states(0.0)))
    return [b for b in find_blobs(img, CFG) if b.code() == code]
