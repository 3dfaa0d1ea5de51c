"""`sur-sim openmv` and `sur camera deploy` as a person runs them."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from hil import cli as sim_cli
from sur import camera
from sur import cli as sur_cli

REPO = Path(__file__).resolve().parent.parent
SCEN = """
[sim]
seed = 4
[robot]
start_m = [0.0, 0.0, 0.2]
[[obstacle]]
shape = "sphere"
position_m = [1.5, 0.0, 0.2]
radius_m = 0.125
color_rgb = [220, 40, 40]
"""
SCRIPT = """
import sensor, image, time
sensor.reset()
sensor.set_pixformat(sensor.RGB565)
sensor.set_framesize(sensor.QVGA)
while True:
    img = sensor.snapshot()
    b = img.find_blobs([(5, 95, 8, 127, -5, 127)], pixels_threshold=50, area_threshold=50)
    print(time.ticks_ms(), [x.rect() for x in b])
"""


def test_sur_sim_openmv_runs_a_script_on_rendered_frames(tmp_path, capsys):
    (tmp_path / "s.toml").write_text(SCEN)
    (tmp_path / "p.py").write_text(SCRIPT)
    rc = sim_cli.main(["openmv", str(tmp_path / "p.py"), "--scenario", str(tmp_path / "s.toml"), "--frames", "3"])
    cap = capsys.readouterr()
    assert rc == 0
    lines = cap.out.strip().splitlines()
    assert [line.split()[0] for line in lines] == ["0", "50", "100"]
    # no config.py beside the script: the lens is at the robot's centre, 1.5 m from the
    # sphere, centred: one blob at the image centre, 2 f tan(asin(0.125 / 1.5)) = 26.7 px wide
    x, y, w, h = eval(lines[0].split(" ", 1)[1])[0]
    assert abs(x + w / 2 - 160) <= 1 and abs(y + h / 2 - 120) <= 1 and 26 <= w <= 27
    assert "3 frames" in cap.err


def test_sur_sim_openmv_bad_input_exits_2_naming_the_problem(tmp_path, capsys):
    (tmp_path / "p.py").write_text(SCRIPT)
    assert sim_cli.main(["openmv", str(tmp_path / "nope.py")]) == 2
    assert "nope.py: no such script" in capsys.readouterr().err
    (tmp_path / "bad.toml").write_text("[[obstacle]]\nshape = \"cube\"\n")
    assert sim_cli.main(["openmv", str(tmp_path / "p.py"), "--scenario", str(tmp_path / "bad.toml")]) == 2
    assert "obstacle.0.shape" in capsys.readouterr().err
    assert sim_cli.main(["openmv", str(tmp_path / "p.py"), "--frames", "0"]) == 2
    assert sim_cli.main(["nocommand"]) == 2


def test_sur_sim_openmv_script_failure_exits_1(tmp_path, capsys):
    (tmp_path / "p.py").write_text("import sensor\nsensor.snapshot()\n")  # no reset()
    assert sim_cli.main(["openmv", str(tmp_path / "p.py"), "--frames", "2"]) == 1
    assert "Sensor Timeout" in capsys.readouterr().err


def test_sur_sim_entry_point_runs_main_py(tmp_path):
    exe = Path(sys.executable).with_name("sur-sim")
    r = subprocess.run([str(exe), "openmv", str(REPO / "firmware" / "openmv" / "main.py"), "--frames", "45"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "45 frames" in r.stderr and "bytes written to the UART" in r.stderr


def test_sur_camera_deploy_copies_every_script_atomically(tmp_path, capsys):
    drive = tmp_path / "OPENMV"
    drive.mkdir()
    (drive / "main.py").write_text("old")
    assert sur_cli.main(["camera", "deploy", "--drive", str(drive)]) == 0
    assert "copied 7 scripts" in capsys.readouterr().out
    src = REPO / "firmware" / "openmv"
    for f in src.glob("*.py"):
        assert (drive / f.name).read_bytes() == f.read_bytes()
    assert not [p for p in os.listdir(drive) if p.endswith(".tmp")]


def test_sur_camera_deploy_missing_drive_exits_2(tmp_path, capsys):
    assert sur_cli.main(["camera", "deploy", "--drive", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err
    assert "no such folder" in err and "mounted" in err


def test_deploy_copies_nothing_when_a_script_does_not_compile(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    (src / "main.py").write_text("print('ok')\n")
    (src / "broken.py").write_text("def f(:\n")
    drive = tmp_path / "drive"
    drive.mkdir()
    try:
        camera.deploy(drive, src=src)
    except camera.CameraError as e:
        assert "broken.py" in str(e) and "nothing copied" in str(e)
    else:
        raise AssertionError("deploy accepted a script that does not compile")
    assert os.listdir(drive) == []
