"""The scenario loader (hil.scenario) against SCENARIO.md: defaults, errors naming key and file,
overrides, and property tests (hypothesis) for round trips and bad values."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from hil import scenario as sc

SCEN_DIR = Path(__file__).resolve().parents[1] / "hil" / "scenarios"


def test_empty_file_gives_every_documented_default(tmp_path):
    s = sc.loads("", tmp_path / "x.toml")
    assert (s.sim.duration_s, s.sim.seed, s.sim.backend, s.sim.camera, s.sim.avoid) == \
        (600.0, 1, "native", "render", "timing")
    assert s.pool.size_m == (3.6, 2.6, 1.0) and s.pool.start_from_corner_m == (0.5, 0.5)
    assert s.robot.start_m == (0.0, 0.0, 0.0) and s.robot.float_depth_m == 0.05 and s.robot.yaw_deg == 0.0
    assert s.mission is None and s.obstacles == ()
    assert s.disturbance.tau_s == 2.0 and s.disturbance.force_n == (0.0, 0.0, 0.0)
    assert (s.sensors.imu.angle_sigma_deg, s.sensors.imu.rate_sigma_dps, s.sensors.imu.accel_sigma_mps2,
            s.sensors.imu.yaw_drift_dps) == (0.2, 0.5, 0.02, 0.01)
    assert s.sensors.depth.sigma_m == 0.003
    assert s.sensors.camera.resolution == (320, 240) and s.sensors.camera.hfov_deg == 90.0
    assert s.faults.hang_at_s is None
    assert s.pool_bounds_m() == ((-0.5, 3.1), (-0.5, 2.1), (0.0, 1.0))


def test_obstacle_defaults_and_path(tmp_path):
    s = sc.loads("""
[[obstacle]]
position_m = [1.5, 0.0, 0.2]
[[obstacle]]
shape = "cylinder"
path = [[0.0, 1.5, 0.0, 0.2], [20.0, 1.5, 1.0, 0.2]]
height_m = 0.6
""", tmp_path / "o.toml")
    assert s.obstacles[0].radius_m == 0.125 and s.obstacles[0].color_rgb == (220, 40, 40)
    assert s.obstacles[1].path[1] == (20.0, 1.5, 1.0, 0.2)
    assert s.obstacles[1].position_m == (1.5, 0.0, 0.2)


@pytest.mark.parametrize("text,key", [
    ("[sim]\nduraton_s = 3", "sim.duraton_s"),
    ("[sim]\nduration_s = -1.0", "sim.duration_s"),
    ("[sim]\nbackend = \"qemu\"", "sim.backend"),
    ("[sim]\nseed = 1.5", "sim.seed"),
    ("[robot]\nfloat_depth_m = 0.2", "robot.float_depth_m"),
    ("[robot]\nstart_m = [9.0, 0.0, 0.0]", "robot.start_m"),
    ("[robot]\nparams = { WP_RADIUS = \"big\" }", "robot.params.WP_RADIUS"),
    ("[mission]\n", "mission"),
    ("[mission]\nwaypoints = \"nope.waypoints\"", "mission.waypoints"),
    ("[mission]\nwaypoints = \"a\"\ntargets_m = [[1.0, 0.0, 0.0]]", "mission"),
    ("[mission]\ntargets_m = [[1.0, 0.0]]", "mission.targets_m.0"),
    ("[[obstacle]]\nposition_m = [0.0, 0.0, 0.0]\n[[obstacle]]\nposition_m = [1.0, 0, 0]\nvelocity_mps = [0, \"x\", 0]",
     "obstacle.1.velocity_mps"),
    ("[[obstacle]]\nshape = \"cube\"\nposition_m = [0.0, 0.0, 0.0]", "obstacle.0.shape"),
    ("[[obstacle]]\nradius_m = 0.1", "obstacle.0.position_m"),
    ("[[obstacle]]\npath = [[1.0, 0, 0, 0], [0.5, 1, 1, 1]]", "obstacle.0.path.1"),
    ("[sensors.imu]\nbaud = 12345", "sensors.imu.baud"),
    ("[sensors]\nlidar = {}", "sensors.lidar"),
    ("[faults]\nhang_at_s = -3.0", "faults.hang_at_s"),
    ("[weather]\nrain = true", "weather"),
])
def test_bad_values_name_the_key_and_the_file(tmp_path, text, key):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(sc.ScenarioError) as e:
        sc.load(f)
    assert e.value.key == key
    assert e.value.file == str(f)
    assert str(f) in str(e.value) and key in str(e.value)


def test_missing_file_is_a_scenario_error(tmp_path):
    with pytest.raises(sc.ScenarioError, match="no such file"):
        sc.load(tmp_path / "absent.toml")


def test_a_malformed_waypoints_file_names_the_key(tmp_path):
    (tmp_path / "m.waypoints").write_text("QGC WPL 110\n0\t0\t1\t16\n")
    f = tmp_path / "s.toml"
    f.write_text('[mission]\nwaypoints = "m.waypoints"\n')
    with pytest.raises(sc.ScenarioError) as e:
        sc.load(f)
    assert e.value.key == "mission.waypoints" and "12 fields" in str(e.value)


def test_waypoints_path_is_relative_to_the_scenario(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "m.waypoints").write_text("QGC WPL 110\n")
    f = tmp_path / "sub" / "s.toml"
    f.write_text('[mission]\nwaypoints = "m.waypoints"\n')
    assert sc.load(f).mission.waypoints == tmp_path / "sub" / "m.waypoints"


def test_overrides_apply_before_validation(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text("[[obstacle]]\nposition_m = [1.0, 0.0, 0.2]\n")
    s = sc.load(f, ["obstacle.0.velocity_mps=[0,0.1,0]", 'sim.avoid="none"', "robot.params.WP_RADIUS=0.3",
                    "disturbance.current_mps=[0.01, 0, 0]"])
    assert s.obstacles[0].velocity_mps == (0.0, 0.1, 0.0)
    assert s.sim.avoid == "none" and s.robot.params == {"WP_RADIUS": 0.3}
    assert s.disturbance.current_mps == (0.01, 0.0, 0.0)
    with pytest.raises(sc.ScenarioError) as e:
        sc.load(f, ["obstacle.1.velocity_mps=[0,0.1,0]"])
    assert e.value.key == "obstacle.1.velocity_mps"
    with pytest.raises(sc.ScenarioError) as e:
        sc.load(f, ["sim.avoid=none"])     # not TOML: a bare word
    assert e.value.key == "sim.avoid"
    with pytest.raises(sc.ScenarioError) as e:
        sc.load(f, ["sim.avoid=\"sometimes\""])
    assert e.value.key == "sim.avoid" and e.value.file == str(f)


def test_shipped_scenarios_load_and_stay_in_the_work_volume():
    files = sorted(SCEN_DIR.glob("*.toml"))
    assert len(files) >= 4
    for f in files:
        s = sc.load(f)
        pts = list(s.mission.targets_m or [])
        if s.mission.waypoints is not None:
            from sur import wpl
            pts = [(it.x, it.y, it.z) for it in wpl.read(s.mission.waypoints)]
        assert pts, f
        for x, y, z in pts:
            assert 0.0 <= x <= 3.0 and 0.0 <= y <= 2.0 and 0.0 <= z <= 0.6, (f, x, y, z)


# ---------------------------------------------------------------------- property tests
finite = st.floats(allow_nan=False, allow_infinity=False)
vec3 = st.tuples(*[st.floats(-1.0, 1.0, allow_nan=False)] * 3)


@st.composite
def scenarios(draw):
    sim = sc.Sim(duration_s=draw(st.floats(0.5, 1e4)), seed=draw(st.integers(0, 2**32 - 1)),
                 backend=draw(st.sampled_from(["native", "avr"])), camera=draw(st.sampled_from(["render", "model", "off"])),
                 avoid=draw(st.sampled_from(["timing", "immediate", "none"])), step_s=draw(st.sampled_from([0.001, 0.002])))
    robot = sc.Robot(start_m=(draw(st.floats(0, 2.5)), draw(st.floats(0, 1.5)), 0.1),
                     yaw_deg=draw(st.floats(-180, 180)), float_depth_m=draw(st.floats(-0.1, 0.1)),
                     params=draw(st.dictionaries(st.from_regex(r"[A-Z][A-Z_]{0,15}", fullmatch=True),
                                                 st.floats(-100, 100), max_size=3)))
    mission = draw(st.one_of(st.none(), st.builds(lambda t: sc.Mission(targets_m=tuple(t)),
                                                  st.lists(st.tuples(*[st.floats(0, 2)] * 3), min_size=1, max_size=4))))
    obs = []
    for _ in range(draw(st.integers(0, 3))):
        shape = draw(st.sampled_from(["sphere", "hemisphere", "cylinder"]))
        if draw(st.booleans()):
            t = sorted(set(draw(st.lists(st.floats(0, 100), min_size=2, max_size=4, unique=True))))
            if len(t) < 2:
                t = [0.0, 1.0]
            path = tuple((ti,) + draw(vec3) for ti in t)
            obs.append(sc.Obstacle(shape=shape, position_m=path[0][1:], path=path,
                                   radius_m=draw(st.floats(0.01, 1)),
                                   height_m=draw(st.one_of(st.none(), st.floats(0.1, 1))) if shape == "cylinder" else None))
        else:
            obs.append(sc.Obstacle(shape=shape, position_m=draw(vec3), velocity_mps=draw(vec3),
                                   color_rgb=draw(st.tuples(*[st.integers(0, 255)] * 3))))
    dist = sc.Disturbance(current_mps=draw(vec3), force_n=draw(vec3), force_sigma_n=draw(st.floats(0, 2)),
                          tau_s=draw(st.floats(0.1, 10)))
    imu = sc.Imu(baud=draw(st.sampled_from(sc.JY901_BAUDS)), rate_hz=draw(st.sampled_from(sc.JY901_RATES_HZ)))
    faults = sc.Faults(hang_at_s=draw(st.one_of(st.none(), st.floats(0, 100))))
    return sc.Scenario(path=Path("/tmp/prop.toml"), sim=sim, robot=robot, mission=mission, obstacles=tuple(obs),
                       disturbance=dist, sensors=sc.Sensors(imu=imu), faults=faults)


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios())
def test_valid_scenarios_round_trip_through_toml(s):
    assert sc.loads(sc.dumps(s), s.path) == s


# (key, a strategy of values that break it)
BAD = {
    "sim.duration_s": st.one_of(st.floats(max_value=0.0, allow_nan=False), st.text(max_size=3), st.booleans()),
    "sim.seed": st.one_of(st.integers(max_value=-1), st.floats(allow_nan=False).filter(lambda f: f != int(f) if math.isfinite(f) else True)),
    "sim.backend": st.text(max_size=8).filter(lambda s: s not in ("native", "avr")),
    "sim.step_s": st.floats(0.011, 1e6),
    "robot.float_depth_m": st.one_of(st.floats(0.125, 1e6), st.floats(-1e6, -0.125)),
    "robot.yaw_deg": st.floats(360.001, 1e9),
    "pool.size_m": st.lists(st.floats(0.1, 10), min_size=4, max_size=5),
    "disturbance.tau_s": st.floats(-1e6, 0.0),
    "disturbance.force_sigma_n": st.floats(-1e6, -1e-6),
    "obstacle.0.radius_m": st.floats(-10, 0.0),
    "obstacle.0.velocity_mps": st.lists(st.floats(-1, 1), min_size=0, max_size=2),
    "obstacle.0.color_rgb": st.tuples(st.integers(256, 10**6), st.just(0), st.just(0)).map(list),
    "sensors.imu.rate_hz": st.floats(0.0, 1000.0).filter(lambda f: f not in sc.JY901_RATES_HZ),
    "sensors.camera.hfov_deg": st.floats(180.0, 1e4),
    "faults.imu_silent_at_s": st.floats(-1e6, -1e-3),
}


@settings(max_examples=25, deadline=None, derandomize=True)
@given(st.sampled_from(sorted(BAD)).flatmap(lambda k: st.tuples(st.just(k), BAD[k])))
def test_random_bad_values_always_name_their_key(kv):
    key, value = kv
    base = "[[obstacle]]\nposition_m = [1.0, 0.0, 0.2]\n"
    with pytest.raises(sc.ScenarioError) as e:
        sc.loads(base, "/tmp/bad.toml", overrides=[(key, value)])
    assert e.value.key == key and e.value.file == "/tmp/bad.toml"


def test_paper_scenarios_encode_the_experiments():
    from sur import wpl
    s42 = sc.load(SCEN_DIR / "waypoints_4_2.toml")
    items = wpl.read(s42.mission.waypoints)
    assert [(it.x, it.y) for it in items] == [(1.25, 0.0), (2.5, 0.0), (2.5, 1.5), (1.25, 1.5), (0.0, 1.5)]
    # self-rotation at A and D: NAV_LOITER_TURNS, one turn, radius 0
    assert [it.command for it in items] == [18, 16, 16, 18, 16]
    assert all(it.param1 == 1.0 and it.param3 == 0.0 for it in items if it.command == 18)
    assert s42.robot.params["WP_RADIUS"] == 0.25
    t6, t12 = sc.load(SCEN_DIR / "tour6_4_3.toml"), sc.load(SCEN_DIR / "tour12_4_3.toml")
    from sur.plan import POOL_6, POOL_12
    assert [list(p) for p in t6.mission.targets_m] == POOL_6.tolist()
    assert [list(p) for p in t12.mission.targets_m] == POOL_12.tolist()
    assert t6.mission.final_accept_m == t12.mission.final_accept_m == 0.10
    s41, s41off = sc.load(SCEN_DIR / "stability_4_1.toml"), sc.load(SCEN_DIR / "stability_4_1_no_yaw_pid.toml")
    (leg,) = wpl.read(s41.mission.waypoints)
    assert math.hypot(leg.x, leg.y) == pytest.approx(2.7) and 2.7 / s41.robot.params["CRUISE_SPD"] == pytest.approx(18.0)
    assert (s41.robot.params["YAW_PID_EN"], s41off.robot.params["YAW_PID_EN"]) == (1.0, 0.0)
    assert s41off.disturbance == s41.disturbance and s41.disturbance.force_n != (0.0, 0.0, 0.0)
