# detect -> track -> pack, without hardware: main.py gives it the blobs of each frame and
# the bytes read from the autopilot; it returns the bytes to send. Plain MicroPython (runs
# under CPython too).
#
# Report (SUR_OBSTACLE): the track's position relative to the robot at the frame time in
# body axes B (obstacle centre minus robot centre, rotated by R_WB^T), its velocity over the
# water in B axes (R_WB^T v_W), radius and half-height, their 1-sigma, the track id and
# flags; time_boot_ms is the frame's time in the autopilot's clock (see pose.py).
import math

import camgeom
import pose
import surlink
import tracker


def _mul(R, v):
    return (R[0][0] * v[0] + R[0][1] * v[1] + R[0][2] * v[2],
            R[1][0] * v[0] + R[1][1] * v[1] + R[1][2] * v[2],
            R[2][0] * v[0] + R[2][1] * v[1] + R[2][2] * v[2])


def _mul_t(R, v):
    return (R[0][0] * v[0] + R[1][0] * v[1] + R[2][0] * v[2],
            R[0][1] * v[0] + R[1][1] * v[1] + R[2][1] * v[2],
            R[0][2] * v[0] + R[1][2] * v[1] + R[2][2] * v[2])


class Camera:
    def __init__(self, cfg, width=None, height=None):
        self.cfg = cfg
        self.geom = camgeom.Pinhole(width or cfg.WIDTH, height or cfg.HEIGHT, cfg.HFOV_DEG)
        self.pose = pose.Pose(cfg.POSE_EXTRAPOLATE_MS, cfg.OFFSET_SLEW_PPM)
        self.tracker = tracker.Tracker(cfg)
        self.packer = surlink.Packer(cfg.SYSID, cfg.COMPID)
        self.parser = surlink.Parser()
        self.thresholds = [c["lab"] for c in cfg.CLASSES]
        self.last_heartbeat_ms = None
        self.frames = 0
        self.hidden_boxes = []

    def feed(self, data, camera_ms):
        """Bytes from the autopilot, read at camera time camera_ms (unwrapped ms)."""
        for msgid, sysid, compid, f in self.parser.feed(data):
            if sysid != self.cfg.AUTOPILOT_SYSID or compid != self.cfg.AUTOPILOT_COMPID:
                continue
            if msgid == surlink.MSG_ATTITUDE:
                self.pose.on_attitude(f, camera_ms)
            elif msgid == surlink.MSG_LOCAL_POSITION_NED:
                self.pose.on_local_position(f)

    def measure(self, b, cls):
        """One blob of class cls in C: camgeom's (x, y, z, s_rng, s_lat, half) or None."""
        cfg = self.cfg
        if self.geom.truncated(b, cfg.BORDER_PX, cls["shape"]):
            # cut at the left or right only: from its edges, with their larger sigma; else
            # (a near sphere at the edge of the view): its cut silhouette fitted
            m = self.geom.measure_clipped(b, cls, cfg.CLIP_EDGE_SIGMA_PX, cfg.CLIP_MIN_W_PX,
                                          cfg.CLIP_MIN_H_PX, cfg.BORDER_PX)
            if m is None and b.w() >= cfg.CUT_MIN_W_PX and b.h() >= cfg.CUT_MIN_H_PX:
                m = self.geom.measure_cut(b, cls, cfg.CLIP_EDGE_SIGMA_PX, cfg.CUT_AREA_SIGMA,
                                          cfg.CUT_MAX_RMS, cfg.CUT_MAX_REL_SIGMA, cfg.CUT_ROWS,
                                          cfg.BORDER_PX)
            return m
        return self.geom.measure(b, cls, cfg.BEARING_SIGMA_PX, cfg.AREA_SIGMA_K, cfg.BORDER_PX)

    def measurements(self, blobs, t_ap_ms):
        """The frame's blobs as tracker measurements in W at autopilot time t_ap_ms; the
        boxes of sphere blobs that are not whole go to self.hidden_boxes (cls, x0, y0, x1, y1)."""
        cfg = self.cfg
        p_robot, R = self.pose.at(t_ap_ms)
        out = []
        self.hidden_boxes = []
        for b in blobs:
            code = b.code()
            ci = 0
            while ci < len(cfg.CLASSES) and not (code >> ci) & 1:
                ci += 1
            if ci >= len(cfg.CLASSES) or code != (1 << ci):
                continue  # a merge of two classes: ambiguous
            cls = cfg.CLASSES[ci]
            m = self.measure(b, cls)
            if m is None:
                continue
            x, y, z, s_rng, s_lat, half = m
            if (cls["shape"] == "sphere" and not self.geom.truncated(b, cfg.BORDER_PX)
                    and not self.geom.whole(b, x, y, z, cls["radius_m"], cfg.WHOLE_TOL, cfg.WHOLE_TOL_PX)):
                # not one whole sphere: no measurement (it put a still phantom between two
                # spheres of Figs. 32-33, which a new track took for the moving one); the
                # tracks inside it are held (step's ``hidden``)
                self.hidden_boxes.append((ci, b.x(), b.y(), b.x() + b.w(), b.y() + b.h()))
                continue
            d = math.sqrt(x * x + y * y + z * z)
            fr, fl = cfg.RANGE_SIGMA_FRAC * d, cfg.LAT_SIGMA_FRAC * d
            s_rng = math.sqrt(s_rng * s_rng + fr * fr)
            s_lat = math.sqrt(s_lat * s_lat + fl * fl)
            lens = cfg.LENS_OFFSET_B
            pb = (lens[0] + x, lens[1] + y, lens[2] + z)
            pw = _mul(R, pb)
            pw = (pw[0] + p_robot[0], pw[1] + p_robot[1], pw[2] + p_robot[2])
            # camera covariance diag(s_rng^2, s_lat^2, s_lat^2) along (ray, 2 normals),
            # rotated to W, diagonal kept
            u = _mul(R, (x / d, y / d, z / d))
            a = s_rng * s_rng - s_lat * s_lat
            var = (s_lat * s_lat + a * u[0] * u[0], s_lat * s_lat + a * u[1] * u[1],
                   s_lat * s_lat + a * u[2] * u[2])
            out.append((ci, pw, var, half))
        return out

    def step(self, blobs, camera_ms):
        """One frame taken at camera time camera_ms: returns the bytes to send."""
        cfg = self.cfg
        self.frames += 1
        t_frame = camera_ms - cfg.FRAME_LATENCY_MS
        t_ap = self.pose.autopilot_ms(t_frame)
        meas = self.measurements(blobs, t_ap)
        p_robot, R = self.pose.at(t_ap)
        hidden = None
        if self.hidden_boxes:
            boxes = self.hidden_boxes
            geom, lens, margin = self.geom, cfg.LENS_OFFSET_B, cfg.MERGE_MARGIN

            def hidden(t):
                # the track's predicted centre, from the lens, inside such a blob's box
                c = _mul_t(R, self._rel(t, p_robot))
                x = c[0] - lens[0]
                if x <= 0.0:
                    return False
                u, v = geom.project(x, c[1] - lens[1], c[2] - lens[2])
                for ci, x0, y0, x1, y1 in boxes:
                    if ci == t.cls and x0 - margin <= u <= x1 + margin and y0 - margin <= v <= y1 + margin:
                        return True
                return False
        live, lost = self.tracker.step(t_ap, meas, hidden)
        out = b""
        if self.last_heartbeat_ms is None or camera_ms - self.last_heartbeat_ms >= cfg.HEARTBEAT_PERIOD_MS:
            self.last_heartbeat_ms = camera_ms
            out += self.packer.heartbeat()
        reports = []
        for t in live:
            reports.append((self._rel(t, p_robot), t, 0))
        reports.sort(key=lambda r: r[0][0] * r[0][0] + r[0][1] * r[0][1] + r[0][2] * r[0][2])
        reports = reports[:cfg.MAX_REPORTS_PER_FRAME]
        for t in lost:
            reports.append((self._rel(t, p_robot), t, surlink.FLAG_LOST))
        t_out = int(t_ap) if t_ap > 0 else 0
        for rel, t, flags in reports:
            pb = _mul_t(R, rel)
            vb = _mul_t(R, t.v)
            if t.dynamic:
                flags |= surlink.FLAG_DYNAMIC
            out += self.packer.obstacle(t_out, pb[0], pb[1], pb[2], vb[0], vb[1], vb[2],
                                        t.radius, t.half_height, t.sigma_pos(), t.sigma_vel(),
                                        t.sigma_radius, t.id, flags)
        return out

    @staticmethod
    def _rel(t, p_robot):
        return (t.p[0] - p_robot[0], t.p[1] - p_robot[1], t.p[2] - p_robot[2])
