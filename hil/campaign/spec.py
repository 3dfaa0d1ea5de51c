"""Campaign files (SCENARIO.md "A campaign file", docs/scenarios.md "Campaigns"): TOML into cells.

    spec = load_campaign("hil/scenarios/campaigns/head_on.toml")
    for cell in spec.cells: cell.overrides -> [(dotted key, value)], cell.coords -> {column: TOML text}

SCENARIO.md's keys: ``base`` (a scenario file, relative to the campaign file), ``trials`` (per
cell), ``seed`` (trial i of every cell uses seed + i), ``[grid]`` (dotted key -> list of values;
the cells are the product). Our extensions (none changes a meaning of SCENARIO.md):

- ``[[variant]]``: tables ``{name = "timing k=1.5", "sim.avoid" = "timing",
  "robot.params.AVOID_K" = 1.5}``, one more axis of the product whose entries set several keys
  at once (method variants that are not a product: 5 variants, not 9 cells);
- ``[[axis.NAME]]``: more such axes, each a list of tables with a ``name`` (e.g. an obstacle
  speed that sets a path), crossed with the rest;
- ``[jitter]``: dotted key -> half-widths, a uniform offset drawn per trial from the trial's
  seed (the same for trial i of every cell: common random numbers) and added to the cell's
  value (a list of points gets the same offset on every point);
- ``timeout_s`` (wall seconds per trial, default 300): a trial over it is recorded as an error;
- ``baseline`` (default true): run the base without its obstacles once per seed, for the extra
  path and time.

Every cell is loaded (base + overrides) here, so a bad value is an error before anything runs;
errors are :class:`hil.scenario.ScenarioError` naming the campaign file and the key
(``grid."sim.avoid"``, ``variant.2.robot.params.AVOID_K``).
"""

from __future__ import annotations

import itertools
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hil.scenario import ScenarioError, _toml_value, load

__all__ = ["Campaign", "Cell", "load_campaign", "loads_campaign", "toml_text", "jitter_for", "trial_overrides",
           "BASELINE_OVERRIDES", "set_args"]

_TOP = ("base", "trials", "seed", "grid", "variant", "axis", "jitter", "timeout_s", "baseline")
BASELINE_OVERRIDES = [("obstacle", [])]    # the base without its [[obstacle]]s
DEFAULT_TIMEOUT_S = 300.0


def toml_text(v) -> str:
    """A value as TOML text (floats with repr), as trials.csv and --set write it."""
    return _toml_value(v)


@dataclass(frozen=True)
class Cell:
    index: int
    overrides: tuple[tuple[str, Any], ...]      # in application order: grid, then each axis
    coords: dict                                # column -> text: grid keys as TOML, axes by name
    avoid: str                                  # the cell's sim.avoid after its overrides
    method_axis_value: str | None = None        # the value of the axis that sets sim.avoid

    @property
    def label(self) -> str:
        return ", ".join(f"{k}={v}" for k, v in self.coords.items()) or "base"


@dataclass(frozen=True)
class Campaign:
    path: Path
    base: Path
    trials: int
    seed: int
    grid: dict                                  # key -> list of values
    axes: dict                                  # axis name -> list of (name, {key: value})
    jitter: dict                                # key -> half-widths (list or float)
    timeout_s: float
    baseline: bool
    cells: tuple[Cell, ...] = field(default_factory=tuple)
    method_axis: str | None = None              # the column whose values are the methods

    @property
    def columns(self) -> list[str]:
        return list(self.grid) + list(self.axes)

    def seeds(self) -> list[int]:
        return [self.seed + i for i in range(self.trials)]


def _err(file, key, problem):
    return ScenarioError(str(file), key, problem)


def _quote(key: str) -> str:
    return f'"{key}"' if "." in key else key


def loads_campaign(text: str, path) -> Campaign:
    path = Path(path)
    file = str(path)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise _err(file, "", f"not valid TOML: {e}") from None
    for k in doc:
        if k not in _TOP:
            raise _err(file, k, f"unknown key (known: {', '.join(_TOP)})")
    if "base" not in doc:
        raise _err(file, "base", "required (the scenario file the trials run)")
    if not isinstance(doc["base"], str) or not doc["base"]:
        raise _err(file, "base", f"must be a file name (string), got {doc['base']!r}")
    base = Path(doc["base"])
    base = (base if base.is_absolute() else path.parent / base).resolve()
    if not base.is_file():
        raise _err(file, "base", f"no such file: {base}")
    if "trials" not in doc:
        raise _err(file, "trials", "required (trials per cell)")
    trials = doc["trials"]
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise _err(file, "trials", f"must be an integer >= 1, got {trials!r}")
    seed = doc.get("seed", 1)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0 or seed + trials - 1 > 2**32 - 1:
        raise _err(file, "seed", f"must be an integer >= 0 with seed + trials - 1 <= 2**32 - 1, got {seed!r}")
    timeout_s = doc.get("timeout_s", DEFAULT_TIMEOUT_S)
    if isinstance(timeout_s, bool) or not isinstance(timeout_s, (int, float)) or not timeout_s > 0:
        raise _err(file, "timeout_s", f"must be a number > 0, got {timeout_s!r}")
    baseline = doc.get("baseline", True)
    if not isinstance(baseline, bool):
        raise _err(file, "baseline", f"must be true or false, got {baseline!r}")

    grid = doc.get("grid", {})
    if not isinstance(grid, dict):
        raise _err(file, "grid", "must be a table of dotted key -> list of values")
    for k, vals in grid.items():
        if not isinstance(vals, list) or not vals:
            raise _err(file, f"grid.{_quote(k)}", f"must be a non-empty list of values, got {vals!r}")

    axes: dict[str, list] = {}
    raw_axes = []
    if "variant" in doc:
        raw_axes.append(("variant", "variant", doc["variant"]))
    ax = doc.get("axis", {})
    if not isinstance(ax, dict):
        raise _err(file, "axis", "must be a table of NAME -> array of tables ([[axis.NAME]])")
    for name, entries in ax.items():
        if name == "variant" or name in grid:
            raise _err(file, f"axis.{name}", "name clashes with another column")
        raw_axes.append((f"axis.{name}", name, entries))
    for where, name, entries in raw_axes:
        if not isinstance(entries, list) or not entries or not all(isinstance(e, dict) for e in entries):
            raise _err(file, where, f"must be a non-empty array of tables ([[{where}]])")
        seen = set()
        out = []
        for i, e in enumerate(entries):
            nm = e.get("name")
            if not isinstance(nm, str) or not nm:
                raise _err(file, f"{where}.{i}.name", "required: a non-empty string naming the entry")
            if nm in seen:
                raise _err(file, f"{where}.{i}.name", f"duplicate name {nm!r}")
            seen.add(nm)
            keys = {k: v for k, v in e.items() if k != "name"}
            for k in keys:
                if k in grid:
                    raise _err(file, f"{where}.{i}.{k}", "also a grid key: set a key in one place")
            out.append((nm, keys))
        axes[name] = out

    jitter = doc.get("jitter", {})
    if not isinstance(jitter, dict):
        raise _err(file, "jitter", "must be a table of dotted key -> half-widths")
    for k, v in jitter.items():
        ok = (isinstance(v, (int, float)) and not isinstance(v, bool) and v >= 0) or (
            isinstance(v, list) and v and all(isinstance(x, (int, float)) and not isinstance(x, bool) and x >= 0
                                              for x in v))
        if not ok:
            raise _err(file, f"jitter.{_quote(k)}", f"must be a number >= 0 or a list of them, got {v!r}")

    # which column sets sim.avoid: the method axis (for the paired test)
    method_axis = None
    if "sim.avoid" in grid:
        method_axis = "sim.avoid"
    for name, entries in axes.items():
        if any("sim.avoid" in keys for _, keys in entries):
            if method_axis is not None:
                raise _err(file, name, "sim.avoid is set by more than one axis")
            method_axis = name

    camp = Campaign(path=path, base=base, trials=trials, seed=seed, grid=grid, axes=axes, jitter=jitter,
                    timeout_s=float(timeout_s), baseline=baseline, method_axis=method_axis)
    cells = []
    grid_items = [[(k, v) for v in vals] for k, vals in grid.items()]
    axis_items = [[(name, nm, keys) for nm, keys in entries] for name, entries in axes.items()]
    for idx, combo in enumerate(itertools.product(*grid_items, *axis_items)):
        overrides, coords, source = [], {}, {}
        for j, c in enumerate(combo):
            if j < len(grid_items):
                k, v = c
                overrides.append((k, v))
                coords[k] = toml_text(v)
                source[k] = f"grid.{_quote(k)}"
            else:
                name, nm, keys = c
                coords[name] = nm
                i = [e[0] for e in axes[name]].index(nm)
                where = "variant" if name == "variant" else f"axis.{name}"
                for k, v in keys.items():
                    overrides.append((k, v))
                    source[k] = f"{where}.{i}.{k}"
        scn = _check(camp, overrides, source, seed)
        if jitter:                                   # the widest offsets must still load
            for sign in (1.0, -1.0):
                _check(camp, overrides + _jitter_values(camp, overrides, sign), source, seed,
                       what="jitter")
        method_value = coords.get(method_axis) if method_axis else None
        cells.append(Cell(index=idx, overrides=tuple(overrides), coords=coords, avoid=scn.sim.avoid,
                          method_axis_value=method_value))
    if camp.baseline:
        _check(camp, list(BASELINE_OVERRIDES), {}, seed)
    return Campaign(**{**camp.__dict__, "cells": tuple(cells)})


def _check(camp: Campaign, overrides, source, seed, what=None):
    try:
        return load(camp.base, list(overrides) + [("sim.seed", seed)])
    except ScenarioError as e:
        key = e.key
        where = source.get(key)
        if where is None:        # a key inside an overridden value: its longest prefix
            for k, src in source.items():
                if key.startswith(k + "."):
                    where = src + key[len(k):]
                    break
        if what == "jitter":
            where = next((f"jitter.{_quote(k)}" for k in camp.jitter if key == k or key.startswith(k + ".")),
                         where)
        raise _err(camp.path, where or key, f"{e.problem} (in {e.file})") from None


def _value_at(camp: Campaign, overrides, key: str):
    """The cell's value of a dotted key: from its overrides, else from the base file."""
    for k, v in reversed(list(overrides)):
        if k == key:
            return v
        if key.startswith(k + "."):
            node = v
            for p in key[len(k) + 1:].split("."):
                node = node[int(p)] if isinstance(node, list) else node[p]
            return node
    node: Any = tomllib.loads(camp.base.read_text())
    try:
        for p in key.split("."):
            node = node[int(p)] if isinstance(node, list) else node[p]
    except (KeyError, IndexError, ValueError, TypeError):
        raise _err(camp.path, f"jitter.{_quote(key)}", "the base scenario (or the cell) has no such value") from None
    return node


def _offset(value, offs: np.ndarray, where, camp):
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if offs.size != 1:
            raise _err(camp.path, where, "a number gets one half-width")
        return float(value) + float(offs[0])
    if isinstance(value, list) and value and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                 for x in value):
        if offs.size == 1:
            offs = np.repeat(offs, len(value))
        if offs.size != len(value):
            raise _err(camp.path, where, f"needs {len(value)} half-widths, got {offs.size}")
        return [float(x) + float(o) for x, o in zip(value, offs)]
    if isinstance(value, list) and value and all(isinstance(x, list) for x in value):
        return [_offset(x, offs, where, camp) for x in value]
    raise _err(camp.path, where, f"can only jitter numbers and lists of numbers, not {value!r}")


def _jitter_values(camp: Campaign, overrides, draw) -> list:
    """The jittered values for one trial: ``draw`` is the uniform draw in [-1, 1] per key and
    component (a float sign for the validation of the extremes)."""
    out = []
    for j, (key, hw) in enumerate(camp.jitter.items()):
        hw = np.atleast_1d(np.asarray(hw, dtype=float))
        if isinstance(draw, float):
            u = np.full(hw.shape, draw)
        else:
            u = draw[j][:hw.size]
        offs = np.round(hw * u, 6) + 0.0          # short, exact TOML text (and no -0.0)
        out.append((key, _offset(_value_at(camp, overrides, key), offs, f"jitter.{_quote(key)}", camp)))
    return out


def jitter_for(camp: Campaign, cell: Cell, seed: int) -> list:
    """The trial's jittered values [(key, value)], drawn from its seed only (common random
    numbers: the same offsets in every cell)."""
    if not camp.jitter:
        return []
    rng = np.random.default_rng([seed, 0x7A11E5])
    draws = [rng.uniform(-1.0, 1.0, size=max(16, np.size(hw))) for hw in camp.jitter.values()]
    return _jitter_values(camp, cell.overrides, draws)


def trial_overrides(camp: Campaign, cell: Cell, seed: int) -> list:
    """Everything `sur-sim run BASE --seed SEED --set ...` needs for this trial, in order (a
    key set again later, e.g. a jittered path, is given once, with its last value)."""
    ov = list(cell.overrides) + jitter_for(camp, cell, seed)
    last = {k: i for i, (k, _) in enumerate(ov)}
    return [(k, v) for i, (k, v) in enumerate(ov) if last[k] == i]


def load_campaign(path) -> Campaign:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise _err(path, "", "no such file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise _err(path, "", f"cannot read: {e}") from None
    return loads_campaign(text, path)


def set_args(overrides) -> list[str]:
    """The overrides as `--set KEY=VALUE` arguments (VALUE as TOML)."""
    return [f"{k}={toml_text(v)}" for k, v in overrides]

