"""Build the simavr runner shim (hil/backends/avr_shim.c) as a cffi API-mode extension.

`python -m hil.backends.avr_build` compiles it against -lsimavr -lelf into build/avrsim/
under the repository root. `load()` returns the compiled module, building it
first when it is missing or older than its sources.
"""

from __future__ import annotations

import argparse
import fcntl
import importlib.util
import sys
from pathlib import Path

SHIM_DIR = Path(__file__).resolve().parent
HIL_DIR = SHIM_DIR.parent
REPO_ROOT = HIL_DIR.parent
BUILD_DIR = REPO_ROOT / "build" / "avrsim"
MODULE_NAME = "_sur_avrsim"
SOURCES = [SHIM_DIR / "avr_shim.c", SHIM_DIR / "avr_shim.h", HIL_DIR / "parts" / "ms5837_slave.c", HIL_DIR / "parts" / "ms5837_slave.h", Path(__file__)]


class BuildError(RuntimeError):
    """The shim could not be compiled (missing simavr headers or libraries)."""


def _cdef_from_header(header: Path) -> str:
    """The header minus preprocessor lines: it is written to be a valid cdef."""
    lines = [ln for ln in header.read_text().splitlines() if not ln.lstrip().startswith("#")]
    return "\n".join(lines)


def _ffibuilder():
    import cffi

    ffi = cffi.FFI()
    ffi.cdef(_cdef_from_header(SHIM_DIR / "avr_shim.h"))
    ffi.set_source(
        MODULE_NAME,
        '#include "avr_shim.h"',
        sources=[str(SHIM_DIR / "avr_shim.c"), str(HIL_DIR / "parts" / "ms5837_slave.c")],
        include_dirs=[str(SHIM_DIR), str(HIL_DIR)],
        libraries=["simavr", "elf", "pthread"],
        extra_compile_args=["-O2", "-std=gnu11", "-Wall", "-Wextra", "-Werror",
                            "-Wno-unused-parameter", "-Wno-unused-function"],
    )
    return ffi


def _built_path() -> Path | None:
    found = sorted(BUILD_DIR.glob(MODULE_NAME + "*.so"))
    return found[0] if found else None


def _up_to_date() -> bool:
    so = _built_path()
    if so is None:
        return False
    built = so.stat().st_mtime
    return all(src.stat().st_mtime <= built for src in SOURCES)


def build(force: bool = False) -> Path:
    """Compile the extension into build/avrsim/ (under a lock); returns the .so path."""
    BUILD_DIR.mkdir(parents=True, exist_ok=True)
    with open(BUILD_DIR / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if force or not _up_to_date():
            for old in BUILD_DIR.glob(MODULE_NAME + "*.so"):
                old.unlink()
            try:
                _ffibuilder().compile(tmpdir=str(BUILD_DIR), verbose=False)
            except Exception as exc:  # cffi raises VerificationError / CompileError
                raise BuildError(
                    f"building the simavr shim failed: {exc} "
                    "(needs libsimavr-dev, libelf-dev and a C compiler)") from exc
    so = _built_path()
    if so is None:
        raise BuildError(f"no {MODULE_NAME}*.so in {BUILD_DIR} after the build")
    return so


_module = None


def load():
    """The compiled cffi module (ffi, lib), built on first use if needed."""
    global _module
    if _module is None:
        so = _built_path() if _up_to_date() else build()
        spec = importlib.util.spec_from_file_location(MODULE_NAME, so)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        _module = mod
    return _module


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hil.backends.avr_build", description=__doc__.splitlines()[0])
    ap.add_argument("--force", action="store_true", help="rebuild even when up to date")
    args = ap.parse_args(argv)
    try:
        so = build(force=args.force)
    except BuildError as exc:
        print(f"avr_build: {exc}", file=sys.stderr)
        return 1
    print(f"avr_build: {so.relative_to(REPO_ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
