"""The emulated board: lock-step simulated clock, OpenMV module names only inside a script,
UART buffers, and main.py's setup and resilience on it."""

from __future__ import annotations

import sys

import numpy as np

from hil.camera.runner import SCRIPT_DIR, CameraRunner
from hil.camera.scene import Obstacle, Scene
from hil.openmv.board import Board


def blank(t_s):
    return np.full((240, 320), 0x8410, dtype=np.uint16)


def run_script(tmp_path, text, **kw):
    path = tmp_path / "s.py"
    path.write_text(text)
    out = []
    b = Board(kw.pop("frames", blank), fps=20.0, stdout=out.append, **kw)
    b.start(path)
    return b, out


def test_clock_advances_by_frames_and_sleeps_in_lock_step(tmp_path):
    b, out = run_script(tmp_path, """
import sensor, time
sensor.reset()
print(time.ticks_ms())
sensor.snapshot(); print(time.ticks_ms())
sensor.snapshot(); print(time.ticks_ms())
time.sleep_ms(120); print(time.ticks_ms())
sensor.snapshot(); print(time.ticks_ms())
print(time.ticks_diff(5, (1 << 30) - 5))
""")
    try:
        b.run_until(0.06)
        assert "".join(out).split() == ["0", "0", "50"]  # the next frame (100 ms) is past 60 ms
        assert b.time_us == 50_000 and not b.done
        b.run_until(1.0)
        assert "".join(out).split() == ["0", "0", "50", "170", "200", "10"]
        assert b.done
    finally:
        b.close()


def test_openmv_names_exist_only_inside_the_script(tmp_path):
    b, out = run_script(tmp_path, "import time, utime, pyb, machine\nprint(hasattr(time, 'ticks_ms'), time is utime)\n")
    try:
        b.run_until(1.0)
    finally:
        b.close()
    assert "".join(out).split() == ["True", "True"]
    import time
    assert time.__name__ == "time" and hasattr(time, "perf_counter") and not hasattr(time, "ticks_ms")
    assert "sensor" not in sys.modules


def test_uart_reads_what_was_delivered_and_collects_writes(tmp_path):
    b, out = run_script(tmp_path, """
import pyb, sensor
sensor.reset()
u = pyb.UART(3, 250000, timeout_char=2)
while True:
    sensor.snapshot()
    n = u.any()
    if n:
        d = u.read(n)
        u.write(d[::-1])
""")
    try:
        b.run_until(0.0)
        b.uart_rx.extend(b"abc")
        b.run_until(0.05)
        assert bytes(b.uart_tx) == b"cba"
        assert b.uart_config["baudrate"] == 250000 and b.uart_config["bus"] == 3
    finally:
        b.close()


def test_a_script_error_is_reported_to_the_caller(tmp_path):
    b, out = run_script(tmp_path, "import sensor\nsensor.reset()\nsensor.snapshot()\nraise ValueError('boom')\n")
    try:
        try:
            b.run_until(1.0)
        except Exception as e:
            assert "ValueError: boom" in str(e)
        else:
            raise AssertionError("the script's exception was lost")
    finally:
        b.close()


def test_main_sets_up_the_sensor_and_link_and_survives_a_failing_frame():
    sc = Scene(robot_start_m=(0, 0, 0.2), obstacles=(Obstacle("sphere", (1.5, 0.0, 0.2), 0.125, color_rgb=(220, 40, 40)),))
    cam = CameraRunner(SCRIPT_DIR, sc, seed=1)
    real = cam.board.frame_source
    calls = {"n": 0}

    def flaky(t):
        calls["n"] += 1
        if abs(t - 2.5) < 1e-6:
            raise RuntimeError("sensor timeout")  # as a camera can on a bad frame
        return real(t)

    cam.board.frame_source = flaky
    try:
        sent = b""
        for k in range(1, 81):
            cam.advance(k * 0.05, sc.robot_pose(), sc.obstacle_states(k * 0.05))
            sent += cam.to_autopilot()
        st = cam.board.sensor_state
        assert st["pixformat"] == 3 and st["framesize"] == 8  # RGB565, QVGA
        assert st["auto_gain"] is False and st["auto_whitebal"] is False
        assert cam.board.uart_config == dict(bus=3, baudrate=250000, bits=8, parity=None, stop=1,
                                             timeout=0, timeout_char=2)
        assert any("main: frame error 1" in line and "sensor timeout" in line for line in cam.log)
        assert not cam.board.done, "main.py is still running"
        assert calls["n"] == 81 and len(sent) > 1000  # frames at 0, 50, ..., 4000 ms
    finally:
        cam.close()


def test_every_name_in_the_pyi_stubs_exists_in_the_emulation():
    import ast
    import importlib
    from pathlib import Path

    stubs = Path(__file__).resolve().parent.parent / "hil" / "openmv" / "stubs"
    classes = {"blob": "Blob"}  # OpenMV's type is image.blob; the emulation's class is Blob
    checked = 0
    for pyi in sorted(stubs.glob("*.pyi")):
        mod = importlib.import_module(f"hil.openmv.{'time' if pyi.stem == 'utime' else pyi.stem}")
        for node in ast.parse(pyi.read_text()).body:
            if isinstance(node, (ast.FunctionDef, ast.AnnAssign)):
                name = node.name if isinstance(node, ast.FunctionDef) else node.target.id
                assert hasattr(mod, name), f"{pyi.name}: {name} missing from {mod.__name__}"
                checked += 1
            elif isinstance(node, ast.ClassDef):
                cls = getattr(mod, classes.get(node.name, node.name))
                for item in node.body:
                    if isinstance(item, ast.FunctionDef):
                        assert hasattr(cls, item.name), f"{pyi.name}: {node.name}.{item.name} missing"
                        checked += 1
    assert checked > 60
