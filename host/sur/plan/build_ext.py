"""Build the planner's C hot loops (``_tsp.c``) with cffi in API mode.

``python -m sur.plan.build_ext [--out DIR]`` compiles ``_tsp.c`` into ``DIR`` (default
``build/planner`` under the repository root). The module name carries a hash of the C
source and header, so a stale build is never loaded: :func:`sur.plan._native.lib` builds
the current one on first use when it is missing.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
SOURCES = (HERE / "_tsp.c", HERE / "_tsp.h")
CFLAGS = ["-O2", "-std=c99", "-Wall", "-Wextra", "-Werror=implicit-function-declaration"]


def source_hash() -> str:
    h = hashlib.sha256()
    for p in SOURCES:
        h.update(p.read_bytes())
    h.update(" ".join(CFLAGS).encode())
    return h.hexdigest()[:12]


def module_name() -> str:
    return f"_sur_tsp_{source_hash()}"


def default_out_dir() -> Path:
    env = os.environ.get("SUR_PLANNER_BUILD")
    if env:
        return Path(env)
    root = HERE.parents[2]
    if (root / "pyproject.toml").exists():
        return root / "build" / "planner"
    return Path(tempfile.gettempdir()) / "sur-planner-build"


def build(out_dir: Path | None = None) -> Path:
    """Compile the extension into out_dir and return the path of the shared object.

    Compiles in a private temporary folder and renames the result into place, so two
    processes building at once cannot load a half-written file.
    """
    import cffi

    out_dir = Path(out_dir) if out_dir is not None else default_out_dir()
    out_dir.mkdir(parents=True, exist_ok=True)
    name = module_name()
    ffi = cffi.FFI()
    ffi.cdef((HERE / "_tsp.h").read_text())
    ffi.set_source(name, (HERE / "_tsp.c").read_text().replace('#include "_tsp.h"', (HERE / "_tsp.h").read_text()),
                   extra_compile_args=CFLAGS)
    with tempfile.TemporaryDirectory(dir=out_dir, prefix=".build-") as tmp:
        so = Path(ffi.compile(tmpdir=tmp, verbose=False))
        final = out_dir / so.name
        os.replace(so, final)
    return final


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sur.plan.build_ext", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="output folder (default build/planner)")
    args = ap.parse_args(argv)
    path = build(args.out)
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
