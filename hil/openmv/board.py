"""The emulated camera board: simulated clock, UART buffers, frame source, and a runner that
executes an OpenMV script with OpenMV's module names.

A script runs in its own thread, in lock-step with the caller: the caller lets simulated
time run up to a limit (:meth:`Board.run_until`); the script runs until it needs a moment
past the limit (its next frame in ``sensor.snapshot()``, or the end of a ``time.sleep_ms``),
then hands control back. Exactly one of the two threads runs at any time, so a run is
deterministic; nothing waits on the wall clock.

Inside the script, ``import sensor`` / ``image`` / ``time`` / ``utime`` / ``pyb`` /
``machine`` give the emulated modules, and any other name first looks for ``NAME.py`` in the
script's folder (loaded once per board, so two boards never share module state), then the
real import. ``print`` goes to the board's ``stdout`` callable.
"""

from __future__ import annotations

import builtins
import importlib
import threading
import types
from pathlib import Path


class ScriptError(RuntimeError):
    """The script raised out of its top level; the message carries its exception."""


class _Stop(BaseException):
    """Raised inside the script thread to end it (not an Exception: scripts' ``except
    Exception`` blocks let it through, as a camera's script lets KeyboardInterrupt through)."""


_local = threading.local()

EMULATED = {"sensor": "hil.openmv.sensor", "image": "hil.openmv.image",
            "time": "hil.openmv.time", "utime": "hil.openmv.time",
            "pyb": "hil.openmv.pyb", "machine": "hil.openmv.machine"}


def current() -> "Board":
    b = getattr(_local, "board", None)
    if b is None:
        raise RuntimeError("OpenMV emulation used outside a board's script thread")
    return b


class Board:
    """One camera. ``frame_source(t_s) -> numpy uint16 (H, W) RGB565`` renders a frame at
    simulated time t_s; ``fps`` is the sensor's frame rate."""

    def __init__(self, frame_source, fps: float = 20.0, stdout=None, max_frames=None):
        self.frame_source = frame_source
        self.fps = float(fps)
        self.stdout = stdout or (lambda text: None)
        self.max_frames = max_frames
        self.time_us = 0
        self.limit_us = 0
        self.frames = 0
        self.last_frame_us = None
        self.uart_rx = bytearray()      # bytes the script will read
        self.uart_tx = bytearray()      # bytes the script wrote
        self.uart_config = None
        self.sensor_state = {}
        self._cv = threading.Condition()
        self._script_turn = False
        self._thread = None
        self._done = False
        self._error = None
        self._stop = False
        self._modules = {}

    # ---------------------------------------------------------------- script side
    def wait_until(self, t_us: int) -> None:
        """Script thread: block until simulated time may reach t_us, then set it."""
        with self._cv:
            while t_us > self.limit_us and not self._stop:
                self._script_turn = False
                self._cv.notify_all()
                self._cv.wait_for(lambda: self._script_turn or self._stop)
            if self._stop:
                raise _Stop()
            self.time_us = max(self.time_us, int(t_us))

    def next_frame_us(self) -> int:
        period = 1e6 / self.fps
        if self.last_frame_us is None:
            k = int(self.time_us // period + (0 if self.time_us % period == 0 else 1))
        else:
            k = int(round(self.last_frame_us / period)) + 1
            k = max(k, int(-(-self.time_us // period)))
        return int(round(k * period))

    def snapshot_array(self):
        if self.max_frames is not None and self.frames >= self.max_frames:
            with self._cv:
                self._stop = True
            raise _Stop()
        t = self.next_frame_us()
        self.wait_until(t)
        self.last_frame_us = t
        self.frames += 1
        return self.frame_source(t / 1e6)

    # ---------------------------------------------------------------- importer
    def _import(self, name, globals=None, locals=None, fromlist=(), level=0):
        if level == 0:
            root = name.split(".")[0]
            if root in EMULATED:
                return importlib.import_module(EMULATED[root])
            mod = self._script_module(root)
            if mod is not None:
                return mod
        return builtins.__import__(name, globals, locals, fromlist, level)

    def _builtins(self):
        b = dict(builtins.__dict__)
        b["__import__"] = self._import
        b["print"] = self._print
        return b

    def _print(self, *args, sep=" ", end="\n", file=None, flush=False):
        self.stdout(sep.join(str(a) for a in args) + end)

    def _script_module(self, name):
        if name in self._modules:
            return self._modules[name]
        path = self.script_dir / f"{name}.py"
        if not path.is_file():
            return None
        mod = types.ModuleType(name)
        mod.__file__ = str(path)
        mod.__dict__["__builtins__"] = self._builtins()
        self._modules[name] = mod
        exec(compile(path.read_text(), str(path), "exec"), mod.__dict__)
        return mod

    def load_module(self, script_dir, name):
        """Load the hardware-free module ``name`` of ``script_dir`` in this board's private
        namespace (for tests: the camera's modules under CPython without running main.py)."""
        self.script_dir = Path(script_dir)
        mod = self._script_module(name)
        if mod is None:
            raise ImportError(f"{self.script_dir / (name + '.py')}: no such module")
        return mod

    # ---------------------------------------------------------------- caller side
    def start(self, script: Path) -> None:
        script = Path(script)
        if not script.is_file():
            raise FileNotFoundError(f"{script}: no such script")
        self.script_dir = script.parent
        code = compile(script.read_text(), str(script), "exec")
        g = {"__name__": "__main__", "__file__": str(script), "__builtins__": self._builtins()}

        def body():
            _local.board = self
            with self._cv:
                self._cv.wait_for(lambda: self._script_turn or self._stop)
            try:
                if not self._stop:
                    exec(code, g)
            except _Stop:
                pass
            except BaseException as e:  # reported to the caller, never lost
                self._error = e
            finally:
                with self._cv:
                    self._done = True
                    self._script_turn = False
                    self._cv.notify_all()

        self._thread = threading.Thread(target=body, name=f"openmv:{script.name}", daemon=True)
        self._thread.start()

    def run_until(self, t_s: float) -> None:
        """Let the script run until simulated time t_s (it stops at its first wait past it)."""
        with self._cv:
            self.limit_us = max(self.limit_us, int(round(t_s * 1e6)))
            if self._done:
                self._raise()
                return
            self._script_turn = True
            self._cv.notify_all()
            self._cv.wait_for(lambda: not self._script_turn or self._done)
        self._raise()

    def run_to_end(self) -> None:
        """For a script bounded by max_frames: run until it stops."""
        self.run_until(float("inf") if self.max_frames is None else 1e9)

    @property
    def done(self) -> bool:
        return self._done

    def _raise(self):
        if self._error is not None:
            e, self._error = self._error, None
            raise ScriptError(f"camera script failed: {type(e).__name__}: {e}") from e

    def close(self) -> None:
        if self._thread is None:
            return
        with self._cv:
            self._stop = True
            self._cv.notify_all()
        self._thread.join(timeout=10)
        self._thread = None
