"""The pool around the robot: hard walls and floor (contacts counted), the water's current, the
scenario's disturbances, and the obstacles' motion and clearance.

Walls and floor push on the robot's collision sphere (R_B) with a one-sided spring-damper; a
contact is counted once from the moment the sphere touches a wall or the floor until it is
clear again by 5 mm (``contacts``, per surface in ``contacts_by_surface``). The surface is not
a contact: buoyancy (hil.world.robot) handles it. Obstacles move as written and exert no force
(they are counted, not felt: a collision is a report entry, see SCENARIO.md).

Disturbances (SCENARIO.md [disturbance]): a steady force in W, a steady torque in B, and per
axis a first-order Gauss-Markov force and torque with standard deviation sigma and time
constant tau_s (x_k+1 = a x_k + sigma sqrt(1 - a^2) n_k, a = exp(-dt/tau), stationary from the
start), all drawn from the scenario's seed. The current is steady, in W.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["PoolEnv", "ObstacleTrack", "clearance_to_solid"]

_RELEASE_M = 5e-3  # a contact ends when the sphere is this far clear


class ObstacleTrack:
    """One obstacle of the scenario as a function of time."""

    def __init__(self, ob, pool_depth_m: float):
        self.shape = ob.shape
        self.radius_m = float(ob.radius_m)
        self.colour_rgb = tuple(ob.color_rgb)
        self.p0 = np.asarray(ob.position_m, dtype=float)
        self.v = np.asarray(ob.velocity_mps, dtype=float)
        self.path = None if ob.path is None else np.asarray(ob.path, dtype=float)
        self.full_depth = ob.shape == "cylinder" and ob.height_m is None
        self.pool_depth_m = pool_depth_m
        self._last_t, self._last_p = None, None
        self._p0_t, self._v_t = tuple(self.p0.tolist()), tuple(self.v.tolist())
        if ob.shape == "sphere":
            self.height_m = 2 * self.radius_m
        elif ob.shape == "hemisphere":
            self.height_m = self.radius_m
        else:
            self.height_m = pool_depth_m if ob.height_m is None else float(ob.height_m)

    def position(self, t: float) -> np.ndarray:
        return np.array(self.position_xyz(t))

    def position_xyz(self, t: float) -> tuple[float, float, float]:
        """position(t) as a float tuple, kept for the last t asked (the world asks a few
        times per slice: clearance, camera)."""
        if t == self._last_t:
            return self._last_p
        if self.path is None and not self.full_depth:     # p0 + v t, as _position, on floats
            (x0, y0, z0), (vx, vy, vz) = self._p0_t, self._v_t
            p = (x0 + vx * t, y0 + vy * t, z0 + vz * t)
        else:
            p = tuple(self._position(t).tolist())
        self._last_t, self._last_p = t, p
        return p

    def _position(self, t: float) -> np.ndarray:
        if self.path is None:
            p = self.p0 + self.v * t
        else:
            ts = self.path[:, 0]
            p = np.array([np.interp(t, ts, self.path[:, k]) for k in (1, 2, 3)])
        if self.full_depth:
            p = p.copy()
            p[2] = self.pool_depth_m / 2
        return p

    def velocity(self, t: float) -> np.ndarray:
        if self.path is None:
            return self.v.copy()
        ts = self.path[:, 0]
        if t < ts[0] or t >= ts[-1]:
            return np.zeros(3)
        k = int(np.searchsorted(ts, t, side="right")) - 1
        return (self.path[k + 1, 1:] - self.path[k, 1:]) / (ts[k + 1] - ts[k])

    def distance(self, point, t: float) -> float:
        """Distance from a point to the obstacle's solid (0 inside)."""
        return _clearance_xyz(self.shape, self.position_xyz(t), self.radius_m, self.height_m, point)


def clearance_to_solid(shape: str, c, r: float, height_m: float, point) -> float:
    """Distance from point to a sphere (centre c), a hemisphere (flat face up at c's depth,
    dome below: z down) or a vertical cylinder (axis through c, height_m centred on c)."""
    d = np.asarray(point, dtype=float) - c
    if shape == "sphere":
        return max(math.sqrt(d @ d) - r, 0.0)
    radial = math.hypot(d[0], d[1])
    if shape == "hemisphere":
        if d[2] >= 0.0:                         # below the flat face: the dome
            return max(math.sqrt(d @ d) - r, 0.0)
        return math.hypot(max(radial - r, 0.0), d[2])
    half = height_m / 2
    dz = max(abs(d[2]) - half, 0.0)
    return math.hypot(max(radial - r, 0.0), dz)


def _clearance_xyz(shape: str, c, r: float, height_m: float, point) -> float:
    """clearance_to_solid on plain floats (c and point: 3 floats each)."""
    dx, dy, dz = float(point[0]) - c[0], float(point[1]) - c[1], float(point[2]) - c[2]
    if shape == "sphere":
        return max(math.sqrt(dx * dx + dy * dy + dz * dz) - r, 0.0)
    radial = math.hypot(dx, dy)
    if shape == "hemisphere":
        if dz >= 0.0:                           # below the flat face: the dome
            return max(math.sqrt(dx * dx + dy * dy + dz * dz) - r, 0.0)
        return math.hypot(max(radial - r, 0.0), dz)
    half = height_m / 2
    return math.hypot(max(radial - r, 0.0), max(abs(dz) - half, 0.0))


class PoolEnv:
    """The water and the walls. bounds: ((x0, x1), (y0, y1), (0, depth)) in W."""

    def __init__(self, bounds, robot_radius_m: float, disturbance, seed: int, dt: float,
                 obstacles=(), stiffness: float = 2000.0, damping: float = 300.0):
        self.bounds = [tuple(map(float, b)) for b in bounds]
        self.r = float(robot_radius_m)
        self.k, self.c = stiffness, damping
        self.cur = np.asarray(disturbance.current_mps, dtype=float)
        self.force_w = np.asarray(disturbance.force_n, dtype=float)
        self.torque_b = np.asarray(disturbance.torque_nm, dtype=float)
        self.sf, self.st, self.tau = disturbance.force_sigma_n, disturbance.torque_sigma_nm, disturbance.tau_s
        self.rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x9001]))
        self.a = math.exp(-dt / self.tau)
        self.rf = self.sf * self.rng.standard_normal(3)
        self.rt = self.st * self.rng.standard_normal(3)
        self._cur_t = tuple(float(c) for c in self.cur)
        self._dist()
        (x0, x1), (y0, y1), (_, zf) = self.bounds
        self._walls = (x0 + self.r, x1 - self.r, y0 + self.r, y1 - self.r, zf - self.r)
        self.obstacles = [ObstacleTrack(o, self.bounds[2][1]) for o in obstacles]
        self.contacts = 0
        self.contacts_by_surface = {"x_min": 0, "x_max": 0, "y_min": 0, "y_max": 0, "floor": 0}
        self._touching = {k: False for k in self.contacts_by_surface}

    # ---- used inside the robot's derivative
    def current(self, t: float) -> tuple[float, float, float]:
        return self._cur_t

    def disturbance(self, t: float) -> tuple[tuple, tuple]:
        """(force W, torque B) now, as float tuples (they change in :meth:`advance` only)."""
        return self._dist_t

    def _dist(self) -> None:
        self._dist_t = (tuple((self.force_w + self.rf).tolist()), tuple((self.torque_b + self.rt).tolist()))

    def _gaps(self, p):
        (x0, x1), (y0, y1), (_, zf) = self.bounds
        r = self.r
        return {"x_min": (p[0] - r - x0, 0, 1.0), "x_max": (x1 - p[0] - r, 0, -1.0),
                "y_min": (p[1] - r - y0, 1, 1.0), "y_max": (y1 - p[1] - r, 1, -1.0),
                "floor": (zf - p[2] - r, 2, -1.0)}

    def contact_force(self, p, v) -> tuple[float, float, float]:
        """Force in W of the walls and the floor on the robot at p moving at v."""
        px, py, pz = p[0], p[1], p[2]
        ax0, ax1, ay0, ay1, azf = self._walls
        if ax0 < px < ax1 and ay0 < py < ay1 and pz < azf:
            return 0.0, 0.0, 0.0               # clear of every wall (the common case)
        (x0, x1), (y0, y1), (_, zf) = self.bounds
        r, k, c = self.r, self.k, self.c
        out = [0.0, 0.0, 0.0]
        for axis, lo, hi in ((0, x0, x1), (1, y0, y1), (2, None, zf)):
            q, u = p[axis], v[axis]
            if lo is not None and q - r < lo:
                out[axis] += max(k * (lo - (q - r)) - c * u, 0.0)
            if q + r > hi:
                out[axis] -= max(k * ((q + r) - hi) + c * u, 0.0)
        return out[0], out[1], out[2]

    # ---- once per step
    def advance(self, t: float, p) -> None:
        """Steps the random disturbances by dt and counts contacts at the new position p."""
        if self.sf > 0.0:
            self.rf = self.a * self.rf + self.sf * math.sqrt(1 - self.a ** 2) * self.rng.standard_normal(3)
        if self.st > 0.0:
            self.rt = self.a * self.rt + self.st * math.sqrt(1 - self.a ** 2) * self.rng.standard_normal(3)
        if self.sf > 0.0 or self.st > 0.0:
            self._dist()
        ax0, ax1, ay0, ay1, azf = self._walls
        px, py, pz = float(p[0]), float(p[1]), float(p[2])
        if (ax0 + _RELEASE_M < px < ax1 - _RELEASE_M and ay0 + _RELEASE_M < py < ay1 - _RELEASE_M
                and pz < azf - _RELEASE_M and not any(self._touching.values())):
            return                              # clear of every wall by more than the release gap
        for name, (gap, _, _) in self._gaps(p).items():
            if gap < 0.0 and not self._touching[name]:
                self._touching[name] = True
                self.contacts += 1
                self.contacts_by_surface[name] += 1
            elif gap > _RELEASE_M:
                self._touching[name] = False

    def clearances(self, p, t: float) -> list[float]:
        """Surface-to-surface distance robot sphere (R_B) to each obstacle (negative: overlap)."""
        return [o.distance(p, t) - self.r for o in self.obstacles]
