"""Record the camera pipeline's inputs from a rendered run, and replay them under CPython and
under real MicroPython (the WebAssembly port under node): the shared harness of the
MicroPython tests and the bench (``tests/camera_replay.py`` is the replayed script)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

from hil.openmv import image

from .render import Renderer
from .runner import REPO, SCRIPT_DIR, find_blobs, lens_pose, load_config

REPLAY = REPO / "tests" / "camera_replay.py"
WASM_RUNNER = REPO / "tools" / "mpy_wasm.mjs"
WASM_PKG = REPO / "build" / "npm" / "node_modules" / "@micropython" / "micropython-webassembly-pyscript"


def record(scene, frames: int, seed: int = 0, robot=None, dialect=None) -> dict:
    """Inputs of ``frames`` frames at the scene's fps from t = 2 s (after the camera's
    settling): the blobs main.py would pass (same find_blobs arguments) and the autopilot's
    ATTITUDE / LOCAL_POSITION_NED at 10 Hz from t = 0 for ``robot(t)``."""
    if dialect is None:
        from sur import dialect as _d
        dialect = _d.load()
    cfg = load_config(SCRIPT_DIR)
    rend = Renderer(scene, seed=seed)
    robot = robot or (lambda t: scene.robot_pose())
    ap = dialect.MAVLink(None, srcSystem=1, srcComponent=1)
    out = []
    period = 1.0 / scene.camera.fps
    next_pose = 0.0
    for k in range(frames):
        t = 2.0 + k * period
        rx = b""
        while next_pose <= t + 1e-9:
            p = robot(next_pose)
            q = robot(next_pose + 0.01)
            ms = int(round(next_pose * 1000))
            rx += ap.attitude_encode(ms, p[3], p[4], p[5], *[(q[i] - p[i]) / 0.01 for i in (3, 4, 5)]).pack(ap)
            ap.seq = (ap.seq + 1) % 256
            rx += ap.local_position_ned_encode(ms, p[0], p[1], p[2], *[(q[i] - p[i]) / 0.01 for i in (0, 1, 2)]).pack(ap)
            ap.seq = (ap.seq + 1) % 256
            next_pose += 0.1
        o, R = lens_pose(robot(t), cfg["LENS_OFFSET_B"])
        img = image.Image.from_array(rend.render(o, R, scene.obstacle_states(t)))
        blobs = find_blobs(img, cfg)
        out.append([int(round(t * 1000)), rx.hex(),
                    [[b.x(), b.y(), b.w(), b.h(), b.pixels(), b.cxf(), b.cyf(), b.code()] for b in blobs]])
    return {"frames": out}


class Replay:
    """What a replay printed: the implementation, each frame's bytes, the time in the
    pipeline (us, the interpreter's own clock) over ``frames`` frames."""

    def __init__(self, stdout: str):
        lines = stdout.strip().splitlines()
        if not lines or not lines[0].startswith("impl ") or not lines[-1].startswith("cost_us "):
            raise RuntimeError(f"replay did not finish: {stdout[-500:]!r}")
        self.implementation = lines[0].split()[1]
        self.out = [bytes.fromhex(line) for line in lines[1:-1]]
        _, cost, frames = lines[-1].split()
        self.cost_us, self.frames = int(cost), int(frames)


def _parse(stdout: str) -> Replay:
    return Replay(stdout)


def _cpython(inputs_path: Path) -> str:
    r = subprocess.run([sys.executable, str(REPLAY), str(inputs_path), str(SCRIPT_DIR)],
                       capture_output=True, text=True, timeout=300)
    if r.returncode != 0:
        raise RuntimeError(f"CPython replay failed: {r.stderr[-2000:]}")
    return r.stdout


def replay_cpython(inputs_path: Path):
    return _parse(_cpython(inputs_path))


def wasm_available() -> str | None:
    """Why the MicroPython WebAssembly port cannot run here, or None when it can."""
    if shutil.which("node") is None:
        return "node is not installed (make setup installs nodejs)"
    if not (WASM_PKG / "micropython.mjs").is_file():
        return f"{WASM_PKG} is missing (make setup installs it)"
    return None


def _micropython(inputs_path: Path) -> str:
    why = wasm_available()
    if why:
        raise RuntimeError(why)
    r = subprocess.run(["node", str(WASM_RUNNER), str(SCRIPT_DIR), str(REPLAY), str(inputs_path)],
                       capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        raise RuntimeError(f"MicroPython replay failed: {r.stderr[-2000:]}")
    return r.stdout


def replay_micropython(inputs_path: Path):
    return _parse(_micropython(inputs_path))


def write_inputs(doc: dict, path: Path) -> Path:
    path.write_text(json.dumps(doc))
    return path


def measure_both(blobs: list, path: Path) -> tuple[list[str], list[str]]:
    """Each blob ([x, y, w, h, pixels, cxf, cyf, code]) measured by the pipeline's
    Camera.measure under CPython and under the WebAssembly MicroPython: their output lines
    (the first names the interpreter; then one line per blob, "none" or its numbers)."""
    write_inputs({"blobs": blobs}, path)
    return _cpython(path).splitlines(), _micropython(path).splitlines()
