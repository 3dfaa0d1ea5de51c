# The robot's pose at a frame's time, from the autopilot's ATTITUDE and LOCAL_POSITION_NED,
# and the autopilot's clock. Plain MicroPython (runs under CPython too).
#
# Clock: every ATTITUDE carries the autopilot's time_boot_ms. When it is parsed, the camera's
# own time (ms) is taken; sample = autopilot_ms - camera_ms underestimates the true offset by
# the message's latency (line time plus the wait until the camera's loop reads the UART, up
# to a frame). The filter keeps the largest sample (the least delayed one), and lets the
# estimate sink at config.OFFSET_SLEW_PPM of the elapsed time (then the next sample above
# it lifts it again), so the two clocks may drift apart by that much (crystals: < 100 ppm).
# The largest sample is the offset only if some message comes in just before a read: a
# stream locked in phase just after the reads (the autopilot's 10 Hz pose and the camera's
# 20 Hz frames did so) waits a whole frame every time, and the frames came out 50 ms early.
# The autopilot walks the phase of its pose stream for this (telem.c).
# Frame time in the autopilot's clock = camera_ms + offset.
#
# Pose: the two newest samples of each message, linearly interpolated at the frame time;
# past the newest, position is extrapolated with its velocity and attitude with the body
# rates (small-angle), at most config.POSE_EXTRAPOLATE_MS, then held.
# Without any pose message (autopilot silent) the robot is taken as still at W's origin,
# level, heading x: reports are then simply relative to the camera's start, and time_boot_ms
# is the camera's own clock (offset 0). Nothing is flagged for this.
import math


def rot_zyx(roll, pitch, yaw):
    """R_WB (body to world) of Z-Y-X Euler angles, as a tuple of 3 rows."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return ((cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
            (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
            (-sp, cp * sr, cp * cr))


def _wrap(a):
    while a > math.pi:
        a -= 2.0 * math.pi
    while a < -math.pi:
        a += 2.0 * math.pi
    return a


class Pose:
    def __init__(self, extrapolate_ms=300, slew_ppm=200):
        self.extrapolate_ms = extrapolate_ms
        self.slew = slew_ppm * 1e-6
        self.offset_at_ms = 0
        self.att = []   # newest last: (t_ms, roll, pitch, yaw, p, q, r)
        self.pos = []   # (t_ms, x, y, z, vx, vy, vz)
        self.offset_ms = None

    def on_attitude(self, f, camera_ms):
        t = f[0]
        sample = t - camera_ms
        if self.offset_ms is not None:
            self.offset_ms -= self.slew * (camera_ms - self.offset_at_ms)
        if self.offset_ms is None or sample > self.offset_ms:
            self.offset_ms = sample
        self.offset_at_ms = camera_ms
        self._push(self.att, f)

    def on_local_position(self, f):
        self._push(self.pos, f)

    @staticmethod
    def _push(lst, f):
        if lst and f[0] <= lst[-1][0]:
            if f[0] < lst[-1][0] - 5000:   # the autopilot rebooted: start again
                del lst[:]
            else:
                return
        lst.append(f)
        if len(lst) > 2:
            del lst[0]

    def autopilot_ms(self, camera_ms):
        return camera_ms + (self.offset_ms if self.offset_ms is not None else 0)

    def at(self, t_ms):
        """(position (x, y, z) in W, R_WB rows) at autopilot time t_ms."""
        p = (0.0, 0.0, 0.0)
        if self.pos:
            p = self._interp(self.pos, t_ms, False)
        e = (0.0, 0.0, 0.0)
        if self.att:
            e = self._interp(self.att, t_ms, True)
        return p, rot_zyx(e[0], e[1], e[2])

    def _interp(self, lst, t, angles):
        a = lst[-1]
        if len(lst) == 2 and t <= a[0]:
            b = lst[0]
            span = a[0] - b[0]
            s = 0.0 if span <= 0 else (t - b[0]) / float(span)
            if s < 0.0:
                s = 0.0
            out = []
            for k in (1, 2, 3):
                d = a[k] - b[k]
                if angles:
                    d = _wrap(d)
                out.append(b[k] + s * d)
            return out
        dt = (t - a[0]) / 1000.0
        lim = self.extrapolate_ms / 1000.0
        if dt > lim:
            dt = lim
        if dt < 0.0:
            dt = 0.0
        return [a[1] + a[4] * dt, a[2] + a[5] * dt, a[3] + a[6] * dt]
