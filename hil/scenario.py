"""Scenario files (../shared/SCENARIO.md): TOML into typed, validated dataclasses.

    scn = load("hil/scenarios/waypoints_4_2.toml", overrides=["sim.seed=3"])
    scn.robot.float_depth_m, scn.obstacles[0].radius_m, scn.mission.targets_m ...

Every key has its documented default. An unknown key, a wrong type, a value out of range, a
missing file, or a [mission] with both or neither of ``waypoints`` / ``targets_m`` raises
:class:`ScenarioError`, whose message names the file and the key by its dotted path
(``obstacle.1.velocity_mps``). Overrides (``KEY=VALUE``, VALUE in TOML) are applied to the
parsed table before validation, so they are checked exactly like the file. Relative paths are
relative to the scenario file. :func:`dumps` writes a scenario back as TOML that loads equal.

Keys of our own (documented in docs/scenarios.md; none changes a meaning of SCENARIO.md):
``sim.step_s`` (lock-step slice of plant, sensors and firmware, default 0.002 s),
``pool.water_density_kgm3`` (997), ``pool.water_temp_c`` (20), ``pool.air_pressure_pa``
(101325), ``sensors.imu.baud`` / ``sensors.imu.rate_hz`` (the JY901's saved configuration at
power-on, default the factory 9600 baud, 10 Hz), ``mission.accept_m`` / ``mission.final_accept_m``
(acceptance radius written into param2 of the planned targets / of the return to the start;
0 = the robot's WP_RADIUS).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

__all__ = ["ScenarioError", "Scenario", "Sim", "Pool", "Robot", "Mission", "Obstacle",
           "Disturbance", "Imu", "Depth", "Camera", "Sensors", "Faults", "load", "loads",
           "parse_override", "apply_override", "dumps", "JY901_BAUDS", "JY901_RATES_HZ"]

#: what the JY901 can be configured to (WitMotion REG.h: BAUD codes 1..6, RRATE codes 1..11)
JY901_BAUDS = (4800, 9600, 19200, 38400, 57600, 115200)
JY901_RATES_HZ = (0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0)
HULL_RADIUS_M = 0.125   # the float depth must leave part of the sphere above the water


class ScenarioError(ValueError):
    """A scenario that cannot be run as written: ``key`` (dotted path) and ``file`` say where."""

    def __init__(self, file: str, key: str, problem: str):
        self.file, self.key, self.problem = str(file), key, problem
        super().__init__(f"{file}: {key}: {problem}" if key else f"{file}: {problem}")


# ---------------------------------------------------------------------- the typed scenario
@dataclass(frozen=True)
class Sim:
    duration_s: float = 600.0
    seed: int = 1
    backend: str = "native"
    camera: str = "render"
    avoid: str = "timing"
    step_s: float = 0.002


@dataclass(frozen=True)
class Pool:
    size_m: tuple[float, float, float] = (3.6, 2.6, 1.0)
    start_from_corner_m: tuple[float, float] = (0.5, 0.5)
    water_density_kgm3: float = 997.0
    water_temp_c: float = 20.0
    air_pressure_pa: float = 101325.0


@dataclass(frozen=True)
class Robot:
    start_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw_deg: float = 0.0
    float_depth_m: float = 0.05
    params: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Mission:
    waypoints: Path | None = None
    targets_m: tuple[tuple[float, float, float], ...] | None = None
    accept_m: float = 0.0
    final_accept_m: float = 0.0


@dataclass(frozen=True)
class Obstacle:
    shape: str = "sphere"
    position_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius_m: float = 0.125
    height_m: float | None = None
    velocity_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    path: tuple[tuple[float, float, float, float], ...] | None = None
    color_rgb: tuple[int, int, int] = (220, 40, 40)


@dataclass(frozen=True)
class Disturbance:
    current_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    force_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torque_nm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    force_sigma_n: float = 0.0
    torque_sigma_nm: float = 0.0
    tau_s: float = 2.0


@dataclass(frozen=True)
class Imu:
    angle_sigma_deg: float = 0.2
    rate_sigma_dps: float = 0.5
    accel_sigma_mps2: float = 0.02
    yaw_drift_dps: float = 0.01
    baud: int = 9600
    rate_hz: float = 10.0


@dataclass(frozen=True)
class Depth:
    sigma_m: float = 0.003


@dataclass(frozen=True)
class Camera:
    fps: float = 20.0
    hfov_deg: float = 90.0
    resolution: tuple[int, int] = (320, 240)
    velocity_sigma_mps: float = 0.0


@dataclass(frozen=True)
class Sensors:
    imu: Imu = field(default_factory=Imu)
    depth: Depth = field(default_factory=Depth)
    camera: Camera = field(default_factory=Camera)


@dataclass(frozen=True)
class Faults:
    imu_silent_at_s: float | None = None
    depth_fail_at_s: float | None = None
    camera_silent_at_s: float | None = None
    host_link_lost_at_s: float | None = None
    hang_at_s: float | None = None


@dataclass(frozen=True)
class Scenario:
    path: Path
    sim: Sim = field(default_factory=Sim)
    pool: Pool = field(default_factory=Pool)
    robot: Robot = field(default_factory=Robot)
    mission: Mission | None = None
    obstacles: tuple[Obstacle, ...] = ()
    disturbance: Disturbance = field(default_factory=Disturbance)
    sensors: Sensors = field(default_factory=Sensors)
    faults: Faults = field(default_factory=Faults)

    def pool_bounds_m(self) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
        """(x, y, z) ranges of the water in W: walls at x/y, the surface z=0 and the floor."""
        (lx, ly, lz), (cx, cy) = self.pool.size_m, self.pool.start_from_corner_m
        return (-cx, lx - cx), (-cy, ly - cy), (0.0, lz)


# ---------------------------------------------------------------------- value checkers
class _Bad(Exception):
    """Raised by a checker: the problem text; the caller adds file and key."""


def _num(v, what="a number"):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise _Bad(f"must be {what}, got {_show(v)}")
    f = float(v)
    if not math.isfinite(f):
        raise _Bad(f"must be a finite number, got {v}")
    return f


def _show(v) -> str:
    t = type(v).__name__
    s = repr(v)
    return f"{s[:40]} ({t})"


def real(lo=None, hi=None, lo_open=False, hi_open=False):
    def check(v):
        f = _num(v)
        if lo is not None and (f < lo or (lo_open and f == lo)):
            raise _Bad(f"must be {'>' if lo_open else '>='} {lo:g}, got {f:g}")
        if hi is not None and (f > hi or (hi_open and f == hi)):
            raise _Bad(f"must be {'<' if hi_open else '<='} {hi:g}, got {f:g}")
        return f
    return check


def integer(lo=None, hi=None):
    def check(v):
        if isinstance(v, bool) or not isinstance(v, int):
            raise _Bad(f"must be an integer, got {_show(v)}")
        if lo is not None and v < lo:
            raise _Bad(f"must be >= {lo}, got {v}")
        if hi is not None and v > hi:
            raise _Bad(f"must be <= {hi}, got {v}")
        return v
    return check


def choice(*options):
    def check(v):
        if not isinstance(v, str):
            raise _Bad(f"must be one of {', '.join(map(repr, options))}, got {_show(v)}")
        if v not in options:
            raise _Bad(f"must be one of {', '.join(map(repr, options))}, got {v!r}")
        return v
    return check


def one_of_numbers(options):
    def check(v):
        f = _num(v)
        if f not in options:
            raise _Bad(f"must be one of {', '.join(f'{o:g}' for o in options)}, got {f:g}")
        return type(options[0])(f) if isinstance(options[0], int) else f
    return check


def vector(n, item):
    def check(v):
        if not isinstance(v, list) or len(v) != n:
            raise _Bad(f"must be a list of {n} numbers, got {_show(v)}")
        out = []
        for i, x in enumerate(v):
            try:
                out.append(item(x))
            except _Bad as e:
                raise _Bad(f"element {i} {e}") from None
        return tuple(out)
    return check


def path_string(v):
    if not isinstance(v, str) or not v:
        raise _Bad(f"must be a file name (string), got {_show(v)}")
    return v


# The schema: section -> key -> checker (None marks a nested table of its own schema).
_SIM = {"duration_s": real(0, lo_open=True), "seed": integer(0, 2**32 - 1),
        "backend": choice("native", "avr"), "camera": choice("render", "model", "off"),
        "avoid": choice("timing", "immediate", "none"), "step_s": real(0.0002, 0.01)}
_POOL = {"size_m": vector(3, real(0, 100, lo_open=True)), "start_from_corner_m": vector(2, real(0, 100)),
         "water_density_kgm3": real(900, 1100), "water_temp_c": real(-2, 40),
         "air_pressure_pa": real(80000, 120000)}
_ROBOT = {"start_m": vector(3, real()), "yaw_deg": real(-360, 360),
          "float_depth_m": real(-HULL_RADIUS_M, HULL_RADIUS_M, lo_open=True, hi_open=True)}
_MISSION = {"waypoints": path_string, "targets_m": None, "accept_m": real(0, 5), "final_accept_m": real(0, 5)}
_OBSTACLE = {"shape": choice("sphere", "hemisphere", "cylinder"), "position_m": vector(3, real()),
             "radius_m": real(0, 10, lo_open=True), "height_m": real(0, 100, lo_open=True),
             "velocity_mps": vector(3, real(-10, 10)), "path": None,
             "color_rgb": vector(3, integer(0, 255))}
_DIST = {"current_mps": vector(3, real(-5, 5)), "force_n": vector(3, real(-100, 100)),
         "torque_nm": vector(3, real(-10, 10)), "force_sigma_n": real(0, 100),
         "torque_sigma_nm": real(0, 10), "tau_s": real(0, 1e4, lo_open=True)}
_IMU = {"angle_sigma_deg": real(0, 90), "rate_sigma_dps": real(0, 1000), "accel_sigma_mps2": real(0, 100),
        "yaw_drift_dps": real(-10, 10), "baud": one_of_numbers(JY901_BAUDS),
        "rate_hz": one_of_numbers(JY901_RATES_HZ)}
_DEPTH = {"sigma_m": real(0, 10)}
_CAMERA = {"fps": real(0, 200, lo_open=True), "hfov_deg": real(0, 180, lo_open=True, hi_open=True),
           "resolution": vector(2, integer(1, 4096)), "velocity_sigma_mps": real(0, 10)}
_FAULTS = {k: real(0) for k in ("imu_silent_at_s", "depth_fail_at_s", "camera_silent_at_s",
                                "host_link_lost_at_s", "hang_at_s")}
_TOP = ("sim", "pool", "robot", "mission", "obstacle", "disturbance", "sensors", "faults")
_PARAM_NAME_MAX = 16  # MAVLink param_id


def _table(file, key, v):
    if not isinstance(v, dict):
        raise ScenarioError(file, key, f"must be a table, got {_show(v)}")
    return v


def _section(file, prefix, raw: dict, schema: dict, skip=()) -> dict:
    out = {}
    for k, v in raw.items():
        key = f"{prefix}.{k}"
        if k not in schema:
            raise ScenarioError(file, key, f"unknown key (known: {', '.join(sorted(schema))})")
        if k in skip:
            continue
        try:
            out[k] = schema[k](v)
        except _Bad as e:
            raise ScenarioError(file, key, str(e)) from None
    return out


def _points(file, key, v, n, what):
    if not isinstance(v, list) or not v:
        raise ScenarioError(file, key, f"must be a non-empty list of [{what}] points, got {_show(v)}")
    check = vector(n, real())
    out = []
    for i, p in enumerate(v):
        try:
            out.append(check(p))
        except _Bad as e:
            raise ScenarioError(file, f"{key}.{i}", str(e)) from None
    return tuple(out)


def _validate(doc: dict, path: Path) -> Scenario:
    file = str(path)
    for k in doc:
        if k not in _TOP:
            raise ScenarioError(file, k, f"unknown section (known: {', '.join(_TOP)})")
    sim = Sim(**_section(file, "sim", _table(file, "sim", doc.get("sim", {})), _SIM))
    pool = Pool(**_section(file, "pool", _table(file, "pool", doc.get("pool", {})), _POOL))
    (lx, ly, lz), (cx, cy) = pool.size_m, pool.start_from_corner_m
    if cx > lx or cy > ly:
        raise ScenarioError(file, "pool.start_from_corner_m", f"{[cx, cy]} lies outside the pool {[lx, ly]}")
    bounds = ((-cx, lx - cx), (-cy, ly - cy), (-HULL_RADIUS_M, lz))

    rraw = _table(file, "robot", doc.get("robot", {}))
    rob = _section(file, "robot", rraw, dict(_ROBOT, params=None), skip=("params",))
    if "params" in rraw:
        params = {}
        for name, v in _table(file, "robot.params", rraw["params"]).items():
            key = f"robot.params.{name}"
            if not name or len(name) > _PARAM_NAME_MAX or not name.isascii():
                raise ScenarioError(file, key, f"a parameter name is 1..{_PARAM_NAME_MAX} ASCII characters")
            try:
                params[name] = _num(v)
            except _Bad as e:
                raise ScenarioError(file, key, str(e)) from None
        rob["params"] = params
    robot = Robot(**rob)
    for i, (c, (lo, hi)) in enumerate(zip(robot.start_m, bounds)):
        if not lo <= c <= hi:
            raise ScenarioError(file, "robot.start_m", f"element {i} = {c:g} lies outside the pool ({lo:g} .. {hi:g})")

    mission = None
    if "mission" in doc:
        mraw = _table(file, "mission", doc["mission"])
        m = _section(file, "mission", mraw, _MISSION, skip=("targets_m",))
        has_w, has_t = "waypoints" in mraw, "targets_m" in mraw
        if has_w == has_t:
            raise ScenarioError(file, "mission", "needs exactly one of waypoints / targets_m, found "
                                + ("both" if has_w else "neither"))
        if has_w:
            wp = Path(m["waypoints"])
            wp = wp if wp.is_absolute() else path.parent / wp
            if not wp.is_file():
                raise ScenarioError(file, "mission.waypoints", f"no such file: {wp}")
            from sur import wpl
            from sur.errors import SurError
            try:
                wpl.read(wp)
            except SurError as e:
                raise ScenarioError(file, "mission.waypoints", str(e)) from None
            m["waypoints"] = wp
        else:
            m["targets_m"] = _points(file, "mission.targets_m", mraw["targets_m"], 3, "x, y, z")
        mission = Mission(**m)

    obstacles = []
    oraw = doc.get("obstacle", [])
    if not isinstance(oraw, list):
        raise ScenarioError(file, "obstacle", "must be an array of tables ([[obstacle]])")
    for i, o in enumerate(oraw):
        pre = f"obstacle.{i}"
        o = _table(file, pre, o)
        ob = _section(file, pre, o, _OBSTACLE, skip=("path",))
        if "position_m" not in o and "path" not in o:
            raise ScenarioError(file, f"{pre}.position_m", "required (or a path)")
        if "path" in o:
            if "velocity_mps" in o:
                raise ScenarioError(file, f"{pre}.path", "give either velocity_mps or path, not both")
            pts = _points(file, f"{pre}.path", o["path"], 4, "t_s, x, y, z")
            for k in range(1, len(pts)):
                if pts[k][0] <= pts[k - 1][0]:
                    raise ScenarioError(file, f"{pre}.path.{k}", "times must increase")
            ob["path"] = pts
            ob.setdefault("position_m", pts[0][1:])
        if "height_m" in o and ob.get("shape", "sphere") != "cylinder":
            raise ScenarioError(file, f"{pre}.height_m", "only a cylinder has a height")
        obstacles.append(Obstacle(**ob))

    dist = Disturbance(**_section(file, "disturbance", _table(file, "disturbance", doc.get("disturbance", {})), _DIST))
    sraw = _table(file, "sensors", doc.get("sensors", {}))
    _section(file, "sensors", sraw, {"imu": None, "depth": None, "camera": None}, skip=("imu", "depth", "camera"))
    sensors = Sensors(
        imu=Imu(**_section(file, "sensors.imu", _table(file, "sensors.imu", sraw.get("imu", {})), _IMU)),
        depth=Depth(**_section(file, "sensors.depth", _table(file, "sensors.depth", sraw.get("depth", {})), _DEPTH)),
        camera=Camera(**_section(file, "sensors.camera", _table(file, "sensors.camera", sraw.get("camera", {})), _CAMERA)))
    faults = Faults(**_section(file, "faults", _table(file, "faults", doc.get("faults", {})), _FAULTS))
    return Scenario(path=path, sim=sim, pool=pool, robot=robot, mission=mission, obstacles=tuple(obstacles),
                    disturbance=dist, sensors=sensors, faults=faults)


# ---------------------------------------------------------------------- overrides
def parse_override(text: str, file: str = "<scenario>") -> tuple[str, Any]:
    """``KEY=VALUE`` -> (dotted key, TOML value). Raises ScenarioError."""
    key, eq, value = text.partition("=")
    key = key.strip()
    if not eq or not key:
        raise ScenarioError(file, key, f"--set wants KEY=VALUE, got {text!r}")
    try:
        return key, tomllib.loads(f"v = {value.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        raise ScenarioError(file, key, f"value {value.strip()!r} is not TOML (strings need quotes: "
                                       f"--set '{key}=\"...\"')") from None


def apply_override(doc: dict, key: str, value, file: str = "<scenario>") -> None:
    """Sets the dotted ``key`` in the parsed document (tables created as needed; a list
    element is named by its index, ``obstacle.1.radius_m``)."""
    parts = key.split(".")
    if any(not p for p in parts):
        raise ScenarioError(file, key, "empty part in the dotted key")
    node: Any = doc
    for depth, p in enumerate(parts[:-1]):
        here = ".".join(parts[:depth + 1])
        if isinstance(node, list):
            if not p.isdigit() or int(p) >= len(node):
                raise ScenarioError(file, key, f"--set: {here}: no element {p} (the list has {len(node)})")
            node = node[int(p)]
        elif isinstance(node, dict):
            if p not in node:
                node[p] = [] if (p == "obstacle" and depth == 0) else {}
            node = node[p]
        else:
            raise ScenarioError(file, key, f"{here} is a value, not a table")
    last = parts[-1]
    if isinstance(node, list):
        if not last.isdigit() or int(last) >= len(node):
            raise ScenarioError(file, key, f"--set: no element {last} (the list has {len(node)})")
        node[int(last)] = value
    elif isinstance(node, dict):
        node[last] = value
    else:
        raise ScenarioError(file, key, f"{'.'.join(parts[:-1])} is a value, not a table")


# ---------------------------------------------------------------------- entry points
def loads(text: str, path="<scenario>", overrides=()) -> Scenario:
    """Parse scenario TOML text; ``path`` names it in errors and anchors relative paths."""
    path = Path(path)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(str(path), "", f"not valid TOML: {e}") from None
    for o in overrides:
        k, v = o if isinstance(o, tuple) else parse_override(o, str(path))
        apply_override(doc, k, v, str(path))
    return _validate(doc, path)


def load(path, overrides=()) -> Scenario:
    """Read and validate a scenario file; overrides are ``"KEY=VALUE"`` strings or (key, value)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(str(path), "", "no such file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ScenarioError(str(path), "", f"cannot read: {e}") from None
    return loads(text, path, overrides)


# ---------------------------------------------------------------------- writing back
def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (str, Path)):
        s = str(v).replace("\\", "\\\\").replace('"', '\\"')
        return f'"{s}"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {v!r} as TOML")


def _toml_key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() and k.isascii() else _toml_value(k)


def _items(obj, skip_none=True):
    for f in fields(obj):
        v = getattr(obj, f.name)
        if v is None and skip_none:
            continue
        yield f.name, v


def dumps(scn: Scenario) -> str:
    """The scenario as TOML (every key written, so defaults are explicit); paths absolute."""
    out = []
    for name in ("sim", "pool", "robot"):
        out.append(f"[{name}]")
        out += [f"{k} = {_toml_value(v)}" for k, v in _items(getattr(scn, name))]
        out.append("")
    if scn.mission is not None:
        out.append("[mission]")
        out += [f"{k} = {_toml_value(v)}" for k, v in _items(scn.mission)]
        out.append("")
    for o in scn.obstacles:
        out.append("[[obstacle]]")
        for k, v in _items(o):
            if k == "velocity_mps" and o.path is not None:
                continue
            out.append(f"{k} = {_toml_value(v)}")
        out.append("")
    out.append("[disturbance]")
    out += [f"{k} = {_toml_value(v)}" for k, v in _items(scn.disturbance)]
    out.append("")
    for name in ("imu", "depth", "camera"):
        out.append(f"[sensors.{name}]")
        out += [f"{k} = {_toml_value(v)}" for k, v in _items(getattr(scn.sensors, name))]
        out.append("")
    out.append("[faults]")
    out += [f"{k} = {_toml_value(v)}" for k, v in _items(scn.faults)]
    return "\n".join(out) + "\n"
