"""The SUR MAVLink dialect as a Python module, loaded by path.

The module is generated from ``firmware/protocol/sur.xml`` by pymavlink's mavgen
(``tools/gen_mavlink.py``, ``make mavlink``) into ``build/gen/python/sur_mavlink.py``; it is
never committed. :func:`load` imports that file with importlib under its own name
``sur_mavlink`` and nothing else: no ``MAVLINK_DIALECT``, no ``pymavlink.mavutil``, no
module-global dialect switching. When the file is missing or older than ``sur.xml`` it is
regenerated first (the Python part only, written atomically, so a firmware build reading
``build/gen/c`` at the same time is not disturbed).

The environment variable ``SUR_MAVLINK_MODULE=path`` names a ready generated module to use
instead; it is loaded as is and never regenerated.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import os
import sys
import tempfile
import threading
from pathlib import Path
from types import ModuleType

from .errors import SurError

MODULE_NAME = "sur_mavlink"
ENV_MODULE = "SUR_MAVLINK_MODULE"

_lock = threading.Lock()


def repo_root() -> Path:
    """The checkout this package lives in (host/sur/dialect.py -> the repository root)."""
    return Path(__file__).resolve().parents[2]


def xml_path() -> Path:
    return repo_root() / "firmware" / "protocol" / "sur.xml"


def default_module_path() -> Path:
    return repo_root() / "build" / "gen" / "python" / f"{MODULE_NAME}.py"


def _stale(module: Path, xml: Path) -> bool:
    if not module.exists():
        return True
    return xml.exists() and module.stat().st_mtime < xml.stat().st_mtime


def generate(xml: Path, out: Path) -> None:
    """Generate the Python module of dialect ``xml`` into the file ``out``.

    Uses tools/gen_mavlink.py itself (its include files and mavgen options) into a temporary
    folder, then renames the Python module into place. mavgen's console chatter is captured
    and reported only when it fails.
    """
    tool = repo_root() / "tools" / "gen_mavlink.py"
    if not tool.exists():
        raise SurError(f"cannot generate the MAVLink dialect: {tool} not found")
    if not xml.exists():
        raise SurError(f"cannot generate the MAVLink dialect: {xml} not found")
    spec = importlib.util.spec_from_file_location("_sur_gen_mavlink", tool)
    gen = importlib.util.module_from_spec(spec)
    chatter = io.StringIO()
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=".gen-", dir=out.parent) as tmp:
        try:
            with contextlib.redirect_stdout(chatter), contextlib.redirect_stderr(chatter):
                spec.loader.exec_module(gen)
                rc = gen.main(["--xml", str(xml), "--out", tmp])
        except Exception as e:  # mavgen raises plain exceptions on bad XML
            rc = f"{type(e).__name__}: {e}"
        if rc != 0:
            tail = " | ".join(chatter.getvalue().strip().splitlines()[-3:])
            raise SurError(f"cannot generate the MAVLink dialect from {xml}: {rc} {tail}".rstrip())
        os.replace(os.path.join(tmp, "python", f"{MODULE_NAME}.py"), out)


def module_path() -> Path:
    env = os.environ.get(ENV_MODULE)
    return Path(env) if env else default_module_path()


def load() -> ModuleType:
    """The generated dialect module (``MAVLink``, ``MAVLink_*_message``, enums, constants).

    Loaded once per path and then reused (kept in ``sys.modules['sur_mavlink']``).
    Raises :class:`SurError` when it can be neither found nor generated.
    """
    path = module_path()
    with _lock:
        if os.environ.get(ENV_MODULE):
            if not path.exists():
                raise SurError(f"{ENV_MODULE}={path}: no such file")
        elif _stale(path, xml_path()):
            generate(xml_path(), path)
        resolved = str(path.resolve())
        mod = sys.modules.get(MODULE_NAME)
        if mod is not None and getattr(mod, "__file__", None) == resolved \
                and getattr(mod, "_sur_mtime", None) == path.stat().st_mtime:
            return mod
        spec = importlib.util.spec_from_file_location(MODULE_NAME, resolved)
        if spec is None:
            raise SurError(f"cannot load the MAVLink dialect module {path}")
        mod = importlib.util.module_from_spec(spec)
        try:
            spec.loader.exec_module(mod)
        except Exception as e:
            raise SurError(f"cannot load the MAVLink dialect module {path}: {type(e).__name__}: {e}") from None
        if not hasattr(mod, "MAVLink") or not hasattr(mod, "MAVLink_mission_item_int_message"):
            raise SurError(f"{path} is not a generated MAVLink dialect module")
        mod._sur_mtime = path.stat().st_mtime
        sys.modules[MODULE_NAME] = mod
        return mod
