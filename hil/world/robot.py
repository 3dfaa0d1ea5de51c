"""SUR IV as a 6-DOF rigid body in the pool's water, with its four vectored water jets.

Frames (DESIGN.md): W has its origin at the start, x along the pool, y across, z DOWN; body B
is x forward, y right, z down; the body origin is the hull sphere's centre, which is also the
centre of buoyancy. The state is position p (W), velocity v (W), attitude q (unit quaternion
w, x, y, z rotating B into W) and body rate w (B), plus the actuators' own states (nozzle
angle a_i, thrust T_i).

The model, with every number in :class:`RobotParams`:

- Mass 7.9 kg, hull sphere r = 0.125 m. Added mass of a sphere 0.5 * rho * V per translational
  axis (4.08 kg at rho 997), taken constant, also while the top breaks the surface (the
  robot's vertical motion there is slow; its error is within the drag coefficient's).
  A sphere has no added inertia; the rotational inertia is a diagonal guess for the hull
  with its four jet units (0.06, 0.06, 0.08 kg m^2; a solid 7.9 kg sphere would be 0.049).
- Buoyancy: net +0.8 N up when fully submerged (B_full = m g + 0.8 N). Near the surface it
  falls with the submerged volume of a sphere (spherical cap law) of the hull's radius whose
  waterline is offset by ``d`` so that B = m g exactly at ``float_depth_m``: the robot floats
  there with the thrusters off. (The plain cap law with B_full would float the centre at
  0.110 m; the offset stands for the dry top housing.) Buoyancy acts at the centre.
- Gravity acts at the centre of gravity 0.02 m below the centre of buoyancy: the roll/pitch
  restoring moment m g 0.02 sin(angle). The CG's offset is left out of the translational
  equations (its coupling terms m w x (w x r_g) are below 0.01 N at the robot's rates).
- Drag on the velocity relative to the water (v - current): quadratic 0.5 rho Cd A |v| v with
  an effective frontal radius of 0.20 m (the sphere with its jet units and legs, A = 0.126 m^2)
  and Cd = 0.8: a sphere at the robot's Reynolds number (1e4..1e5) has Cd ~0.47, the
  protruding units and legs make it bluffer; 0.8 is what the brief and similar small ROVs
  measure. Plus a small linear term 2 N/(m/s) (skin friction and wave making at low speed),
  which keeps the decay finite near zero speed. While the hull pierces the surface, a heave
  damping of 20 N/(m/s) times the waterplane's share of the equator (1 - e^2, e the
  waterline's height across the equivalent sphere) stands for wave radiation: a floating
  sphere's heave (105 N/m on 12 kg, 3 rad/s) is then damped at zeta ~0.09 at the float
  depth (waterline at e = 0.88: 4.5 N/(m/s)) instead of the linear drag's ~0.03. Rotational damping per axis
  0.15 N m/(rad/s) linear + 0.02 N m/(rad/s)^2 quadratic (roll damping ratio ~0.25).
- Thrusters: unit i at azimuth psi_i (45, 135, 225, 315 deg from +x towards +y), position
  r_i = (R cos psi_i, R sin psi_i, h), R = 0.16 m, h = 0.08 m; tangential direction
  t_i = (-sin psi_i, cos psi_i, 0); force F_i = T_i (cos a_i t_i + sin a_i z_B), T_i in
  [0, 2.0] N, a_i in [0, pi]; torque sum r_i x F_i. The water jet's own reaction torque
  (the impeller's spin) is modelled as zero.
- Actuators: 50 Hz pulses. Servo i: p -> a_cmd = (p - 1000)/1000 * pi with p clipped to
  [1000, 2000] us; no pulse (0) holds the nozzle where it is; the nozzle follows a first-order
  lag of 0.05 s, at most 6.0 rad/s. Motor i: u = (p - 1000)/1000 clipped to [0, 1], 0 for no
  pulse or p < 1000 us; thrust follows T_max u with a first-order lag of 0.15 s.
- Contacts with the pool's walls and floor: a stiff one-sided spring-damper on a sphere of the
  robot's size (R_B = 0.27 m), counted by hil.world.pool.

Integration: fixed step (the scenario's sim.step_s, 2 ms by default), classical RK4 for the
rigid body with the actuators' outputs held over the step, then the actuators advanced
exactly (the motor lag in closed form, the rate-limited servo lag by explicit Euler, dt/tau
= 0.04). RK4 because the stiffest parts (contact spring, 13 rad/s; roll restoring, 5 rad/s;
surface heave, 3 rad/s) sit far inside its stability region at 2 ms (w dt < 0.03) while its
error is negligible over a 600 s run; a semi-implicit Euler at the same cost would need
0.5 ms steps for the same accuracy of the heave oscillation's damping.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["RobotParams", "RobotState", "RobotModel", "G", "quat_from_euler", "euler_from_quat",
           "quat_to_matrix", "thruster_geometry", "cap_fraction"]

G = 9.80665


@dataclass(frozen=True)
class RobotParams:
    """Every number of the robot model (defaults: SUR IV as in DESIGN.md and the brief)."""
    mass_kg: float = 7.9
    hull_radius_m: float = 0.125
    collision_radius_m: float = 0.27          # R_B, the robot's 54 cm size
    net_buoyancy_n: float = 0.8               # up, fully submerged
    float_depth_m: float = 0.05               # centre depth where it floats, thrusters off
    cg_below_cb_m: float = 0.02
    inertia_kgm2: tuple[float, float, float] = (0.06, 0.06, 0.08)
    drag_radius_m: float = 0.20
    drag_cd: float = 0.8
    drag_linear_n_per_mps: float = 2.0
    rot_damping_lin_nm_per_rps: float = 0.15
    rot_damping_quad_nm_per_rps2: float = 0.02
    surface_heave_damping_n_per_mps: float = 20.0   # wave radiation while piercing the surface
    water_density_kgm3: float = 997.0
    # thrusters (the firmware's mixer uses the same frame table)
    thruster_azimuth_deg: tuple[float, float, float, float] = (45.0, 135.0, 225.0, 315.0)
    thruster_radius_m: float = 0.16
    thruster_below_m: float = 0.08
    thrust_max_n: float = 2.0
    motor_tau_s: float = 0.15
    servo_tau_s: float = 0.05
    servo_rate_max_rps: float = 6.0
    pulse_min_us: float = 1000.0
    pulse_max_us: float = 2000.0
    jet_reaction_torque_nm_per_n: float = 0.0  # impeller reaction about each jet's axis: zero
    # pool contacts (walls, floor): one-sided spring-damper on the collision sphere
    contact_stiffness_n_per_m: float = 2000.0
    contact_damping_n_per_mps: float = 300.0   # about critical for 12 kg on 2000 N/m

    @property
    def hull_volume_m3(self) -> float:
        return 4.0 / 3.0 * math.pi * self.hull_radius_m ** 3

    @property
    def added_mass_kg(self) -> float:
        return 0.5 * self.water_density_kgm3 * self.hull_volume_m3

    @property
    def weight_n(self) -> float:
        return self.mass_kg * G

    @property
    def drag_quad_n_per_mps2(self) -> float:
        return 0.5 * self.water_density_kgm3 * self.drag_cd * math.pi * self.drag_radius_m ** 2

    def waterline_offset_m(self) -> float:
        """d such that the cap law B_full * cap_fraction(z + d) equals the weight at float_depth_m."""
        want = self.weight_n / (self.weight_n + self.net_buoyancy_n)
        lo, hi = -self.hull_radius_m, self.hull_radius_m      # centre depth of the equivalent sphere
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            if cap_fraction(mid, self.hull_radius_m) < want:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi) - self.float_depth_m

    def terminal_speed_mps(self, force_n: float) -> float:
        """Steady speed in still water under a steady force along one axis (drag law)."""
        a, b = self.drag_quad_n_per_mps2, self.drag_linear_n_per_mps
        return (-b + math.sqrt(b * b + 4 * a * force_n)) / (2 * a)


def cap_fraction(centre_depth_m: float, r: float) -> float:
    """Submerged volume fraction of a sphere of radius r whose centre is at that depth (z down)."""
    h = min(max(centre_depth_m + r, 0.0), 2 * r)     # submerged height
    return h * h * (3 * r - h) / (4 * r ** 3)


def thruster_geometry(p: RobotParams) -> tuple[np.ndarray, np.ndarray]:
    """(positions r_i (4, 3), tangential directions t_i (4, 3)) in B."""
    psi = np.radians(np.asarray(p.thruster_azimuth_deg))
    r = np.stack([p.thruster_radius_m * np.cos(psi), p.thruster_radius_m * np.sin(psi),
                  np.full(4, p.thruster_below_m)], axis=1)
    t = np.stack([-np.sin(psi), np.cos(psi), np.zeros(4)], axis=1)
    return r, t


# ---------------------------------------------------------------------- rotations
def quat_from_euler(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """ZYX (yaw, pitch, roll) Euler angles of B in W -> quaternion (w, x, y, z)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])


def euler_from_quat(q) -> tuple[float, float, float]:
    w, x, y, z = (float(c) for c in q)
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def quat_to_matrix(q) -> np.ndarray:
    """R with v_W = R v_B."""
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _quat_rate(q, w):
    qw, qx, qy, qz = q
    p, r_, s = w
    return 0.5 * np.array([-qx * p - qy * r_ - qz * s, qw * p + qy * s - qz * r_,
                           qw * r_ - qx * s + qz * p, qw * s + qx * r_ - qy * p])


# ---------------------------------------------------------------------- state and model
@dataclass
class RobotState:
    p: np.ndarray = field(default_factory=lambda: np.zeros(3))
    v: np.ndarray = field(default_factory=lambda: np.zeros(3))
    q: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    w: np.ndarray = field(default_factory=lambda: np.zeros(3))
    nozzle_rad: np.ndarray = field(default_factory=lambda: np.full(4, math.pi / 2))
    thrust_n: np.ndarray = field(default_factory=lambda: np.zeros(4))

    def euler(self) -> tuple[float, float, float]:
        return euler_from_quat(self.q)

    def copy(self) -> "RobotState":
        return RobotState(self.p.copy(), self.v.copy(), self.q.copy(), self.w.copy(),
                          self.nozzle_rad.copy(), self.thrust_n.copy())


class RobotModel:
    """The robot's equations of motion. ``env`` supplies the pool: ``contact_force(p, v) ->
    force W`` (walls, floor), ``current(t) -> W`` and ``disturbance(t) -> (force W, torque B)``;
    without one the water is still and unbounded.

    The inner loop is plain Python floats (the math module, tuples): for a 13-state rigid body
    that is several times faster than numpy calls on 3- and 4-vectors. The state the caller
    sees (:class:`RobotState`) stays numpy arrays; the arithmetic is the same, term by term,
    as the vectorised form (results agree to the last bits of floating point)."""

    def __init__(self, params: RobotParams = RobotParams(), env=None):
        self.p = params
        self.env = env
        self.r_i, self.t_i = thruster_geometry(params)
        # r x t and r x z per unit, once: the torque is then linear in the units' two parts
        self._rxt = np.cross(self.r_i, self.t_i)
        self._rxz = np.cross(self.r_i, np.array([0.0, 0.0, 1.0]))
        self.m_eff = params.mass_kg + params.added_mass_kg
        self.inertia = np.asarray(params.inertia_kgm2, dtype=float)
        self.inertia_t = tuple(float(i) for i in params.inertia_kgm2)
        self.b_full = params.weight_n + params.net_buoyancy_n
        self.d_off = params.waterline_offset_m()
        self.k_quad = params.drag_quad_n_per_mps2
        self.servo_cmd = [math.pi / 2] * 4
        self.thrust_cmd = [0.0] * 4
        self._last_pulses = (None, None)
        self._lag_dt, self._lag_a = None, None     # exp(-dt / motor_tau) for the last dt
        # the same numbers as Python floats for the scalar inner loop
        self._t_xy = tuple((float(t[0]), float(t[1])) for t in self.t_i)
        self._rxt_f = tuple(tuple(float(c) for c in row) for row in self._rxt)
        self._rxz_f = tuple(tuple(float(c) for c in row) for row in self._rxz)
        r = params.hull_radius_m
        self._cap = (r, 2 * r, 3 * r, 4 * r ** 3)
        self._consts = (params.drag_linear_n_per_mps, self.k_quad, params.weight_n, self.b_full, self.d_off,
                        params.hull_radius_m, params.surface_heave_damping_n_per_mps,
                        params.cg_below_cb_m * params.weight_n, params.rot_damping_lin_nm_per_rps,
                        params.rot_damping_quad_nm_per_rps2) + self.inertia_t + (self.m_eff,)

    # ---- actuators
    def set_pulses(self, servo_us, motor_us) -> None:
        """Latch the latest pulse widths (0.0: no pulse) as the actuators' commands."""
        key = (list(servo_us), list(motor_us))
        if key == self._last_pulses:
            return                              # the same pulses: the same commands
        self._last_pulses = key
        p = self.p
        lo, hi = p.pulse_min_us, p.pulse_max_us
        span = hi - lo
        tmax = p.thrust_max_n
        sc, tc = self.servo_cmd, self.thrust_cmd
        for i in range(4):
            s = float(servo_us[i])
            if s > 0.0:
                s = min(max(s, lo), hi)
                sc[i] = (s - lo) / span * math.pi
            m = float(motor_us[i])
            u = 0.0 if m < lo else min((m - lo) / span, 1.0)
            tc[i] = tmax * u

    def _advance_actuators(self, s: RobotState, dt: float) -> None:
        p = self.p
        tau, rmax = p.servo_tau_s, p.servo_rate_max_rps
        noz = s.nozzle_rad.tolist()
        for i, cmd in enumerate(self.servo_cmd):
            a = noz[i]
            err = cmd - a
            rate = err / tau                    # clipped to the rate limit
            if rate > rmax:
                rate = rmax
            elif rate < -rmax:
                rate = -rmax
            step = rate * dt
            # never overshoot the command within one step
            noz[i] = cmd if abs(step) >= abs(err) else a + step
        if dt != self._lag_dt:
            self._lag_dt, self._lag_a = dt, math.exp(-dt / p.motor_tau_s)
        a = self._lag_a
        c0, c1, c2, c3 = self.thrust_cmd
        t0, t1, t2, t3 = s.thrust_n.tolist()
        noz += (c0 + (t0 - c0) * a, c1 + (t1 - c1) * a, c2 + (t2 - c2) * a, c3 + (t3 - c3) * a)
        arr = np.array(noz)
        s.nozzle_rad, s.thrust_n = arr[0:4], arr[4:8]

    def _wrench(self, nozzle_rad, thrust_n) -> tuple[float, float, float, float, float, float]:
        """thrust_wrench as six floats (force B, torque B) from sequences of four floats."""
        fx = fy = fz = mx = my = mz = 0.0
        cos, sin = math.cos, math.sin
        for a, th, (tx, ty), (ax, ay, az), (bx, by, bz) in zip(nozzle_rad, thrust_n, self._t_xy,
                                                                self._rxt_f, self._rxz_f):
            ft, fv = th * cos(a), th * sin(a)
            fx += ft * tx
            fy += ft * ty
            fz += fv
            mx += ft * ax + fv * bx
            my += ft * ay + fv * by
            mz += ft * az + fv * bz
        k = self.p.jet_reaction_torque_nm_per_n
        if k:                                   # about each jet's axis (zero by default)
            mx, my, mz = mx + k * fx, my + k * fy, mz + k * fz
        return fx, fy, fz, mx, my, mz

    def thrust_wrench(self, nozzle_rad, thrust_n) -> tuple[np.ndarray, np.ndarray]:
        """(force B, torque B about the centre) of the four units."""
        w = self._wrench([float(a) for a in nozzle_rad], [float(t) for t in thrust_n])
        return np.array(w[:3]), np.array(w[3:])

    def buoyancy_n(self, depth_m: float) -> float:
        return self.b_full * cap_fraction(depth_m + self.d_off, self.p.hull_radius_m)

    # ---- dynamics (scalar arithmetic: for 3-vectors it is several times faster than numpy
    #      calls; the state is one 13-vector x = p, v, q, w for the RK4 stages)
    def _deriv(self, t, x, f_thr_b, m_thr_b):
        (k_lin, k_quad, weight, b_full, d_off, r_hull, heave_c, gz, cl, cq,
         ix, iy, iz, me) = self._consts
        px, py, pz, vx, vy, vz, qw, qx, qy, qz, wx, wy, wz = x
        # rotation B -> W
        r00 = 1 - 2 * (qy * qy + qz * qz); r01 = 2 * (qx * qy - qw * qz); r02 = 2 * (qx * qz + qw * qy)
        r10 = 2 * (qx * qy + qw * qz); r11 = 1 - 2 * (qx * qx + qz * qz); r12 = 2 * (qy * qz - qw * qx)
        r20 = 2 * (qx * qz - qw * qy); r21 = 2 * (qy * qz + qw * qx); r22 = 1 - 2 * (qx * qx + qy * qy)
        env = self.env
        if env is not None:
            cx, cy, cz = env.current(t)
        else:
            cx = cy = cz = 0.0
        ux, uy, uz = vx - cx, vy - cy, vz - cz
        k = k_lin + k_quad * math.sqrt(ux * ux + uy * uy + uz * uz)
        fbx, fby, fbz = f_thr_b
        # buoyancy: cap_fraction inlined (the same expression)
        r, r2, r3, r43 = self._cap
        hs = min(max(pz + d_off + r, 0.0), r2)
        fx = -k * ux + r00 * fbx + r01 * fby + r02 * fbz
        fy = -k * uy + r10 * fbx + r11 * fby + r12 * fbz
        fz = -k * uz + r20 * fbx + r21 * fby + r22 * fbz + weight - b_full * (hs * hs * (r3 - hs) / r43)
        e = (pz + d_off) / r_hull          # waterline across the equivalent sphere
        if -1.0 < e < 1.0:
            fz -= heave_c * (1.0 - e * e) * vz
        mx, my, mz = m_thr_b
        # gravity at the CG (0, 0, zg) in B: zg e_z x (R^T W e_z) = zg W (-R[2,1], R[2,0], 0)
        mx -= gz * r21
        my += gz * r20
        mx -= (cl + cq * abs(wx)) * wx
        my -= (cl + cq * abs(wy)) * wy
        mz -= (cl + cq * abs(wz)) * wz
        if env is not None:
            fd, md = env.disturbance(t)
            fc = env.contact_force((px, py, pz), (vx, vy, vz))
            fx += fd[0] + fc[0]; fy += fd[1] + fc[1]; fz += fd[2] + fc[2]
            mx += md[0]; my += md[1]; mz += md[2]
        return (vx, vy, vz, fx / me, fy / me, fz / me,
                0.5 * (-qx * wx - qy * wy - qz * wz), 0.5 * (qw * wx + qy * wz - qz * wy),
                0.5 * (qw * wy - qx * wz + qz * wx), 0.5 * (qw * wz + qx * wy - qy * wx),
                (mx - (wy * iz * wz - wz * iy * wy)) / ix,
                (my - (wz * ix * wx - wx * iz * wz)) / iy,
                (mz - (wx * iy * wy - wy * ix * wx)) / iz)

    def step(self, s: RobotState, t: float, dt: float) -> RobotState:
        """Advance the state by dt from time t (in place; returned for convenience)."""
        w6 = self._wrench(s.nozzle_rad.tolist(), s.thrust_n.tolist())
        f_b, m_b = w6[:3], w6[3:]
        x0 = s.p.tolist() + s.v.tolist() + s.q.tolist() + s.w.tolist()
        a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, a12 = x0
        h = dt / 2
        d = self._deriv
        # classical RK4, the stage states written out (x0 + h k per component)
        k1 = b0, b1, b2, b3, b4, b5, b6, b7, b8, b9, b10, b11, b12 = d(t, x0, f_b, m_b)
        k2 = b0, b1, b2, b3, b4, b5, b6, b7, b8, b9, b10, b11, b12 = d(t + h, (
            a0 + h * b0, a1 + h * b1, a2 + h * b2, a3 + h * b3, a4 + h * b4, a5 + h * b5, a6 + h * b6,
            a7 + h * b7, a8 + h * b8, a9 + h * b9, a10 + h * b10, a11 + h * b11, a12 + h * b12), f_b, m_b)
        k3 = b0, b1, b2, b3, b4, b5, b6, b7, b8, b9, b10, b11, b12 = d(t + h, (
            a0 + h * b0, a1 + h * b1, a2 + h * b2, a3 + h * b3, a4 + h * b4, a5 + h * b5, a6 + h * b6,
            a7 + h * b7, a8 + h * b8, a9 + h * b9, a10 + h * b10, a11 + h * b11, a12 + h * b12), f_b, m_b)
        k4 = d(t + dt, (
            a0 + dt * b0, a1 + dt * b1, a2 + dt * b2, a3 + dt * b3, a4 + dt * b4, a5 + dt * b5, a6 + dt * b6,
            a7 + dt * b7, a8 + dt * b8, a9 + dt * b9, a10 + dt * b10, a11 + dt * b11, a12 + dt * b12), f_b, m_b)
        c = dt / 6
        x = [a + c * (e1 + 2 * (e2 + e3) + e4) for a, e1, e2, e3, e4 in zip(x0, k1, k2, k3, k4)]
        qw, qx, qy, qz = x[6:10]
        n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        # one array, the state's vectors views of it (as the vectorised form had them)
        x[6:10] = qw / n, qx / n, qy / n, qz / n
        arr = np.array(x)
        s.p, s.v, s.q, s.w = arr[0:3], arr[3:6], arr[6:10], arr[10:13]
        self._advance_actuators(s, dt)
        return s

    def specific_force_b(self, s: RobotState, t: float) -> np.ndarray:
        """What an accelerometer at the centre reads in B: (a - g) rotated into B, m/s^2."""
        w6 = self._wrench(s.nozzle_rad.tolist(), s.thrust_n.tolist())
        dx = self._deriv(t, s.p.tolist() + s.v.tolist() + s.q.tolist() + s.w.tolist(), w6[:3], w6[3:])
        ax, ay, az = dx[3], dx[4], dx[5] - G
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = quat_to_matrix(s.q.tolist()).tolist()
        # R^T (dv - g)
        return np.array((r00 * ax + r10 * ay + r20 * az, r01 * ax + r11 * ay + r21 * az,
                         r02 * ax + r12 * ay + r22 * az))
