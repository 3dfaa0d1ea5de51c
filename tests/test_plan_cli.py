"""``sur plan``: the CLI contract, the mission it writes, and every bad input refused
with a message, a non-zero exit and no file written."""

import json

import numpy as np
import pytest

from sur import wpl
from sur.cli import main
from sur.plan.cli import MISSION_CAPACITY
from sur.plan.problem import POOL_6


def _csv(path, rows, header="x_m,y_m,z_m"):
    path.write_text(header + "\n" + "".join(",".join(str(v) for v in r) + "\n" for r in rows))
    return path


@pytest.fixture
def six(tmp_path):
    return _csv(tmp_path / "six.csv", POOL_6.tolist())


def _run(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def test_json_names_length_order_time_algorithm_and_seed(capsys, six):
    rc, out, err = _run(capsys, "plan", six, "--json", "--seed", "3")
    assert rc == 0
    res = json.loads(out)
    assert res["length_m"] == pytest.approx(8.9179, abs=5e-5)
    assert sorted(res["order"]) == list(range(6))
    assert res["algo"] == "improved-aco" and res["seed"] == 3 and res["elapsed_s"] >= 0
    # rows 4, 5 are E, F: the optimum starts (or ends) there
    assert res["order"] in ([4, 5, 2, 3, 1, 0], [0, 1, 3, 2, 5, 4])


def test_mission_is_the_targets_in_visiting_order_then_the_start(capsys, six, tmp_path):
    mission = tmp_path / "m.wpl"
    rc, out, _ = _run(capsys, "plan", six, "--algo", "exact", "-o", mission, "--json")
    assert rc == 0
    order = json.loads(out)["order"]
    items = wpl.read(mission)
    assert len(items) == 7
    want = [tuple(POOL_6[i]) for i in order] + [(0.0, 0.0, 0.0)]
    assert np.array([(it.x, it.y, it.z) for it in items]) == pytest.approx(np.array(want))
    assert all(it.frame == wpl.MAV_FRAME_LOCAL_NED and it.command == wpl.MAV_CMD_NAV_WAYPOINT for it in items)


def test_start_option_moves_start_and_end(capsys, six, tmp_path):
    mission = tmp_path / "m.wpl"
    rc, out, _ = _run(capsys, "plan", six, "--start", "1.25,0,0", "-o", mission, "--json")
    assert rc == 0
    assert json.loads(out)["start"] == [1.25, 0.0, 0.0]
    last = wpl.read(mission)[-1]
    assert (last.x, last.y, last.z) == (1.25, 0.0, 0.0)


def test_plot_writes_a_png(capsys, six, tmp_path):
    png = tmp_path / "tour.png"
    rc, out, _ = _run(capsys, "plan", six, "--plot", png, "--no-local-search", "--algo", "aco")
    assert rc == 0 and "m in" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_human_output_lists_the_order(capsys, six):
    rc, out, _ = _run(capsys, "plan", six, "--algo", "exact")
    assert rc == 0 and "8.9179 m" in out
    assert ("start -> 4 -> 5 -> 2" in out) or ("start -> 0 -> 1 -> 3" in out)


def test_the_same_seed_gives_the_same_json_order(capsys, tmp_path):
    f = _csv(tmp_path / "t.csv", np.random.default_rng(1).random((30, 3)).round(4).tolist())
    orders = []
    for _ in range(2):
        rc, out, _ = _run(capsys, "plan", f, "--json", "--seed", "5", "--no-local-search")
        orders.append(json.loads(out)["order"])
    assert orders[0] == orders[1]


BAD = [
    ("", "empty file", 3),
    ("x,y,z\n1,2,3\n", "1: expected the header x_m,y_m,z_m", 3),
    ("x_m,y_m,z_m\n1,2,0.1\n1,abc,0.2\n", ":3: y_m is 'abc', not a number", 3),
    ("x_m,y_m,z_m\n1,2,0.1\n1,2,nan\n", ":3: z_m is nan, must be a finite", 3),
    ("x_m,y_m,z_m\n1,2,0.1\n1,2\n", ":3: expected 3 cells", 3),
    ("x_m,y_m,z_m\n1,2,0.1\n0.5,0.5,0.1\n1,2,0.1\n", ":4: duplicate target, same point as line 2", 3),
    ("x_m,y_m,z_m\n", "no targets", 3),
]


@pytest.mark.parametrize("text,message,code", BAD)
def test_bad_targets_file_names_the_row_and_writes_nothing(capsys, tmp_path, text, message, code):
    f = tmp_path / "t.csv"
    f.write_text(text)
    mission, png = tmp_path / "m.wpl", tmp_path / "t.png"
    rc, out, err = _run(capsys, "plan", f, "-o", mission, "--plot", png, "--json")
    assert rc == code
    assert err.startswith("sur: ") and message in err and str(f) in err
    assert out == "" and not mission.exists() and not png.exists()


def test_unknown_algorithm_is_refused(capsys, six, tmp_path):
    mission = tmp_path / "m.wpl"
    rc, out, err = _run(capsys, "plan", six, "--algo", "simulated-annealing", "-o", mission)
    assert rc == 2 and "unknown algorithm 'simulated-annealing'" in err and not mission.exists()


def test_bad_start_is_refused(capsys, six):
    rc, _, err = _run(capsys, "plan", six, "--start", "1,2")
    assert rc == 2 and "--start must be X,Y,Z" in err


def test_negative_seed_is_refused(capsys, six):
    rc, _, err = _run(capsys, "plan", six, "--seed", "-1")
    assert rc == 2 and "--seed must be a non-negative integer" in err


def test_a_spreadsheet_bom_and_crlf_lines_are_accepted(capsys, tmp_path):
    f = tmp_path / "t.csv"
    f.write_bytes("\ufeffx_m,y_m,z_m\r\n1,0,0\r\n1,1,0.2\r\n0,0,0\r\n".encode("utf-8"))
    rc, out, _ = _run(capsys, "plan", f, "--json")
    # a target at the start costs nothing: 1 + sqrt(1.04) + sqrt(2.04)
    assert rc == 0 and json.loads(out)["length_m"] == pytest.approx(1 + 1.04 ** 0.5 + 2.04 ** 0.5, abs=1e-6)


def test_missing_file_is_refused(capsys, tmp_path):
    rc, _, err = _run(capsys, "plan", tmp_path / "nope.csv")
    assert rc == 3 and "no such file" in err


def test_mission_holds_at_most_127_targets_but_planning_alone_takes_any_number(capsys, tmp_path):
    assert MISSION_CAPACITY == 128
    rng = np.random.default_rng(2)
    too_many = _csv(tmp_path / "t128.csv", (rng.random((128, 3)) * [2.5, 1.5, 0.3]).tolist())
    mission = tmp_path / "m.wpl"
    rc, out, err = _run(capsys, "plan", too_many, "-o", mission, "--no-local-search")
    assert rc == 2 and "128 targets do not fit a mission of 128 items" in err
    assert out == "" and not mission.exists()
    rc, out, _ = _run(capsys, "plan", too_many, "--json")
    assert rc == 0 and len(json.loads(out)["order"]) == 128
    fits = _csv(tmp_path / "t127.csv", (rng.random((127, 3)) * [2.5, 1.5, 0.3]).tolist())
    rc, out, _ = _run(capsys, "plan", fits, "-o", mission, "--json")
    assert rc == 0 and len(wpl.read(mission)) == 128


def test_exact_refuses_more_than_twelve_targets(capsys, tmp_path):
    f = _csv(tmp_path / "t.csv", np.random.default_rng(0).random((13, 3)).tolist())
    rc, _, err = _run(capsys, "plan", f, "--algo", "exact")
    assert rc == 2 and "at most 12 targets" in err


def test_output_into_a_missing_folder_is_refused_before_planning(capsys, six, tmp_path):
    rc, out, err = _run(capsys, "plan", six, "-o", tmp_path / "no" / "m.wpl")
    assert rc == 2 and "does not exist" in err and out == ""


def test_an_unwritable_plot_leaves_no_mission_either(capsys, six, tmp_path):
    mission = tmp_path / "m.wpl"
    blocked = tmp_path / "tour.png"
    blocked.mkdir()  # a folder where the plot should go: the rename fails
    rc, out, err = _run(capsys, "plan", six, "-o", mission, "--plot", blocked)
    assert rc == 1 and "it is a folder" in err
    assert not mission.exists() and blocked.is_dir()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".sur-plan-")] == []


def test_mission_outside_the_work_volume_is_refused_naming_row_and_bound(capsys, tmp_path):
    # x = 5 m is beyond the pool's 3 m; z = -3 m is above the surface (z is depth, down).
    targets = _csv(tmp_path / "t.csv", [(1.0, 1.0, 0.3), (5.0, 0.5, 0.3), (2.0, 1.5, -3.0)])
    mission = tmp_path / "m.wpl"
    rc, out, err = _run(capsys, "plan", targets, "-o", mission)
    assert rc == 2
    assert f"{targets} row 1 (0-based): x = 5 m is beyond WV_X_MAX = 3 m" in err
    assert f"{targets} row 2 (0-based): z = -3 m is below WV_Z_MIN = 0 m (above the surface)" in err
    assert err.startswith("sur: 2 point(s) outside the robot's default work volume (x 0..3, y 0..2, z 0..0.6 m")
    assert "row 0" not in err and out == ""
    assert not mission.exists()
    # the start is a mission item too (the last one)
    ok = _csv(tmp_path / "ok.csv", [(1.0, 1.0, 0.3)])
    rc, _, err = _run(capsys, "plan", ok, "--start", "0,2.5,0", "-o", mission)
    assert rc == 2 and "--start: y = 2.5 m is beyond WV_Y_MAX = 2 m" in err
    assert not mission.exists()


def test_force_writes_the_mission_and_warns_per_offending_target(capsys, tmp_path):
    targets = _csv(tmp_path / "t.csv", [(1.0, 1.0, 0.3), (5.0, 0.5, 0.3), (2.0, 1.5, -3.0)])
    mission = tmp_path / "m.wpl"
    rc, out, err = _run(capsys, "plan", targets, "-o", mission, "--force")
    assert rc == 0
    warnings = [line for line in err.splitlines() if line.startswith("sur: warning: ")]
    assert warnings == [
        f"sur: warning: {targets} row 1 (0-based): x = 5 m is beyond WV_X_MAX = 3 m; written anyway (--force)",
        f"sur: warning: {targets} row 2 (0-based): z = -3 m is below WV_Z_MIN = 0 m (above the surface); "
        "written anyway (--force)"]
    pts = sorted((it.x, it.y, it.z) for it in wpl.read(mission))
    assert pts == [(0.0, 0.0, 0.0), (1.0, 1.0, 0.3), (2.0, 1.5, -3.0), (5.0, 0.5, 0.3)]


def test_planning_without_a_mission_takes_points_anywhere(capsys, tmp_path):
    targets = _csv(tmp_path / "t.csv", [(5.0, 0.5, 0.3), (2.0, 1.5, -3.0)])
    rc, out, err = _run(capsys, "plan", targets, "--json")
    assert rc == 0 and err == ""
    assert json.loads(out)["n_targets"] == 2
