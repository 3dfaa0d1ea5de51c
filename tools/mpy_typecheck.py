"""Static check of the camera scripts against MicroPython 1.26's stubs with mypy.

    python tools/mpy_typecheck.py [--out build/mpy-stubs]

The stubs are those of the pinned ``micropython-stm32-stubs`` (the OpenMV4 H7 is an STM32H7
port: ``pyb``, ``machine``, ``time``, ``math``, ``struct``, ...) and its
``micropython-stdlib-stubs`` (the reduced typeshed, used as mypy's custom typeshed), copied
out of the virtualenv under build/ (mypy does not take site-packages on its search path),
plus this repository's stubs of the OpenMV-only modules (``hil/openmv/stubs``: sensor,
image). Exit status: mypy's.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from importlib import metadata
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def assemble(out: Path) -> tuple[Path, Path]:
    """(typeshed dir, top-level stubs dir) under ``out``, rebuilt from the installed wheels:
    the stdlib stubs' ``stdlib/`` is the typeshed; their helper packages and the STM32 port's
    modules are the top-level stubs."""
    if out.exists():
        shutil.rmtree(out)
    typeshed, top = out / "typeshed", out / "typings"
    for dist in ("micropython-stdlib-stubs", "micropython-stm32-stubs"):
        d = metadata.distribution(dist)
        for f in d.files or ():
            rel = Path(str(f))
            if rel.parts[0].endswith(".dist-info") or not (rel.suffix == ".pyi" or rel.name == "VERSIONS"):
                continue
            dst = (typeshed if rel.parts[0] in ("stdlib", "stubs") else top) / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(Path(d.locate_file(f)), dst)
    return typeshed, top


def _config(out: Path) -> Path:
    """Errors inside the third-party stubs are theirs: imports are followed silently, stubs
    included (only the camera's own files are reported)."""
    cfg = out / "mypy.ini"
    cfg.write_text("[mypy]\nfollow_imports = silent\nfollow_imports_for_stubs = True\ncheck_untyped_defs = True\n")
    return cfg


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "build" / "mpy-stubs")
    ap.add_argument("files", nargs="*", type=Path)
    a = ap.parse_args(argv)
    a.out = a.out.resolve()  # mypy runs in firmware/openmv: paths given relative to here
    typeshed, top = assemble(a.out)
    files = [f.resolve() for f in a.files] or sorted((REPO / "firmware" / "openmv").glob("*.py"))
    env_path = f"{REPO / 'hil' / 'openmv' / 'stubs'}:{top}"
    cmd = [sys.executable, "-m", "mypy", "--custom-typeshed-dir", str(typeshed),
           "--no-site-packages", "--python-version", "3.11", "--cache-dir", str(a.out / "cache"),
           "--explicit-package-bases", "--config-file", str(_config(a.out)),
           "--no-error-summary", "--show-error-codes"] + [str(f) for f in files]
    env = dict(os.environ, MYPYPATH=env_path)
    r = subprocess.run(cmd, env=env, cwd=REPO / "firmware" / "openmv", capture_output=True, text=True)
    sys.stdout.write(r.stdout)
    sys.stderr.write(r.stderr)
    return r.returncode


if __name__ == "__main__":
    sys.exit(main())
