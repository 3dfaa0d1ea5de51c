"""The camera scripts as MicroPython: mpy-cross 1.26 compiles them, mypy checks them against
MicroPython 1.26's STM32 stubs and the OpenMV stubs, and the hardware-free modules give the
same packets under real MicroPython (the WebAssembly port, 1.26.0) as under CPython."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np

from hil.camera import replay
from hil.camera.runner import REPO
from hil.camera.scene import Obstacle, Scene
from sur import camera, dialect


def test_every_script_compiles_with_mpy_cross_1_26(tmp_path):
    assert "MicroPython v1.26." in camera.mpy_cross_version()
    files = camera.scripts()
    assert {f.name for f in files} >= {"main.py", "config.py", "camgeom.py", "pose.py",
                                       "tracker.py", "surlink.py", "pipeline.py"}
    assert camera.compile_check(files) == []
    bad = tmp_path / "bad.py"
    bad.write_text("def f(:\n")
    (err,) = camera.compile_check([bad])
    assert "SyntaxError" in err


def test_static_check_against_micropython_stubs_passes_and_catches_a_bad_call(tmp_path):
    # paths relative to the caller's directory (the tool runs mypy in firmware/openmv)
    tool = [sys.executable, str(REPO / "tools" / "mpy_typecheck.py"), "--out", "stubs"]
    r = subprocess.run(tool, capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert (tmp_path / "stubs" / "mypy.ini").is_file()
    bad = tmp_path / "main.py"
    bad.write_text("import sensor\nimport struct\nsensor.snapshot().find_blobz([])\nstruct.pack_intoo('<I', 1)\n")
    r = subprocess.run(tool + ["main.py"], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 1
    assert 'has no attribute "find_blobz"' in r.stdout and "pack_intoo" in r.stdout


def _fields(mav, data):
    rx = mav.MAVLink(None)
    rx.robust_parsing = True
    msgs = rx.parse_buffer(data) or []
    assert rx.total_receive_errors == 0
    return msgs


def test_same_packets_under_micropython_as_under_cpython(tmp_path):
    assert replay.wasm_available() is None, replay.wasm_available()
    sc = Scene(robot_start_m=(0.0, 0.0, 0.2), obstacles=(
        Obstacle("sphere", (1.5, -0.3, 0.2), 0.125, velocity_mps=(0.0, 0.1, 0.0), color_rgb=(220, 40, 40)),
        Obstacle("cylinder", (2.0, 0.5, 0.5), 0.10, color_rgb=(40, 200, 60))))
    inputs = replay.record(sc, 60, seed=1, robot=lambda t: (0.05 * t, 0.0, 0.2, 0.0, 0.0, math.radians(3) * t))
    path = replay.write_inputs(inputs, tmp_path / "inputs.json")
    cpy = replay.replay_cpython(path)
    mpy = replay.replay_micropython(path)
    assert (cpy.implementation, mpy.implementation) == ("cpython", "micropython")
    assert len(cpy.out) == len(mpy.out) == 60
    mav = dialect.load()
    n_obst = 0
    for a, b in zip(cpy.out, mpy.out):
        ma, mb = _fields(mav, a), _fields(mav, b)
        assert [m.get_type() for m in ma] == [m.get_type() for m in mb]
        for x, y in zip(ma, mb):
            hx, hy = x.get_header(), y.get_header()
            assert (hx.seq, hx.srcSystem, hx.srcComponent, hx.msgId) == (hy.seq, hy.srcSystem, hy.srcComponent, hy.msgId)
            for f in x.fieldnames:
                u, v = getattr(x, f), getattr(y, f)
                if isinstance(u, float):  # within single precision
                    assert np.isclose(u, v, rtol=2.0 ** -22, atol=1e-7), (f, u, v)
                else:
                    assert u == v, (f, u, v)
            n_obst += x.get_type() == "SUR_OBSTACLE"
    assert n_obst >= 80, "both obstacles reported for most of the 3 s"
    # in fact the WebAssembly port computes in double precision like CPython: byte for byte
    assert cpy.out == mpy.out
