"""The renderer: the fast path (background on 2x2 blocks, obstacles inside their clipped image
boxes) against brute force, and the basic optics."""

from __future__ import annotations

import numpy as np

from hil.camera.render import WATER_RGB, Renderer, rot_zyx
from hil.camera.scene import Obstacle, Scene


def test_obstacle_boxes_miss_no_pixel_even_beside_and_behind_the_lens():
    sc = Scene(robot_start_m=(0, 0, 0.2), obstacles=(
        Obstacle("cylinder", (0.22, 0.2, 0.5), 0.10, color_rgb=(40, 200, 60)),      # beside, partly behind
        Obstacle("sphere", (0.25, -0.2, 0.3), 0.125, color_rgb=(220, 40, 40)),       # at the frame's edge
        Obstacle("hemisphere", (1.0, 0.0, 0.45), 0.15, color_rgb=(230, 220, 40)),   # in front, below
        Obstacle("sphere", (-0.3, 0.0, 0.2), 0.125, color_rgb=(220, 40, 40))))      # behind
    r = Renderer(sc, seed=1, noise=False)
    o, R = np.array([0.2, 0.0, 0.2]), rot_zyx(0.05, -0.1, 0.3)
    obs = sc.obstacle_states(0.0)
    fast = r.render_rgb(o, R, obs)
    empty = r.render_rgb(o, R, [])
    r._candidates = lambda o, R, ob: slice(None)  # every ray against every obstacle
    slow = r.render_rgb(o, R, obs)
    changed = (np.abs(slow - empty) > 1).any(axis=2)
    assert changed.sum() > 2000, "the obstacles are in the picture"
    assert np.array_equal(fast, slow)


def test_water_attenuates_red_first_and_a_far_wall_tends_to_the_water_colour():
    sc = Scene(robot_start_m=(0, 0, 0.5), obstacles=(
        Obstacle("sphere", (0.8, 0.0, 0.5), 0.125, color_rgb=(220, 40, 40)),))
    r = Renderer(sc, seed=1, noise=False)
    near = r.render_rgb((0.2, 0, 0.5), rot_zyx(0, 0, 0), sc.obstacle_states(0))[120, 160]
    far_sc = Scene(robot_start_m=(0, 0, 0.5), obstacles=(
        Obstacle("sphere", (2.8, 0.0, 0.5), 0.125, color_rgb=(220, 40, 40)),))
    far = Renderer(far_sc, seed=1, noise=False).render_rgb((0.2, 0, 0.5), rot_zyx(0, 0, 0), far_sc.obstacle_states(0))[120, 160]
    assert near[0] > far[0] + 40, (near, far)                # red lost with distance
    assert abs(far[2] - near[2]) < abs(far[0] - near[0])     # blue much less so
    assert np.all(np.abs(far - WATER_RGB) < np.abs(near - WATER_RGB))


def test_frames_are_rgb565_at_the_camera_resolution_and_noise_is_seeded():
    sc = Scene()
    a = Renderer(sc, seed=3).render((0.2, 0, 0.2), rot_zyx(0, 0, 0), [])
    b = Renderer(sc, seed=3).render((0.2, 0, 0.2), rot_zyx(0, 0, 0), [])
    c = Renderer(sc, seed=4).render((0.2, 0, 0.2), rot_zyx(0, 0, 0), [])
    assert a.shape == (240, 320) and a.dtype == np.uint16
    assert np.array_equal(a, b) and not np.array_equal(a, c)
