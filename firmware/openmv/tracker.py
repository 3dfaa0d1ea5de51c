# Multi-obstacle tracker in the world frame W. Plain MicroPython (runs under CPython too).
#
# Each measurement (an obstacle centre in W, with per-axis variances) is associated to the
# track of the same colour class with the smallest normalised innovation
# sum((z - p)^2 / S) under config.GATE_CHI2 (greedy, best pairs first). Each track runs a
# constant-velocity Kalman filter per W axis (state p, v; white-acceleration noise
# ACCEL_SIGMA); the measurement covariance is rotated from the camera's (range, lateral,
# lateral) into W and only its diagonal is kept (axes filtered independently: cheap on the
# camera, slightly optimistic when the camera looks diagonally).
#
# The robot's own motion is removed by construction: measurements are placed in W with the
# robot pose at the frame time, so the track's velocity is the obstacle's velocity over the
# pool, which is its velocity relative to the water when there is no current (a current is
# ignored: the camera cannot see the water move).
#
# Life cycle: a new unassociated measurement starts a tentative track; CONFIRM_HITS
# detections confirm it (only confirmed tracks are reported); a track coasts on its
# prediction through missed frames and is dropped EXPIRY_MS after its last detection,
# reported once more with FLAG_LOST. DYNAMIC when the speed exceeds both
# DYNAMIC_SPEED_MIN and DYNAMIC_K * sigma_vel; it drops back below half of that.
import math


class Track:
    def __init__(self, tid, cls_index, z, r, t_ms, vel_var, radius, sigma_radius, half):
        self.id = tid
        self.cls = cls_index
        self.p = [z[0], z[1], z[2]]
        self.v = [0.0, 0.0, 0.0]
        self.pp = [r[0], r[1], r[2]]
        self.pv = [0.0, 0.0, 0.0]
        self.vv = [vel_var, vel_var, vel_var]
        self.t_ms = t_ms          # time of the state (autopilot clock)
        self.seen_ms = t_ms       # last detection
        self.hits = 1
        self.dynamic = False
        self.radius = radius
        self.sigma_radius = sigma_radius
        self.half_height = half

    def predict(self, t_ms, q):
        dt = (t_ms - self.t_ms) / 1000.0
        if dt <= 0.0:
            return
        q11 = q * dt * dt * dt / 3.0
        q12 = q * dt * dt / 2.0
        q22 = q * dt
        for k in range(3):
            self.p[k] += self.v[k] * dt
            pp = self.pp[k] + 2.0 * dt * self.pv[k] + dt * dt * self.vv[k] + q11
            pv = self.pv[k] + dt * self.vv[k] + q12
            self.pp[k] = pp
            self.pv[k] = pv
            self.vv[k] += q22
        self.t_ms = t_ms

    def distance(self, z, r):
        d = 0.0
        for k in range(3):
            e = z[k] - self.p[k]
            d += e * e / (self.pp[k] + r[k])
        return d

    def update(self, z, r, t_ms, half):
        for k in range(3):
            s = self.pp[k] + r[k]
            kp = self.pp[k] / s
            kv = self.pv[k] / s
            e = z[k] - self.p[k]
            self.p[k] += kp * e
            self.v[k] += kv * e
            self.vv[k] -= kv * self.pv[k]
            self.pv[k] *= (1.0 - kp)
            self.pp[k] *= (1.0 - kp)
        self.seen_ms = t_ms
        self.hits += 1
        self.half_height = half

    def sigma_pos(self):
        return math.sqrt((self.pp[0] + self.pp[1] + self.pp[2]) / 3.0)

    def sigma_vel(self):
        return math.sqrt((self.vv[0] + self.vv[1] + self.vv[2]) / 3.0)

    def speed(self):
        v = self.v
        return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])

    def classify(self, speed_min, k):
        th = max(speed_min, k * self.sigma_vel())
        s = self.speed()
        if self.dynamic:
            if s < 0.5 * th:
                self.dynamic = False
        elif s > th:
            self.dynamic = True
        return self.dynamic


class Tracker:
    def __init__(self, cfg):
        self.cfg = cfg
        self.tracks = []
        self.next_id = 0
        self.q = cfg.ACCEL_SIGMA * cfg.ACCEL_SIGMA

    def _new_id(self):
        used = [t.id for t in self.tracks]
        for _ in range(256):
            tid = self.next_id
            self.next_id = (self.next_id + 1) & 0xFF
            if tid not in used:
                return tid
        return 0

    def step(self, t_ms, meas, hidden=None):
        """One frame at autopilot time t_ms. ``meas``: list of (cls_index, (x, y, z) in W,
        (var_x, var_y, var_z), half_height); ``hidden(track)``, if given, is True for a
        track (predicted to t_ms) that the frame shows only inside a blob it could not
        measure: not updated, it is held up to HOLD_MS after its last detection instead of
        EXPIRY_MS. Returns (live, lost): the confirmed tracks after the update and the
        tracks dropped in this frame."""
        cfg = self.cfg
        for t in self.tracks:
            t.predict(t_ms, self.q)
        pairs = []
        for mi in range(len(meas)):
            m = meas[mi]
            for ti in range(len(self.tracks)):
                t = self.tracks[ti]
                if t.cls != m[0]:
                    continue
                d = t.distance(m[1], m[2])
                if d < cfg.GATE_CHI2:
                    pairs.append((d, mi, ti))
        pairs.sort()
        used_m = [False] * len(meas)
        used_t = [False] * len(self.tracks)
        for d, mi, ti in pairs:
            if used_m[mi] or used_t[ti]:
                continue
            used_m[mi] = True
            used_t[ti] = True
            m = meas[mi]
            self.tracks[ti].update(m[1], m[2], t_ms, m[3])
        for mi in range(len(meas)):
            if used_m[mi] or len(self.tracks) >= cfg.MAX_TRACKS:
                continue
            m = meas[mi]
            c = cfg.CLASSES[m[0]]
            vv = cfg.VEL_PRIOR_SIGMA * cfg.VEL_PRIOR_SIGMA
            self.tracks.append(Track(self._new_id(), m[0], m[1], m[2], t_ms, vv,
                                     c["radius_m"], c["sigma_radius_m"], m[3]))
        live = []
        lost = []
        keep = []
        for t in self.tracks:
            age = t_ms - t.seen_ms
            if age > cfg.EXPIRY_MS and (age > cfg.HOLD_MS or hidden is None or not hidden(t)):
                if t.hits >= cfg.CONFIRM_HITS:
                    lost.append(t)
                continue
            keep.append(t)
            if t.hits >= cfg.CONFIRM_HITS:
                t.classify(cfg.DYNAMIC_SPEED_MIN, cfg.DYNAMIC_K)
                live.append(t)
        self.tracks = keep
        return live, lost
