"""Rendered views of one obstacle near the edge of the camera's view, shared by the camera
tests (tests/test_camera_clipped.py, tests/test_camera_cut.py): a still, level robot, the
obstacle at a range and bearing from the lens, and the blobs main.py's find_blobs gives."""

from __future__ import annotations

import numpy as np

from hil.camera.render import Renderer
from hil.camera.runner import SCRIPT_DIR, find_blobs, lens_pose, load_config
from hil.camera.runner import lens_view as scene  # noqa: F401 (the tests' scene)
from hil.openmv import image
from hil.openmv.board import Board

RED = (220, 40, 40)
YELLOW = (230, 220, 40)
CFG = load_config(SCRIPT_DIR)
CAMGEOM = Board(lambda t: None).load_module(SCRIPT_DIR, "camgeom")
GEOM = CAMGEOM.Pinhole(CFG["WIDTH"], CFG["HEIGHT"], CFG["HFOV_DEG"])
SPHERE = CFG["CLASSES"][0]
LENS = np.asarray(CFG["LENS_OFFSET_B"], dtype=float)   # the robot is level, yaw 0


def blobs(sc, seed=1, code=1):
    rend = Renderer(sc, seed=seed)
    o, R = lens_pose(sc.robot_pose(), CFG["LENS_OFFSET_B"])
    img = image.Image.from_array(rend.render(o, R, sc.obstacle_states(0.0)))
    return [b for b in find_blobs(img, CFG) if b.code() == code]
