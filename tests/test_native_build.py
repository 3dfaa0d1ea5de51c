"""The native build is the robot's core, not a test variant of it."""

from __future__ import annotations

import ctypes
import os
import re
from pathlib import Path

import pytest

from hil.backends import native_build

CORE = Path(native_build.FW) / "core"


def test_core_has_no_platform_or_test_conditionals():
    """One source, every build: no #ifdef TEST / __AVR__ / NATIVE branches in core/."""
    offenders = []
    for f in sorted(CORE.glob("*.[ch]")):
        for n, line in enumerate(f.read_text().splitlines(), 1):
            if re.match(r"\s*#\s*(if|ifdef|ifndef|elif)\b", line) and not re.match(r"\s*#\s*ifndef\s+SUR_\w+_H\b", line):
                offenders.append(f"{f.name}:{n}: {line.strip()}")
    assert offenders == []


def test_core_includes_no_hardware_header():
    bad = [f.name for f in CORE.glob("*.[ch]") if re.search(r"#\s*include\s*<avr/", f.read_text())]
    assert bad == []


def test_native_build_compiles_every_core_file():
    assert {p.name for p in native_build.sources() if p.parent == CORE} == {p.name for p in CORE.glob("*.c")}


@pytest.mark.native
def test_the_requested_variant_is_the_one_running(native_robot):
    """Under `make test`'s sanitizer pass the asan build must be the one loaded (and ASan live)."""
    from hil.backends import native

    variant = os.environ.get("SUR_NATIVE_VARIANT", "plain")
    mod = native._modules[variant]
    assert Path(mod.__file__).parent == native_build.VARIANTS[variant]["dir"]
    has_asan = hasattr(ctypes.CDLL(None), "__asan_init")
    assert has_asan == (variant == "asan")


def test_concurrent_builds_build_once_and_never_overlap(tmp_path, monkeypatch):
    """A campaign's workers each power on a native backend; after a source changed, two of
    them rebuilt at once and one loaded the other's half-written extension ("file too
    short", 3 of 300 trials failed). The build runs under a lock on the variant's directory
    and the second caller, waiting on it, finds the extension up to date."""
    import threading
    import time

    built = []
    state = {"fresh": False, "inside": 0, "overlap": False}
    monkeypatch.setitem(native_build.VARIANTS, "t", {"dir": tmp_path, "module": "_t"})
    monkeypatch.setattr(native_build, "ensure_generated", lambda: None)
    monkeypatch.setattr(native_build, "up_to_date", lambda variant: state["fresh"])
    monkeypatch.setattr(native_build, "built_module", lambda variant: tmp_path / "_t.so")

    def fake_build(v, out):
        state["inside"] += 1
        state["overlap"] |= state["inside"] > 1
        time.sleep(0.3)
        built.append(out)
        state["fresh"] = True
        state["inside"] -= 1
        return out / "_t.so"

    monkeypatch.setattr(native_build, "_build_locked", fake_build)
    threads = [threading.Thread(target=native_build.build, args=("t",)) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    assert not any(t.is_alive() for t in threads)
    assert built == [tmp_path] and not state["overlap"]
