"""The camera scripts on rendered scenes with ground truth: main.py under the OpenMV
emulation (CameraRunner), reports decoded by pymavlink, compared with the truth at each
report's time_boot_ms. Bounds are the issue's goals at 2 m (range <= 10 %, bearing <= 2 deg,
velocity <= 0.03 m/s after 1 s of tracking) unless a comment says otherwise."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hil.camera import measure
from hil.camera.scene import Obstacle, Scene

RED = (220, 40, 40)
GREEN = (40, 200, 60)
ROBOT = (0.0, 0.0, 0.2)
FLAG_DYNAMIC, FLAG_LOST = 1, 2


def tracked(pairs, after_s=1.0):
    """Reports of tracks older than after_s (from their first report), LOST ones excluded."""
    first = {}
    for p in pairs:
        first.setdefault(p.msg.id, p.t_s)
    return [p for p in pairs if p.t_s - first[p.msg.id] >= after_s and not p.msg.flags & FLAG_LOST]


def rms(a):
    a = np.asarray(a, dtype=float)
    return float(np.sqrt(np.mean(a * a)))


@pytest.mark.parametrize("range_m", [0.5, 1.5, 2.5])
def test_sphere_crossing_at_0_1_mps_range_bearing_size_velocity(range_m):
    # the sphere crosses the optical axis at t = 4 s, in view from about t = 2 s (the camera
    # starts detecting after its 2 s of auto-gain settling)
    sc = Scene(robot_start_m=ROBOT, obstacles=(
        Obstacle("sphere", (range_m, -0.4, 0.2), 0.125, velocity_mps=(0.0, 0.1, 0.0), color_rgb=RED),))
    pairs, _ = measure.run(sc, 6.0, seed=2)
    late = tracked(pairs)
    assert len(late) >= 30, f"only {len(late)} reports after 1 s of tracking"
    assert {p.msg.id for p in pairs} == {0}, "one obstacle, one track"
    rng_err = [p.range_error() / range_m for p in late]
    brg = [p.bearing_error_deg() for p in late]
    vel = [p.velocity_error() for p in late]
    size = [p.msg.radius - p.radius_true for p in late]
    assert rms(rng_err) <= 0.05, f"range error {rms(rng_err):.3%} rms"
    # at 0.5 m the sphere fills 40 deg off-axis: the centroid's perspective bias is ~1.5 deg
    assert rms(brg) <= (2.5 if range_m < 1 else 1.0), f"bearing error {rms(brg):.2f} deg rms"
    assert rms(vel) <= 0.03, f"velocity error {rms(vel):.4f} m/s rms"
    assert max(abs(s) for s in size) <= 0.005
    assert all(p.msg.flags & FLAG_DYNAMIC for p in late), "0.1 m/s is dynamic"
    # the reported sigmas are not smaller than the errors (1.5 x margin on the rms)
    assert np.mean([p.msg.sigma_vel for p in late]) * 1.5 >= rms(vel)


@pytest.mark.parametrize("range_m", [1.0, 2.0])
def test_static_full_depth_cylinder_position_size_and_static_flag(range_m):
    sc = Scene(robot_start_m=ROBOT, obstacles=(
        Obstacle("cylinder", (range_m, 0.3, 0.5), 0.10, color_rgb=GREEN),))
    pairs, _ = measure.run(sc, 4.5, seed=3)
    late = tracked(pairs)
    assert len(late) >= 20
    horiz = [float(np.hypot(*(p.p_b[:2] - p.p_true_b[:2]))) for p in late]
    brg = [p.bearing_error_deg() for p in late]
    assert max(horiz) <= 0.05 * range_m, f"horizontal error {max(horiz):.3f} m"
    assert rms(brg) <= 1.0
    assert max(p.velocity_error() for p in late) <= 0.02
    assert not any(p.msg.flags & FLAG_DYNAMIC for p in late), "a static cylinder is static"
    assert all(abs(p.msg.radius - 0.10) <= 0.005 for p in late)
    # the camera sees the part of the cylinder inside its vertical FOV; the half-height it
    # reports is at least the configured 0.5 m (the pool's full depth here)
    assert all(p.msg.half_height >= p.half_height_true - 1e-6 for p in late)


def test_robot_motion_is_removed_static_obstacle_seen_from_a_moving_turning_robot():
    sc = Scene(robot_start_m=ROBOT, obstacles=(Obstacle("sphere", (2.0, 0.1, 0.2), 0.125, color_rgb=RED),))

    def robot(t):  # forward at 0.1 m/s, turning at 2 deg/s
        return (0.1 * t, 0.0, 0.2, 0.0, 0.0, math.radians(2.0) * t)

    pairs, _ = measure.run(sc, 6.0, seed=4, robot=robot)
    late = tracked(pairs)
    assert len(late) >= 40
    # seen from the robot the obstacle approaches at 0.1 m/s and swings sideways at
    # 2 deg/s x 2 m; over the water it is still: the reported velocity is the water-relative one
    assert max(float(np.linalg.norm(p.v_b)) for p in late) <= 0.03
    assert not any(p.msg.flags & FLAG_DYNAMIC for p in late)
    assert max(p.position_error() for p in late) <= 0.08
    # and the same without the pose messages: the camera takes the robot as still, so the
    # obstacle seems to move (this is what the pose messages remove)
    pairs2, _ = measure.run(sc, 6.0, seed=4, robot=robot, send_pose=False)
    moving = [p for p in tracked(pairs2) if p.t_s > 4.0]
    assert moving and np.mean([abs(p.msg.vx) for p in moving]) > 0.05


def test_no_report_for_an_obstacle_outside_the_fov_until_the_robot_turns_to_it():
    obs = (Obstacle("sphere", (1.0, 1.5, 0.2), 0.125, color_rgb=RED),    # 56 deg right
           Obstacle("sphere", (-0.4, 0.0, 0.2), 0.125, color_rgb=RED))  # behind
    pairs, msgs = measure.run(Scene(robot_start_m=ROBOT, obstacles=obs), 3.5, seed=5)
    assert [m for _, m in msgs if m.get_type() == "HEARTBEAT"], "the camera is alive"
    assert pairs == []
    turned = Scene(robot_start_m=ROBOT, robot_yaw_deg=56.3, obstacles=obs)
    pairs, _ = measure.run(turned, 3.5, seed=5)
    assert pairs and {p.truth_id for p in pairs} == {0}
    assert max(p.position_error() for p in pairs) <= 0.1


def test_no_report_for_an_obstacle_hidden_behind_another():
    front = Obstacle("sphere", (1.0, 0.0, 0.2), 0.125, color_rgb=RED)
    back = Obstacle("sphere", (2.5, 0.0, 0.2), 0.125, color_rgb=RED)
    pairs, _ = measure.run(Scene(robot_start_m=ROBOT, obstacles=(front, back)), 3.5, seed=6)
    assert pairs and {p.msg.id for p in pairs} == {0}
    assert max(abs(p.range_error()) for p in pairs) <= 0.05
    assert all(abs(math.hypot(p.msg.x, p.msg.y) - 1.0) <= 0.05 for p in pairs)
    # without the front one, the back one is seen where it is
    pairs, _ = measure.run(Scene(robot_start_m=ROBOT, obstacles=(back,)), 3.5, seed=6)
    assert pairs and all(abs(math.hypot(p.msg.x, p.msg.y) - 2.5) <= 0.1 for p in pairs)


def test_track_kept_through_a_missed_frame_and_dropped_after_its_expiry():
    sc = Scene(robot_start_m=ROBOT, obstacles=(Obstacle("sphere", (1.5, 0.0, 0.2), 0.125, color_rgb=RED),))

    def hide(t):
        if abs(t - 3.0) < 1e-6 or t > 4.0 + 1e-6:  # one frame missing at 3.0 s; gone after 4.0 s
            return [0]
        return []

    pairs, msgs = measure.run(sc, 5.5, seed=7, hide=hide)
    obst = [(t, m) for t, m in msgs if m.get_type() == "SUR_OBSTACLE"]
    assert {m.id for _, m in obst} == {0}, "the same track before and after the missed frame"
    times = [round(m.time_boot_ms) for _, m in obst]
    # reported in the missed frame too (on its prediction), so no gap in the reports
    assert 3000 in times and 2950 in times and 3050 in times
    at_miss = [m for _, m in obst if m.time_boot_ms == 3000][0]
    before = [m for _, m in obst if m.time_boot_ms == 2950][0]
    assert at_miss.sigma_pos > before.sigma_pos, "coasting grows the uncertainty"
    lost = [m for _, m in obst if m.flags & FLAG_LOST]
    assert len(lost) == 1
    # last detection at 4.0 s, expiry 500 ms: dropped in the first frame after 4.5 s
    assert lost[0].time_boot_ms == 4550
    assert max(m.time_boot_ms for _, m in obst) == 4550, "nothing after the loss"
    assert abs(lost[0].x - 1.5) <= 0.05


YELLOW = (230, 220, 40)


def test_static_hemisphere_and_full_depth_cylinder_vertical_extent():
    # a hemisphere with its flat face at 0.3 m (dome down to 0.45 m) and a full-depth
    # cylinder (surface to floor, 1 m): centre and half-height of the vertical extent
    sc = Scene(robot_start_m=ROBOT, obstacles=(
        Obstacle("hemisphere", (1.5, -0.3, 0.3), 0.15, color_rgb=YELLOW),
        Obstacle("cylinder", (2.0, 0.4, 0.5), 0.10, color_rgb=GREEN)))
    pairs, _ = measure.run(sc, 4.0, seed=8)
    late = tracked(pairs)
    hemi = [p for p in late if p.truth_id == 0]
    cyl = [p for p in late if p.truth_id == 1]
    assert len(hemi) >= 15 and len(cyl) >= 15
    for p in hemi:
        # 5 % of its range: the lit flat face makes the silhouette more than a half disc
        assert p.position_error() <= 0.05 * 1.5, p.position_error()
        assert abs(p.msg.half_height - 0.075) <= 1e-6
        assert abs(p.msg.z - (0.375 - 0.2)) <= 0.03     # centre of [0.3, 0.45] from the robot at 0.2
    for p in cyl:
        assert float(np.hypot(*(p.p_b[:2] - p.p_true_b[:2]))) <= 0.06
        assert abs(p.msg.z - (0.5 - 0.2)) <= 0.05        # top rim at the surface + the configured 0.5
        assert abs(p.msg.half_height - 0.5) <= 0.05


def test_frames_between_advance_calls_see_the_world_interpolated():
    # the simulator steps at 10 Hz, the camera takes 20 frames a second: every other frame
    # is rendered between two advance() calls, at interpolated obstacle positions
    sc = Scene(robot_start_m=ROBOT, obstacles=(
        Obstacle("sphere", (1.5, -0.4, 0.2), 0.125, velocity_mps=(0.0, 0.1, 0.0), color_rgb=RED),))
    pairs, _ = measure.run(sc, 6.0, seed=9, step_s=0.1)
    late = tracked(pairs)
    assert len(late) >= 40
    assert rms([p.velocity_error() for p in late]) <= 0.01
    times = sorted({round(p.t_s * 1000) for p in late})
    assert any(t % 100 == 50 for t in times), "frames between the steps are reported"
