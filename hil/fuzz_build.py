"""Build the libFuzzer harnesses of the native core (tests/fuzz/fuzz_<name>.c).

    python -m hil.fuzz_build [--harness host camera imu]   # build/fuzz/bin/fuzz_<name>

Each harness is the core's C files + the native port + the harness, compiled together by
Debian's clang with ``-fsanitize=fuzzer,address,undefined`` and the warning flags of the
native build (hil.backends.native_build.STRICT, -Werror), against the generated MAVLink headers.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

from hil.backends import native_build

ROOT = native_build.ROOT
FW = native_build.FW
FUZZ_SRC = ROOT / "tests" / "fuzz"
OUT = ROOT / "build" / "fuzz"
BIN = OUT / "bin"

#: harness name -> the UART it feeds (None: the MS5837's TWI answers, fuzz_ms5837.c)
HARNESSES = {"host": 0, "camera": 1, "imu": 2, "ms5837": None}
CLANGS = ("clang-14", "clang")
_SAN = ["-fsanitize=address,undefined", "-fno-sanitize-recover=undefined", "-fno-omit-frame-pointer"]
# No trace-cmp: it cost 60 % of the run time in the core's many small comparisons, and the
# magic values it would find (CRCs, lengths, message ids) the FRAMED mode supplies; the
# memcmp/strncmp hooks (parameter names) stay.
_COV = ["-fsanitize=fuzzer-no-link", "-fno-sanitize-coverage=trace-cmp"]
SAN_CORE = [*_COV, *_SAN]  #: the core and the harness: coverage + sanitizers
SAN_PORT = _SAN            #: the simulated port and parts: sanitizers only
SAN_LINK = ["-fsanitize=fuzzer", "-fno-sanitize-coverage=trace-cmp", *_SAN]
OPT = ["-O2", "-g"]


class FuzzBuildError(RuntimeError):
    """The harnesses cannot be built (no clang, compile error)."""


def clang() -> str:
    for name in CLANGS:
        path = shutil.which(name)
        if path:
            return path
    raise FuzzBuildError("clang not found: install clang-14 and libclang-rt-14-dev (make setup does)")


def strict_flags() -> list[str]:
    """The native build's warning flags, without -fPIC (an executable)."""
    return [f for f in native_build.STRICT if f != "-fPIC"]


def binary(name: str) -> Path:
    return BIN / f"fuzz_{name}"


def _inputs(name: str) -> list[Path]:
    return native_build.sources() + native_build.headers() + [FUZZ_SRC / f"fuzz_{name}.c",
                                                              FUZZ_SRC / "fuzz_drive.h", Path(__file__)]


def build(name: str, force: bool = False) -> Path:
    """Builds harness ``name`` when anything it depends on changed; returns the binary."""
    if name not in HARNESSES:
        raise FuzzBuildError(f"no harness {name!r} (have: {', '.join(HARNESSES)})")
    native_build.ensure_generated()
    out = binary(name)
    if not force and out.exists() and out.stat().st_mtime >= max(p.stat().st_mtime for p in _inputs(name)):
        return out
    BIN.mkdir(parents=True, exist_ok=True)
    incs = native_build.include_flags()
    newest = max(p.stat().st_mtime for p in _inputs(name))
    objs = []
    for src in native_build.sources() + [FUZZ_SRC / f"fuzz_{name}.c"]:
        # Coverage feedback from the code under test only: the simulated port and parts
        # (the event loop runs on every byte and tick) get the sanitizers but no coverage
        # instrumentation, which made up more than half of the run time. The core's objects
        # are the same for every harness: compiled once, into obj/.
        san = SAN_PORT if _is_port(src) else SAN_CORE
        obj = OUT / "obj" / f"{src.stem}.o"
        objs.append(str(obj))
        if not force and obj.exists() and obj.stat().st_mtime >= newest:
            continue
        obj.parent.mkdir(parents=True, exist_ok=True)
        cmd = [clang(), *strict_flags(), *OPT, *san, *incs, "-c", str(src), "-o", str(obj)]
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0:
            raise FuzzBuildError(f"building {obj.name} failed:\n{' '.join(cmd)}\n{res.stderr}")
    cmd = [clang(), *SAN_LINK, *objs, "-o", str(out), "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise FuzzBuildError(f"linking {out.name} failed:\n{' '.join(cmd)}\n{res.stderr}")
    return out


def _is_port(src: Path) -> bool:
    return src.parent == FW / "port" / "native" or src.parent == native_build.PARTS


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--harness", nargs="*", default=list(HARNESSES), choices=list(HARNESSES))
    ap.add_argument("--force", action="store_true")
    a = ap.parse_args(argv)
    try:
        for name in a.harness:
            print(f"fuzz harness {name}: {build(name, a.force)}")
    except FuzzBuildError as e:
        print(f"fuzz_build: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
