"""Build the native firmware (portable core + native port) as a cffi extension.

    python -m hil.backends.native_build --variant plain   # build/native/_sur_native*.so
    python -m hil.backends.native_build --variant asan    # build/native-asan/, ASan + UBSan

The core's C files are the very ones avr-gcc builds for the robot; they are compiled with
the same warning flags (-Werror) into a static library, which the cffi wrapper links. The
cdef is read from the port's own header, firmware/atmega2560/port/native/native.h.
"""

from __future__ import annotations

import argparse
import fcntl
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FW = ROOT / "firmware" / "atmega2560"
GEN = ROOT / "build" / "gen"
NATIVE_H = FW / "port" / "native" / "native.h"
MIX_TABLE_H = GEN / "fw" / "mix_table.h"  #: the mixer's tables (tools/gen_mix.py)
GEN_MIX = ROOT / "tools" / "gen_mix.py"

STRICT = ["-std=gnu99", "-Wall", "-Wextra", "-Werror", "-Wshadow", "-Wdouble-promotion",
          "-Wstrict-prototypes", "-fPIC"]
SAN = ["-fsanitize=address,undefined", "-fno-sanitize-recover=undefined", "-fno-omit-frame-pointer"]
VARIANTS = {
    "plain": {"dir": ROOT / "build" / "native", "module": "_sur_native", "cflags": ["-O2", "-g"], "ldflags": []},
    "asan": {"dir": ROOT / "build" / "native-asan", "module": "_sur_native_asan", "cflags": ["-O1", "-g"] + SAN,
             "ldflags": SAN},
}


PARTS = ROOT / "hil" / "parts"


def sources() -> list[Path]:
    """The core, the native port, and the simulated parts it carries (the MS5837 slave)."""
    return sorted((FW / "core").glob("*.c")) + [FW / "port" / "native" / "native.c", PARTS / "ms5837_slave.c"]


def headers() -> list[Path]:
    return sorted(FW.rglob("*.h")) + sorted(PARTS.glob("*.h")) + [GEN / "c" / "sur" / "mavlink.h", MIX_TABLE_H]


def include_flags() -> list[str]:
    """The core's include path (the Makefile's AVR_CFLAGS, for the native port)."""
    return [f"-I{FW}", f"-I{FW / 'core'}", f"-I{FW / 'port' / 'native'}", f"-I{PARTS}", f"-I{GEN / 'fw'}",
            "-isystem", str(GEN / "c"), "-isystem", str(GEN / "c" / "sur")]


def cdef_text() -> str:
    text = NATIVE_H.read_text()
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    return "\n".join(line for line in text.splitlines() if not line.lstrip().startswith("#"))


def ensure_mavlink() -> None:
    if not (GEN / "c" / "sur" / "mavlink.h").exists():
        subprocess.run([sys.executable, str(ROOT / "tools" / "gen_mavlink.py"), "--xml",
                        str(ROOT / "firmware" / "protocol" / "sur.xml"), "--out", str(GEN)], check=True)


def ensure_mix_table() -> None:
    """(Re)generates the mixer's tables when missing or older than their generator."""
    if not MIX_TABLE_H.exists() or MIX_TABLE_H.stat().st_mtime < GEN_MIX.stat().st_mtime:
        subprocess.run([sys.executable, str(GEN_MIX), "--out", str(MIX_TABLE_H)], check=True)


def ensure_generated() -> None:
    """The generated code the core compiles against: MAVLink headers, the mixer's tables."""
    ensure_mavlink()
    ensure_mix_table()


def built_module(variant: str) -> Path | None:
    v = VARIANTS[variant]
    found = sorted(v["dir"].glob(v["module"] + "*.so"))
    return found[0] if found else None


def up_to_date(variant: str) -> bool:
    so = built_module(variant)
    if so is None:
        return False
    newest = max(p.stat().st_mtime for p in sources() + headers() + [Path(__file__)])
    return so.stat().st_mtime >= newest


def build(variant: str = "plain", force: bool = False) -> Path:
    """Builds the variant if anything changed; returns the extension's path.

    Safe to call from several processes at once (a campaign's workers each power on a
    backend): one builds under a lock on the variant's directory, the others wait and find
    it up to date; the new extension is moved into place whole, so no process loads a
    half-written one (two workers rebuilding at once after a source changed failed trials
    with "file too short")."""
    ensure_generated()
    if not force and up_to_date(variant):
        return built_module(variant)
    v = VARIANTS[variant]
    out: Path = v["dir"]
    out.mkdir(parents=True, exist_ok=True)
    with open(out / ".build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not force and up_to_date(variant):
            return built_module(variant)
        return _build_locked(v, out)


def _build_locked(v: dict, out: Path) -> Path:
    from cffi import FFI

    obj_dir = out / "obj"
    obj_dir.mkdir(parents=True, exist_ok=True)
    incs = include_flags()
    objs = []
    for src in sources():
        obj = obj_dir / (src.stem + ".o")
        subprocess.run(["gcc", *STRICT, *v["cflags"], *incs, "-c", str(src), "-o", str(obj)], check=True)
        objs.append(str(obj))
    lib = out / "libsurfw.a"
    lib.unlink(missing_ok=True)
    subprocess.run(["ar", "rcs", str(lib), *objs], check=True)

    ffi = FFI()
    ffi.cdef(cdef_text())
    ffi.set_source(v["module"], '#include "native.h"', include_dirs=[str(FW / "port" / "native")],
                   extra_objects=[str(lib)], extra_compile_args=v["cflags"], extra_link_args=v["ldflags"] + ["-lm"])
    tmp = Path(tempfile.mkdtemp(prefix=".build-", dir=out))
    try:
        ffi.compile(tmpdir=str(tmp), verbose=False)
        new = sorted(tmp.glob(v["module"] + "*.so"))
        if not new:
            raise RuntimeError(f"cffi built no {v['module']}*.so in {tmp}")
        for old in out.glob(v["module"] + "*.so"):
            if old.name != new[0].name:
                old.unlink()
        os.replace(new[0], out / new[0].name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out / new[0].name


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variant", choices=sorted(VARIANTS), default="plain")
    ap.add_argument("--force", action="store_true")
    a = ap.parse_args(argv)
    print(f"native firmware ({a.variant}): {build(a.variant, a.force)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
