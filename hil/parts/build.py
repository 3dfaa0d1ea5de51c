"""Build the C part models (hil/parts/*.c) as a small cffi extension under build/parts/, for
testing them from Python (the firmware backends compile the same sources into their own
builds).

    python -m hil.parts.build          # build/parts/_sur_parts*.so
"""

from __future__ import annotations

import argparse
import importlib.machinery
import importlib.util
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
OUT = ROOT / "build" / "parts"
MODULE = "_sur_parts"
SOURCES = [HERE / "ms5837_slave.c"]
HEADERS = [HERE / "ms5837_slave.h"]
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-Wconversion", "-Wshadow", "-O2"]


def cdef_text() -> str:
    out = []
    for h in HEADERS:
        text = re.sub(r"/\*.*?\*/", "", h.read_text(), flags=re.S)
        for line in text.splitlines():
            s = line.strip()
            if s.startswith("#define") and len(s.split()) >= 3:
                out.append(f"#define {s.split()[1]} ...")
            elif not s.startswith("#"):
                out.append(line)
    return "\n".join(out)


def built() -> Path | None:
    found = sorted(OUT.glob(MODULE + "*.so"))
    return found[0] if found else None


def build(force: bool = False) -> Path:
    so = built()
    newest = max(p.stat().st_mtime for p in SOURCES + HEADERS + [Path(__file__)])
    if so is not None and not force and so.stat().st_mtime >= newest:
        return so
    from cffi import FFI

    OUT.mkdir(parents=True, exist_ok=True)
    ffi = FFI()
    ffi.cdef(cdef_text())
    ffi.set_source(MODULE, "\n".join(f'#include "{h.name}"' for h in HEADERS),
                   sources=[str(s) for s in SOURCES], include_dirs=[str(HERE)], extra_compile_args=CFLAGS)
    for old in OUT.glob(MODULE + "*.so"):
        old.unlink()
    ffi.compile(tmpdir=str(OUT), verbose=False)
    return built()


_mod = None


def load():
    """The cffi module (built first when missing or stale): .ffi, .lib."""
    global _mod
    if _mod is None:
        so = build()
        loader = importlib.machinery.ExtensionFileLoader(MODULE, str(so))
        spec = importlib.util.spec_from_file_location(MODULE, str(so), loader=loader)
        mod = importlib.util.module_from_spec(spec)
        loader.exec_module(mod)
        _mod = mod
    return _mod


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--force", action="store_true")
    a = ap.parse_args(argv)
    print(f"part models: {build(a.force)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
