"""Loader of the compiled hot loops (see build_ext.py); builds them on first use."""

from __future__ import annotations

import importlib.machinery
import importlib.util
import threading

from ..errors import SurError
from . import build_ext

_lock = threading.Lock()
_cached = None


def _find(out_dir, name):
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        p = out_dir / (name + suffix)
        if p.exists():
            return p
    return None


def load():
    """(ffi, lib) of the extension for the current C source, building it when missing."""
    global _cached
    with _lock:
        if _cached is not None:
            return _cached
        out_dir = build_ext.default_out_dir()
        name = build_ext.module_name()
        path = _find(out_dir, name)
        if path is None:
            try:
                path = build_ext.build(out_dir)
            except Exception as e:  # compiler missing or failing: say what to run
                raise SurError(f"the planner's C extension could not be built ({e}); "
                               f"run 'python -m sur.plan.build_ext' to see why") from e
        spec = importlib.util.spec_from_file_location(name, path)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        _cached = (mod.ffi, mod.lib)
        return _cached
