# Camera geometry: pinhole model, bearing from the blob centroid, range and size from the
# blob's extent. Plain MicroPython (runs under CPython too).
#
# Frames: camera frame C has body axes at the lens (x forward along the optical axis, y right,
# z down). Pixel (i, j) covers [i, i+1) x [j, j+1); its centre is (i + 0.5, j + 0.5), and the
# principal point is the image centre (W/2, H/2). f = (W/2) / tan(HFOV/2) in pixels; square
# pixels, so the vertical FOV is 2 atan(tan(HFOV/2) H / W) (73.7 deg for 90 deg at 4:3).
#
# The assumption behind range: a monocular blob gives a direction and an apparent size, not
# both range and size. Each colour class has a known physical size (config.CLASSES, which the
# lab measures), and range is the distance at which that size gives the blob's apparent size:
# - sphere of radius R: the blob's solid angle Omega (pixels x cos^3(theta) / f^2 at the
#   centroid's off-axis angle theta) is a spherical cap of half-angle a with
#   cos a = 1 - Omega / (2 pi); centre distance d = R / sin a, along the centroid's ray.
# - hemisphere (flat face up): the blob is the lower half of the sphere's disc: Omega doubled,
#   and the flat face lies at the blob's top row; the reported centre is that of its vertical
#   extent, half_height below the face.
# - vertical cylinder of radius R: the mean width of the blob's rows (pixels / h) spans an
#   angle 2b around the centroid column; horizontal distance to the axis D = R / sin b; the
#   vertical centre and half-height from its top and bottom rims where they are in the
#   frame, else from one rim and the configured half-height (a full-depth cylinder: the
#   lab enters half the pool's depth).
# The silhouette must be whole: a blob touching the frame border (config.BORDER_PX) is
# truncated and gives too long a range, so it is not measured (a cylinder only needs its
# width whole: it may run off the top and bottom of the frame).
import math


class Pinhole:
    def __init__(self, width, height, hfov_deg):
        self.width = width
        self.height = height
        self.f = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        self.cu = width / 2.0
        self.cv = height / 2.0

    def ray(self, u, v):
        """Unnormalised direction (x, y, z) in C of the continuous pixel position (u, v)."""
        return (1.0, (u - self.cu) / self.f, (v - self.cv) / self.f)

    def project(self, x, y, z):
        """(u, v) of a point in C with x > 0 (continuous pixel coordinates)."""
        return (self.cu + self.f * y / x, self.cv + self.f * z / x)

    def truncated(self, blob, border, shape="sphere"):
        """True when the blob touches the frame border (within ``border`` pixels) where its
        size would be cut: left or right for every shape, top or bottom except for a
        cylinder (whose range comes from its width alone)."""
        if blob.x() < border or blob.x() + blob.w() > self.width - border:
            return True
        if shape == "cylinder":
            return False
        return blob.y() < border or blob.y() + blob.h() > self.height - border

    def measure(self, blob, cls, bearing_sigma_px, area_sigma_k, border=1):
        """Position (x, y, z) in C of the centre of the obstacle's vertical extent, 1-sigma
        (range, lateral), and the half-height, or None when the blob cannot be measured.
        ``cls`` is a config class."""
        shape = cls["shape"]
        R = cls["radius_m"]
        pixels = blob.pixels()
        if pixels <= 0:
            return None
        u = blob.cxf() + 0.5
        v = blob.cyf() + 0.5
        if shape == "cylinder":
            w = pixels / float(blob.h())
            b = 0.5 * (math.atan((u + w / 2.0 - self.cu) / self.f)
                       - math.atan((u - w / 2.0 - self.cu) / self.f))
            if b <= 0.0 or R / math.sin(b) > 1e3:
                return None
            dh = R / math.sin(b)
            psi = math.atan((u - self.cu) / self.f)
            x = dh * math.cos(psi)
            y = dh * math.sin(psi)
            z, half = self._cylinder_z(blob, x, R, cls["half_height_m"], v, border)
            # relative width noise: edge noise on both sides of each row
            rel = area_sigma_k / math.sqrt(pixels) * 1.4
            return (x, y, z, dh * rel + 0.002, dh * bearing_sigma_px / self.f, half)
        top = shape == "hemisphere"
        omega_px = pixels * (2.0 if top else 1.0)
        if top:
            v = float(blob.y())  # the flat face: the top edge of the blob
        rx, ry, rz = self.ray(u, v)
        n = math.sqrt(rx * rx + ry * ry + rz * rz)
        c = 1.0 / n
        omega = omega_px * c * c * c / (self.f * self.f)
        ca = 1.0 - omega / (2.0 * math.pi)
        if ca <= 0.0 or ca >= 1.0:
            return None
        sa = math.sqrt(1.0 - ca * ca)
        d = R / sa
        rel = 0.5 * area_sigma_k / math.sqrt(omega_px)
        z = d * rz / n
        if top:
            z += cls["half_height_m"]  # the dome hangs below the flat face
        return (d * rx / n, d * ry / n, z, d * rel + 0.002,
                d * bearing_sigma_px / self.f, cls["half_height_m"])

    def _cylinder_z(self, blob, x, R, half_cfg, v, border):
        """Vertical centre and half-height of a vertical cylinder whose axis is x ahead: from
        its top and bottom rims where they are in the frame (the rim nearest the camera
        bounds the silhouette on the side away from the optical axis, the far rim on the
        other), else from one rim and the configured half-height, else from the visible
        part."""
        cv, f = self.cv, self.f
        top = float(blob.y())
        bot = float(blob.y() + blob.h())
        zt = zb = None
        if blob.y() >= border:
            zt = ((x - R) if top < cv else (x + R)) * (top - cv) / f
        if blob.y() + blob.h() <= self.height - border:
            zb = ((x - R) if bot > cv else (x + R)) * (bot - cv) / f
        if zt is not None and zb is not None:
            return 0.5 * (zt + zb), 0.5 * (zb - zt)
        if zt is not None:
            return zt + half_cfg, half_cfg
        if zb is not None:
            return zb - half_cfg, half_cfg
        return x * (v - cv) / f, max(half_cfg, 0.5 * blob.h() * x / f)
