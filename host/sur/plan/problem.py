"""The planning problem: targets in the world frame W, the start, the distance matrix.

A problem has ``N = n + 1`` nodes: node 0 is the start (the origin of W by default) and
node ``i`` (1..n) is row ``i - 1`` of the targets file. Tours are numpy arrays of the N
node indices that begin with node 0; the robot swims them in order and closes the loop
back to node 0. Distances are 3D Euclidean, metres.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputFileError, UsageError
from ..fileio import read_text

HEADER = ("x_m", "y_m", "z_m")
#: The pool volume of the paper's simulations (250 x 150 x 30 cm), metres in W.
VOLUME_M = (2.5, 1.5, 0.3)


def paper_cm_to_w(p):
    """A paper point (x, y, z) in cm, depth negative, to W metres (z positive down)."""
    x, y, z = p
    return (x / 100.0, y / 100.0, -z / 100.0)


#: Section 4.3: the six pool targets A..F.
POOL_6 = np.array([paper_cm_to_w(p) for p in (
    (250, 0, 0), (250, 0, -30), (250, 150, 0), (250, 150, -30), (0, 150, 0), (0, 150, -30))])
#: Section 4.3: the "12 target points" experiment lists ten points, A..I and K.
POOL_12 = np.array([paper_cm_to_w(p) for p in (
    (125, 0, 0), (125, 0, -30), (250, 0, -30), (250, 0, 0), (250, 150, 0), (250, 150, -30),
    (125, 150, -30), (125, 150, 0), (0, 150, -30), (0, 0, -30))])


def random_targets(n: int, rng: np.random.Generator, volume_m=VOLUME_M) -> np.ndarray:
    """n targets uniform in the box [0, vx] x [0, vy] x [0, vz] of W."""
    return rng.random((n, 3)) * np.asarray(volume_m, dtype=float)


@dataclass
class Problem:
    """Start + targets and everything derived from them (cached)."""

    points: np.ndarray  # (N, 3), row 0 the start
    _nn: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        from scipy.spatial.distance import cdist

        self.points = np.ascontiguousarray(self.points, dtype=float)
        self.d = np.ascontiguousarray(cdist(self.points, self.points))

    @classmethod
    def from_targets(cls, targets, start=(0.0, 0.0, 0.0)) -> "Problem":
        t = np.asarray(targets, dtype=float).reshape(-1, 3)
        return cls(np.vstack([np.asarray(start, dtype=float).reshape(1, 3), t]))

    @property
    def n_nodes(self) -> int:
        return len(self.points)

    @property
    def n_targets(self) -> int:
        return len(self.points) - 1

    def length(self, tour) -> float:
        """Length of the closed tour, metres."""
        t = np.asarray(tour)
        return float(self.d[t, np.roll(t, -1)].sum())

    def lengths(self, tours) -> np.ndarray:
        """Lengths of the closed tours, one per row."""
        t = np.asarray(tours)
        return self.d[t, np.roll(t, -1, axis=1)].sum(axis=1)

    def neighbours(self, k: int) -> np.ndarray:
        """(N, k') int32 nearest-neighbour lists, nearest first, k' = min(k, N - 1)."""
        k = max(1, min(k, self.n_nodes - 1))
        if k not in self._nn:
            d = self.d.copy()
            np.fill_diagonal(d, np.inf)
            idx = np.argsort(d, axis=1, kind="stable")[:, :k]
            self._nn[k] = np.ascontiguousarray(idx, dtype=np.int32)
        return self._nn[k]


def canonical(tour) -> np.ndarray:
    """The tour rotated to begin at node 0 (the start), as int64."""
    t = np.asarray(tour, dtype=np.int64)
    i = int(np.flatnonzero(t == 0)[0])
    return np.roll(t, -i)


def parse_targets(text: str, name: str = "<targets>") -> np.ndarray:
    """Parse a targets CSV (header ``x_m,y_m,z_m``, one target a row) into an (n, 3) array.

    Raises InputFileError naming the file and the line for an empty file, a wrong header,
    a missing, non-numeric or non-finite cell, and duplicate targets.
    """
    # Universal newlines (a lone CR ends a line, as old spreadsheets write); the line number
    # of a row is where it starts (a quoted cell may span lines).
    reader = csv.reader(io.StringIO(text, newline=None))
    lines = []
    start = 1
    try:
        for r in reader:
            if any(c.strip() for c in r):
                lines.append((start, r))
            start = reader.line_num + 1
    except csv.Error as e:
        raise InputFileError(f"{name}:{reader.line_num}: not CSV: {e}") from None
    if not lines:
        raise InputFileError(f"{name}: empty file, expected the header {','.join(HEADER)}")
    lineno, head = lines[0]
    if tuple(c.strip() for c in head) != HEADER:
        raise InputFileError(f"{name}:{lineno}: expected the header {','.join(HEADER)}, "
                             f"found {','.join(head)[:60]!r}")
    pts = []
    seen = {}
    for lineno, r in lines[1:]:
        if len(r) != 3:
            raise InputFileError(f"{name}:{lineno}: expected 3 cells (x_m,y_m,z_m), found {len(r)}")
        vals = []
        for label, cell in zip(HEADER, r):
            try:
                v = float(cell)
            except ValueError:
                raise InputFileError(f"{name}:{lineno}: {label} is {cell.strip()!r}, not a number") from None
            if not math.isfinite(v):
                raise InputFileError(f"{name}:{lineno}: {label} is {cell.strip()}, must be a finite number of metres")
            vals.append(v)
        key = tuple(vals)
        if key in seen:
            raise InputFileError(f"{name}:{lineno}: duplicate target, same point as line {seen[key]}")
        seen[key] = lineno
        pts.append(vals)
    if not pts:
        raise InputFileError(f"{name}: no targets after the header")
    return np.array(pts, dtype=float)


def read_targets(path) -> np.ndarray:
    return parse_targets(read_text(path), str(path))


def parse_point(text: str) -> tuple[float, float, float]:
    """'X,Y,Z' (metres in W) to a tuple; UsageError when it is not three finite numbers."""
    parts = text.split(",")
    try:
        vals = tuple(float(p) for p in parts)
    except ValueError:
        vals = ()
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise UsageError(f"--start must be X,Y,Z in metres, got {text!r}")
    return vals
