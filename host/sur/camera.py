"""The camera scripts onto the OpenMV's USB drive: ``sur camera deploy --drive PATH``.

:func:`compile_check` compiles every script with the pinned ``mpy-cross`` (MicroPython
1.26, the camera's firmware 4.8) and reports the errors; :func:`deploy` copies the scripts
only when all compile, each first to a temporary file on the drive and then renamed over the
old one (a pulled cable leaves whole files; the camera runs ``main.py`` at its next reset).
"""

from __future__ import annotations

import os
import subprocess
import tempfile
from pathlib import Path

from .errors import SurError, UsageError

SCRIPT_DIR = Path(__file__).resolve().parents[2] / "firmware" / "openmv"


class CameraError(SurError):
    """A script that does not compile or a drive that cannot be written."""

    exit_code = 1


def scripts(src: Path = SCRIPT_DIR) -> list[Path]:
    files = sorted(p for p in Path(src).glob("*.py"))
    if not any(p.name == "main.py" for p in files):
        raise UsageError(f"{src}: no main.py: not the camera script folder")
    return files


def _mpy_cross() -> str:
    try:
        import mpy_cross
    except (ImportError, SystemExit) as e:  # the package exits when its binary is missing
        raise CameraError(f"mpy-cross is not installed ({e}): run `make setup`") from None
    mpy_cross.fix_perms()
    return mpy_cross.mpy_cross


def compile_check(files) -> list[str]:
    """mpy-cross each file into a temporary folder; the list of error messages (empty: all
    compile)."""
    exe = _mpy_cross()
    errors = []
    with tempfile.TemporaryDirectory(prefix="sur-mpy-") as tmp:
        for f in files:
            out = Path(tmp) / (Path(f).stem + ".mpy")
            r = subprocess.run([exe, "-o", str(out), str(f)], capture_output=True, text=True)
            if r.returncode != 0:
                errors.append((r.stderr or r.stdout).strip() or f"{f}: mpy-cross failed")
    return errors


def mpy_cross_version() -> str:
    r = subprocess.run([_mpy_cross(), "--version"], capture_output=True, text=True)
    return r.stdout.strip()


def deploy(drive, src: Path = SCRIPT_DIR, progress=None) -> list[Path]:
    """Copy the camera scripts to ``drive`` (the OpenMV's mounted USB drive); returns the
    written paths. Raises UsageError if the drive folder is missing, CameraError if a script
    does not compile (nothing is written then) or the drive cannot be written."""
    drive = Path(drive)
    if not drive.is_dir():
        raise UsageError(f"{drive}: no such folder: is the camera's USB drive mounted there?")
    files = scripts(src)
    errors = compile_check(files)
    if errors:
        raise CameraError("scripts do not compile with mpy-cross, nothing copied:\n" + "\n".join(errors))
    written = []
    for i, f in enumerate(files):
        dst = drive / f.name
        tmp = drive / f".{f.name}.tmp"
        try:
            with open(tmp, "wb") as fh:
                fh.write(f.read_bytes())
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, dst)
        except OSError as e:
            try:
                tmp.unlink()
            except OSError:
                pass
            raise CameraError(f"{dst}: cannot write: {e.strerror or e}") from None
        written.append(dst)
        if progress is not None:
            progress(i + 1, len(files))
    try:
        fd = os.open(drive, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError:
        pass  # some drives (FAT through some drivers) refuse an fsync of the folder
    return written
