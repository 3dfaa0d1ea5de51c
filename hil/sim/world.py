"""One simulated clock for the plant, the sensors, the firmware and the host link.

Each slice of ``sim.step_s`` (2 ms by default):
  1. the firmware runs the slice (``run_seconds``), with the bytes fed so far;
  2. its actuator pulses are read and latched into the thrusters; the plant steps the slice;
  3. the pool advances (random disturbances, wall contacts), obstacles and bookkeeping;
  4. the sensors produce what is due by the end of the slice: the JY901 bytes whose send time
     has come go to USART2 (and the AVR's USART2 output goes to the JY901's RX), the MS5837
     raw values are set at 50 Hz;
  5. the robot's USART0 output goes to the host side (unless the link is lost) and the
     camera hook is served on USART1.
Nothing here looks at the wall clock.
"""

from __future__ import annotations

import math

import numpy as np

from hil.scenario import Scenario
from hil.sensors.jy901 import Jy901
from hil.sensors.ms5837 import DepthSensorModel
from hil.world import PoolEnv, RobotModel, RobotParams, RobotState, quat_from_euler

from .backend import UART_CAMERA, UART_HOST, UART_IMU, Backend

__all__ = ["World", "Truth", "line_carry"]

TRUTH_HZ = 50.0
OBSTACLES_HZ = 10.0
DEPTH_HZ = 50.0
BAUD_TOLERANCE = 0.045   # a UART receiver still frames bytes within about 4.5 % of its rate


def line_carry(data: bytes, tx_baud: float | None, rx_baud: float | None, rng) -> bytes:
    """What a receiver at rx_baud makes of bytes sent at tx_baud: the bytes themselves within
    the tolerance (or when a rate is unknown), else garbage: about len * rx/tx bytes of noise
    (framing errors are not modelled further)."""
    if not data or tx_baud is None or rx_baud is None or abs(rx_baud / tx_baud - 1.0) <= BAUD_TOLERANCE:
        return data
    n = int(len(data) * rx_baud / tx_baud + rng.random())
    return bytes(rng.integers(0, 256, n, dtype=np.uint8).tolist())


class Truth:
    """What the sensors see of the plant at one instant (the JY901 model's ``truth``); each
    figure is worked out when first read (most slices no IMU cycle is due and none is)."""

    def __init__(self, state: RobotState, model: RobotModel, t: float):
        self._model, self._state, self._t = model, state, t
        self._euler = None
        self._sf = None

    @property
    def euler_rad(self):
        if self._euler is None:
            self._euler = self._state.euler()
        return self._euler

    @property
    def rate_b(self):
        return tuple(self._state.w.tolist())

    @property
    def specific_force_b(self):
        if self._sf is None:
            self._sf = tuple(self._model.specific_force_b(self._state, self._t).tolist())
        return self._sf


class World:
    """The pool, the robot and its sensors around one firmware backend, in lock-step."""

    def __init__(self, scn: Scenario, backend: Backend, camera=None):
        self.scn = scn
        self.fw = backend
        self.dt = scn.sim.step_s
        self.params = RobotParams(float_depth_m=scn.robot.float_depth_m,
                                  water_density_kgm3=scn.pool.water_density_kgm3)
        self.env = PoolEnv(scn.pool_bounds_m(), self.params.collision_radius_m, scn.disturbance,
                           scn.sim.seed, self.dt, scn.obstacles,
                           self.params.contact_stiffness_n_per_m, self.params.contact_damping_n_per_mps)
        self.model = RobotModel(self.params, self.env)
        self.state = RobotState(p=np.asarray(scn.robot.start_m, dtype=float),
                                q=quat_from_euler(0.0, 0.0, math.radians(scn.robot.yaw_deg)))
        self.jy = Jy901(scn.sensors.imu, scn.sim.seed, temp_c=scn.pool.water_temp_c)
        self.depth = DepthSensorModel(scn.sensors.depth.sigma_m, scn.sim.seed, temp_c=scn.pool.water_temp_c,
                                      surface_pa=scn.pool.air_pressure_pa, rho=scn.pool.water_density_kgm3)
        self.line_rng = np.random.default_rng(np.random.SeedSequence([scn.sim.seed, 0x11E]))
        self.camera = camera
        self.t = 0.0
        self.k = 0
        self.depth_present = True
        self.host_link_up = True
        self.camera_up = camera is not None
        self.hung = False
        self.faults_fired: dict[str, float] = {}
        self.servo_us = [0.0] * 4
        self.motor_us = [0.0] * 4
        self.host_rx = None             # a SimSerial's rx buffer, once the host is attached
        self.tap_up = None              # PacketTaps for host.tlog (host -> robot, robot -> host)
        self.tap_down = None
        self.camera_tap = None          # PacketTaps for camera.tlog (camera -> robot, robot -> camera)
        self.camera_tap_down = None
        self.observers = []             # f(world) after every slice
        self._next_depth = 0.0
        self._fault_times = sorted((t, name) for name, t in vars(scn.faults).items() if t is not None)
        self._push_depth()

    # ---- host side
    def host_write(self, data: bytes) -> None:
        if not self.host_link_up:
            return
        if self.tap_up is not None:
            self.tap_up.feed(self.t, data)
        self.fw.feed(UART_HOST, data)

    def advance_host(self, timeout_s: float, until) -> None:
        """Runs slices until ``until()`` holds or timeout_s passed (at least one slice)."""
        end = self.t + timeout_s - 1e-9
        while True:
            self.step()
            if until() or self.t >= end:
                return

    # ---- the slice
    def _push_depth(self) -> None:
        d1, d2 = self.depth.raw(float(self.state.p[2]))
        self.fw.ms5837(d1, d2, self.depth_present)

    def _fire_faults(self) -> None:
        while self._fault_times and self._fault_times[0][0] <= self.t + 1e-12:
            t, name = self._fault_times.pop(0)
            self.faults_fired[name] = self.t
            if name == "imu_silent_at_s":
                self.jy.stop()
            elif name == "depth_fail_at_s":
                self.depth_present = False
                self._push_depth()
            elif name == "camera_silent_at_s":
                self.camera_up = False
            elif name == "host_link_lost_at_s":
                self.host_link_up = False
            elif name == "hang_at_s":
                self.hung = self.fw.inject_hang()

    def step(self) -> None:
        dt = self.dt
        fw = self.fw
        if self._fault_times:
            self._fire_faults()
        fw.run_seconds(dt)
        self.servo_us, self.motor_us = fw.actuators()
        self.model.set_pulses(self.servo_us, self.motor_us)
        self.model.step(self.state, self.t, dt)
        self.k += 1
        t = self.t = self.k * dt
        self.env.advance(t, self.state.p)
        # the IMU: what it sent by now, garbled when the AVR listens at another rate
        # (the rates are read only when there are bytes to carry: line_carry ignores them else)
        jy = self.jy
        if not jy.silent and jy.next_cycle <= t + 1e-12:
            jy.advance(t, Truth(self.state, self.model, t))
        from_imu = jy.take(t)
        fw_baud = None
        if from_imu:
            fw_baud = fw.uart_baud(UART_IMU)
            fw.feed(UART_IMU, line_carry(from_imu, float(jy.baud), fw_baud, self.line_rng))
        to_imu = fw.take(UART_IMU)
        if to_imu:
            if fw_baud is None:
                fw_baud = fw.uart_baud(UART_IMU)
            jy.receive(line_carry(to_imu, fw_baud, float(jy.baud), self.line_rng), t)
        if t + 1e-12 >= self._next_depth:
            self._next_depth += 1.0 / DEPTH_HZ
            self._push_depth()
        # the host link
        down = fw.take(UART_HOST)
        if down and self.host_link_up:
            if self.tap_down is not None:
                self.tap_down.feed(t, down)
            if self.host_rx is not None:
                self.host_rx += down
        # the camera link (hook: advance(t, pose, obstacles), to_autopilot(), from_autopilot(bytes);
        # optional: wants_advance(t, dt) -> False when advance(t, ...) would do nothing, so the
        # world may skip it and the pose and obstacle positions it would pass)
        up_cam = fw.take(UART_CAMERA)
        cam = self.camera
        if cam is not None:
            if up_cam and self.camera_up and self.camera_tap_down is not None:
                self.camera_tap_down.feed(t, up_cam)
            cam.from_autopilot(up_cam if self.camera_up else b"")
            wants = getattr(cam, "wants_advance", None)
            if wants is None or wants(t, dt):
                cam.advance(t, self.pose(), [(o, o.position(t)) for o in self.env.obstacles])
            data = cam.to_autopilot()
            if data and self.camera_up:
                if self.camera_tap is not None:
                    self.camera_tap.feed(t, data)
                fw.feed(UART_CAMERA, data)
        for f in self.observers:
            f(self)

    def pose(self) -> dict:
        """The robot's true pose for the camera: position W, quaternion (w, x, y, z) B -> W."""
        return {"p": self.state.p.copy(), "q": self.state.q.copy(), "v": self.state.v.copy()}
