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
# - sphere of radius R: its silhouette is the ellipse that the cone of half-angle a around
#   the centre's direction (theta off the optical axis) cuts from the image plane; its area
#   (pixels / f^2) is pi S sqrt(1 - S) / (cos^2 theta - S)^1.5 with S = sin^2 a, and its
#   centre, the blob's centroid, lies beyond the centre's image (tan theta) at
#   sin theta cos theta / (cos^2 theta - S). Both solved for S and theta (_sphere_area);
#   centre distance d = R / sin a. (The flat-pixel solid angle pixels x cos^3 / f^2 at the
#   centroid, used before, was short by ~0.75 a^2 / 2 in range: 6.6 % at 0.3 m, 2.3 % at
#   0.5 m, and its centroid ray up to 4 deg off at 0.3 m, 20 deg off axis.)
# - hemisphere (flat face up): the blob is the lower half of the sphere's disc: its solid
#   angle Omega (pixels x cos^3(theta) / f^2 at the face's ray, theta off axis) doubled is a
#   spherical cap of half-angle a, cos a = 1 - Omega / (2 pi), d = R / sin a, and the flat
#   face lies at the blob's top row; the reported centre is that of its vertical extent,
#   half_height below the face.
# - vertical cylinder of radius R: the mean width of the blob's rows (pixels / h) spans an
#   angle 2b around the centroid column; horizontal distance to the axis D = R / sin b; the
#   vertical centre and half-height from its top and bottom rims where they are in the
#   frame, else from one rim and the configured half-height (a full-depth cylinder: the
#   lab enters half the pool's depth).
# The silhouette must be whole for the area: a blob touching the frame border
# (config.BORDER_PX) is truncated and its area gives too long a range (a cylinder only needs
# its width whole: it may run off the top and bottom of the frame).
#
# A sphere clipped at the left or the right border only (measure_clipped): its top and bottom
# rows inside the frame, its inner column edge (the right edge x + w when clipped on the
# left, the left edge x when clipped on the right) its own. The silhouette is the cone of
# half-angle a around the centre direction c (unit); every image line is a plane through
# the lens: row v has normal (t, 0, -1), t = (v - cv)/f, column u has (s, -1, 0),
# s = (u - cu)/f (length L = sqrt(1 + t^2) or sqrt(1 + s^2)). The cone touches such a plane
# iff n.c = +-L sin a, the sign the side of the line the sphere lies on (below the top
# row: -, above the bottom row: +, left of a right edge: +, right of a left edge: -). Three
# tangencies (blob.y(), blob.y() + blob.h(), the inner edge) are linear in c / sin a = g:
#   g0 = (b_top - b_bot) / (t_top - t_bot),  g2 = t_top g0 - b_top,  g1 = s g0 - b_col
# with b = sign x L; |c| = 1 gives sin a = 1/|g|, so the centre is R g and its distance
# R |g| (no trigonometry, no matrix). The pixel edges are the pixel boundaries (rays go
# through pixel centres, so the true tangent lies within half a pixel of them). Valid only
# when the silhouette's top and bottom points lie in the visible part (else the blob's top
# and bottom rows are those of the cut, not tangents): the top and bottom rows' tangent
# points (c less its component along the row's normal, projected) must lie inside the
# frame, which also rejects slivers; with config.CLIP_MIN_W_PX / CLIP_MIN_H_PX as floors.
# 1-sigma: each of the three edges moved by config.CLIP_EDGE_SIGMA_PX, the centre's moves
# along the ray and across it added in quadrature (about sigma sqrt(2) / h in range, and the
# inner edge's share, which grows off axis). Spheres only: a hemisphere (flat face up) cut
# at the side stays truncated. The same solve with its flat face as the top line (the face's
# plane holding the centre: b_top = 0) was tried on rendered frames: within 2 % when the
# camera is level with the face, but 0.2 m above or below it the face's rim is an ellipse
# whose top is not the centre's row, and the range came out up to 20 % short, beyond any
# honest sigma. A cylinder needs no such case (its width must be whole).
#
# Any other cut of a sphere's silhouette by the frame (measure_cut): a near sphere at the edge
# of the view is cut at a corner, or at one side with its top and bottom tangent points beyond
# the border (so the blob's top and bottom rows are not tangents). Its box's four edges, its
# pixels and its centroid are predicted for a trial centre g (over R): each silhouette edge is
# its tangent line where the tangent point lies in the frame, else where the cone crosses the
# frame's border beyond it, clamped to the frame; the pixels and centroid are the chords of
# the cone's rows (a quadratic per row, CUT_ROWS rows by the midpoint rule) clipped to the
# frame. Levenberg-Marquardt on g (3 unknowns, 7 residuals in sigmas: edges CLIP_EDGE_SIGMA_PX,
# sqrt(pixels) CUT_AREA_SIGMA of it, the centroid half an edge's sigma; finite-difference
# Jacobian), from the guess that the box's uncut extent is the diameter. The box and pixels
# alone leave two solutions for a corner cut (the area against g0 rises, then falls); the
# centroid tells them apart. 1-sigma from the fit's covariance.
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

    def sphere_extent(self, x, y, z, radius):
        """(width, height) in pixels of the silhouette of a sphere of ``radius`` centred at
        (x, y, z) in C: the ellipse of its cone (half-angle a, axis theta off the optical
        axis) has semi-axes sin a cos a / (cos^2 theta - sin^2 a) along the direction of
        its centre's image and sin a / sqrt(cos^2 theta - sin^2 a) across it (f units).
        None when the cone reaches the image plane's horizon."""
        d2 = x * x + y * y + z * z
        s2 = radius * radius / d2
        c2 = x * x / d2
        if x <= 0.0 or c2 <= s2:
            return None
        sa = math.sqrt(s2)
        a = sa * math.sqrt(1.0 - s2) / (c2 - s2)
        b = sa / math.sqrt(c2 - s2)
        r = math.sqrt(y * y + z * z)
        cp, sp = (y / r, z / r) if r > 0.0 else (1.0, 0.0)
        return (2.0 * self.f * math.sqrt(a * a * cp * cp + b * b * sp * sp),
                2.0 * self.f * math.sqrt(a * a * sp * sp + b * b * cp * cp))

    def whole(self, blob, x, y, z, radius, tol, tol_px):
        """True when the blob's box is the silhouette of one whole sphere at (x, y, z) in C
        (the area method's answer): width and height within ``tol`` of it plus ``tol_px``.
        A blob of two spheres of one colour merged, or of one cut by another obstacle or by
        the water surface, has the area of no sphere: its range came out 10-25 % off."""
        e = self.sphere_extent(x, y, z, radius)
        if e is None:
            return False
        return (abs(blob.w() - e[0]) <= tol * e[0] + tol_px
                and abs(blob.h() - e[1]) <= tol * e[1] + tol_px)

    def truncated(self, blob, border, shape="sphere"):
        """True when the blob touches the frame border (within ``border`` pixels) where its
        size would be cut: left or right for every shape, top or bottom except for a
        cylinder (whose range comes from its width alone)."""
        if blob.x() < border or blob.x() + blob.w() > self.width - border:
            return True
        if shape == "cylinder":
            return False
        return blob.y() < border or blob.y() + blob.h() > self.height - border

    def clip_side(self, blob, border):
        """-1 when the blob touches the left border only (within ``border`` pixels), 1 the
        right only, 2 both, 0 neither."""
        left = blob.x() < border
        right = blob.x() + blob.w() > self.width - border
        if left and right:
            return 2
        if left:
            return -1
        if right:
            return 1
        return 0

    def cone_centre(self, v_top, v_bot, u_col, side, R):
        """Centre (x, y, z) in C of the sphere of radius R whose silhouette cone touches row
        line v_top from below, row line v_bot from above and column line u_col from the left
        (side -1: u_col is its right edge) or from the right (side 1: its left edge); None
        when v_bot <= v_top. Continuous pixel coordinates (pixel edges); see the top of this
        file."""
        f = self.f
        tt = (v_top - self.cv) / f
        tb = (v_bot - self.cv) / f
        if tb <= tt:
            return None
        s = (u_col - self.cu) / f
        bt = -math.sqrt(1.0 + tt * tt)
        bb = math.sqrt(1.0 + tb * tb)
        bs = math.sqrt(1.0 + s * s)
        if side > 0:
            bs = -bs
        g0 = (bt - bb) / (tt - tb)
        return (R * g0, R * (s * g0 - bs), R * (tt * g0 - bt))

    def tangent_u(self, p, v):
        """Column where row line v touches the silhouette cone of a sphere centred at p (in
        C): the centre direction less its component along the row plane's normal."""
        t = (v - self.cv) / self.f
        p0 = p[0] - (t * p[0] - p[2]) * t / (1.0 + t * t)
        if p0 <= 0.0:
            return None
        return self.cu + self.f * p[1] / p0

    def measure_clipped(self, blob, cls, edge_sigma_px, min_w, min_h, border=1):
        """As ``measure`` for a sphere's blob cut by the left or the right frame border only
        (top and bottom rows inside): the centre from the three edges (see the top of this
        file), or None when the blob is not such a cut, not a sphere, narrower than
        ``min_w`` or lower than ``min_h`` pixels, or hides the silhouette's top or bottom."""
        if cls["shape"] != "sphere":
            return None
        side = self.clip_side(blob, border)
        if side != -1 and side != 1:
            return None
        y0 = blob.y()
        y1 = y0 + blob.h()
        if y0 < border or y1 > self.height - border:
            return None
        if blob.w() < min_w or blob.h() < min_h:
            return None
        u = float(blob.x() + blob.w()) if side < 0 else float(blob.x())
        R = cls["radius_m"]
        p = self.cone_centre(float(y0), float(y1), u, side, R)
        if p is None or p[0] <= R:
            return None
        lo = float(border)
        hi = float(self.width - border)
        for v in (float(y0), float(y1)):
            ut = self.tangent_u(p, v)
            if ut is None or ut < lo or ut > hi:
                return None
        d = math.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2])
        e = edge_sigma_px
        var_r = 0.0
        var_l = 0.0
        for k in range(3):
            q = self.cone_centre(y0 + (e if k == 0 else 0.0), y1 + (e if k == 1 else 0.0),
                                 u + (e if k == 2 else 0.0), side, R)
            if q is None:
                return None
            dx = q[0] - p[0]
            dy = q[1] - p[1]
            dz = q[2] - p[2]
            dr = (dx * p[0] + dy * p[1] + dz * p[2]) / d
            var_r += dr * dr
            var_l += dx * dx + dy * dy + dz * dz - dr * dr
        return (p[0], p[1], p[2], math.sqrt(var_r) + 0.002, math.sqrt(var_l),
                cls["half_height_m"])

    def _cut_view(self, g, rows):
        """The visible part of the silhouette of the sphere g (its centre over R, |g| =
        1 / sin a) in the frame: (left, right, top, bottom) in continuous pixels, and its
        pixels and centroid (u, v) over the rows ``rows`` = (y0, y1, n) by the midpoint rule
        on n rows, or None. A silhouette edge is its tangent line where the tangent point is
        in the frame, else where the cone crosses the frame's border beyond that point."""
        g0 = g[0]
        g1 = g[1]
        g2 = g[2]
        e = g0 * g0 - 1.0
        G = g0 * g0 + g1 * g1 + g2 * g2 - 1.0
        if e <= 0.0 or G <= 0.0:
            return None
        f = self.f
        cu = self.cu
        cv = self.cv
        W = float(self.width)
        H = float(self.height)
        out = []
        for axis in (0, 1):  # 0: columns (left, right) from g1; 1: rows (top, bottom) from g2
            ga = g1 if axis == 0 else g2
            gb = g2 if axis == 0 else g1
            h = math.sqrt(g0 * g0 + ga * ga - 1.0)
            lim_b = H if axis == 0 else W
            c_b = cv if axis == 0 else cu
            lim_a = W if axis == 0 else H
            c_a = cu if axis == 0 else cv
            for sign in (-1.0, 1.0):
                ta = (g0 * ga + sign * h) / e  # the tangent line (column s or row t)
                # the tangent point: along the other axis, the centre direction less its
                # component along the line's plane normal (as tangent_u)
                k = (ta * g0 - ga) / (1.0 + ta * ta)
                p0 = g0 - k * ta
                if p0 <= 0.0:
                    return None
                tb = c_b + f * gb / p0
                if 0.0 <= tb <= lim_b:
                    edge = c_a + f * ta
                else:
                    # where the cone crosses the border line (the other axis at 0 or lim_b)
                    sb = ((0.0 if tb < 0.0 else lim_b) - c_b) / f
                    q = g0 + gb * sb
                    A = ga * ga - G
                    B = 2.0 * ga * q
                    C = q * q - G * (1.0 + sb * sb)
                    D = B * B - 4.0 * A * C
                    if A >= 0.0 or D < 0.0:
                        return None
                    sq = math.sqrt(D)
                    r1 = (-B + sq) / (2.0 * A)
                    r2 = (-B - sq) / (2.0 * A)
                    edge = c_a + f * (r1 if sign < 0 else r2)
                if edge < 0.0:
                    edge = 0.0
                if edge > lim_a:
                    edge = lim_a
                out.append(edge)
        A = g1 * g1 - G
        if A >= 0.0:
            return None
        area = 0.0
        mu = 0.0
        mv = 0.0
        dv = (rows[1] - rows[0]) / rows[2]
        v = rows[0] + 0.5 * dv
        while v < rows[1]:
            tv = (v - cv) / f
            q = g0 + g2 * tv
            B = 2.0 * g1 * q
            C = q * q - G * (1.0 + tv * tv)
            D = B * B - 4.0 * A * C
            if D > 0.0:
                sq = math.sqrt(D)
                ua = cu + f * (-B + sq) / (2.0 * A)
                ub = cu + f * (-B - sq) / (2.0 * A)
                if ua < 0.0:
                    ua = 0.0
                if ub > W:
                    ub = W
                if ub > ua:
                    area += ub - ua
                    mu += (ub - ua) * (ua + ub) * 0.5
                    mv += (ub - ua) * v
            v += dv
        if area <= 0.0:
            return None
        out.append(area * dv)
        out.append(mu / area)
        out.append(mv / area)
        return out

    def _cut_res(self, g, obs, rows, s_edge, s_area):
        """Residuals (in sigmas) of the sphere g against the blob's box, pixels and
        centroid (the centroid's sigma half an edge's)."""
        m = self._cut_view(g, rows)
        if m is None:
            return None
        r = [(m[k] - obs[k]) / s_edge for k in range(4)]
        r.append((math.sqrt(m[4]) - math.sqrt(obs[4])) / s_area)
        r.append((m[5] - obs[5]) * 2.0 / s_edge)
        r.append((m[6] - obs[6]) * 2.0 / s_edge)
        return r

    def measure_cut(self, blob, cls, edge_sigma_px, area_rel_sigma, max_rms, max_rel_sigma, rows_max,
                    border=1):
        """As ``measure`` for a sphere's blob cut by the frame's border anywhere (a near
        sphere at the edge of the view, or cut at a corner): the centre whose silhouette,
        cut by the frame as the camera cuts it, has the blob's box, pixels and centroid, by
        Gauss-Newton steps (Levenberg-Marquardt damped) on g = centre / R from the guess that
        the box's uncut extent is the silhouette's diameter; the pixels and centroid over at
        most ``rows_max`` rows. Residuals: each edge against ``edge_sigma_px``, the centroid
        against half of it, sqrt(pixels) against ``area_rel_sigma`` of it; 1-sigma from the
        fit's covariance. None when it does not converge to an RMS residual of ``max_rms``
        sigmas, the solution is not in front of the lens, or its range's 1-sigma is over
        ``max_rel_sigma`` of the range."""
        if cls["shape"] != "sphere":
            return None
        pixels = float(blob.pixels())
        if pixels <= 0.0:
            return None
        R = cls["radius_m"]
        f = self.f
        x0 = float(blob.x())
        x1 = float(blob.x() + blob.w())
        y0 = float(blob.y())
        y1 = float(blob.y() + blob.h())
        obs = (x0, x1, y0, y1, pixels, blob.cxf() + 0.5, blob.cyf() + 0.5)
        rows = (y0, y1, min(blob.h(), rows_max))
        cut_l = x0 < border
        cut_r = x1 > self.width - border
        cut_t = y0 < border
        cut_b = y1 > self.height - border
        # the guess: the uncut extent is the silhouette's diameter
        rho = 0.5 * max(x1 - x0, y1 - y0)
        uc = x0 + rho if cut_r and not cut_l else (x1 - rho if cut_l and not cut_r else 0.5 * (x0 + x1))
        vc = y1 - rho if cut_t and not cut_b else (y0 + rho if cut_b and not cut_t else 0.5 * (y0 + y1))
        ray = self.ray(uc, vc)
        n = math.sqrt(ray[0] * ray[0] + ray[1] * ray[1] + ray[2] * ray[2])
        sa = math.sin(math.atan(rho / f) / n)
        if sa <= 0.0:
            return None
        g = [ray[0] / n / sa, ray[1] / n / sa, ray[2] / n / sa]
        s_area = area_rel_sigma * math.sqrt(pixels)
        lam = 1e-3
        r = self._cut_res(g, obs, rows, edge_sigma_px, s_area)
        if r is None:
            return None
        cost = sum(x * x for x in r)
        JtJ = None
        gain = 0.0
        for _ in range(12):
            J = []
            for k in range(3):
                h = 1e-4 * (abs(g[k]) + 1.0)
                gk = list(g)
                gk[k] += h
                rk = self._cut_res(gk, obs, rows, edge_sigma_px, s_area)
                if rk is None:
                    return None
                J.append([(rk[i] - r[i]) / h for i in range(7)])
            JtJ = [[sum(J[a][i] * J[b][i] for i in range(7)) for b in range(3)] for a in range(3)]
            Jtr = [sum(J[a][i] * r[i] for i in range(7)) for a in range(3)]
            while True:
                M = [[JtJ[a][b] * ((1.0 + lam) if a == b else 1.0) for b in range(3)] for a in range(3)]
                d = _solve3(M, [-x for x in Jtr])
                if d is None:
                    return None
                gn = [g[k] + d[k] for k in range(3)]
                rn = self._cut_res(gn, obs, rows, edge_sigma_px, s_area)
                cn = sum(x * x for x in rn) if rn is not None else None
                if cn is not None and cn <= cost:
                    g, r, gain, cost = gn, rn, cost - cn, cn
                    lam *= 0.3
                    break
                lam *= 10.0
                if lam > 1e6:
                    break
            # no step taken, or the last one gained under 1 % (converged)
            if lam > 1e6 or gain < 0.01 * (cost + gain) or cost < 0.01:
                break
        if math.sqrt(cost / 7.0) > max_rms or g[0] <= 1.0:
            return None
        C = _inv3(JtJ)
        if C is None:
            return None
        p = (R * g[0], R * g[1], R * g[2])
        dn = math.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2])
        u = (p[0] / dn, p[1] / dn, p[2] / dn)
        var_r = R * R * sum(u[a] * C[a][b] * u[b] for a in range(3) for b in range(3))
        var_t = R * R * (C[0][0] + C[1][1] + C[2][2])
        s_r = math.sqrt(max(var_r, 0.0)) + 0.002
        if s_r > max_rel_sigma * dn:
            return None  # ill-conditioned (a sliver of a sphere beside the lens)
        return (p[0], p[1], p[2], s_r, math.sqrt(max(var_t - var_r, 0.0)), cls["half_height_m"])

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
        if shape == "sphere":
            return self._sphere_area(u, v, pixels, R, bearing_sigma_px, area_sigma_k)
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

    def _sphere_area(self, u, v, pixels, R, bearing_sigma_px, area_sigma_k):
        """A whole sphere's centre from its blob's area and centroid (u, v): the silhouette is
        the ellipse of the cone (axis at theta off the optical axis, half-angle a) on the
        image plane, area pi S sqrt(1 - S) / (cos^2 theta - S)^1.5 in f^2 units with
        S = sin^2 a, its centre (the centroid) at tan-distance rho = sin theta cos theta /
        (cos^2 theta - S) from the principal point, towards the axis's image: S and
        T = tan theta from (area, rho) by Newton steps on S (warm-started) inside a
        fixed-point loop on T."""
        f = self.f
        du = (u - self.cu) / f
        dv = (v - self.cv) / f
        rho = math.sqrt(du * du + dv * dv)
        area = pixels / (f * f)
        la = math.log(area / math.pi)
        T = rho
        S = 0.0
        for _ in range(6):      # 6 x 2 steps: within 2e-6 in sin a and theta up to 52 deg
            c2 = 1.0 / (1.0 + T * T)
            if S <= 0.0 or S >= c2:
                S = area * c2 * math.sqrt(c2) / math.pi  # the small-cone guess
                if S >= c2:
                    S = 0.5 * c2
            for _ in range(2):
                g = math.log(S) + 0.5 * math.log(1.0 - S) - 1.5 * math.log(c2 - S) - la
                dg = 1.0 / S + 1.5 / (c2 - S) - 0.5 / (1.0 - S)
                s_new = S - g / dg
                if s_new <= 0.0:
                    s_new = 0.5 * S
                elif s_new >= c2:
                    s_new = 0.5 * (S + c2)
                S = s_new
            T = 2.0 * rho * (1.0 - S) / (1.0 + math.sqrt(1.0 + 4.0 * rho * rho * S * (1.0 - S)))
        if S <= 0.0 or S >= 1.0:
            return None
        d = R / math.sqrt(S)
        k = T / rho if rho > 0.0 else 0.0
        rx, ry, rz = 1.0, k * du, k * dv
        n = math.sqrt(rx * rx + ry * ry + rz * rz)
        rel = 0.5 * area_sigma_k / math.sqrt(pixels)
        return (d / n, d * ry / n, d * rz / n, d * rel + 0.002, d * bearing_sigma_px / f, R)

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


def _det3(M):
    return (M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1])
            - M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0])
            + M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]))


def _inv3(M):
    d = _det3(M)
    if d == 0.0:
        return None
    return [[(M[(j + 1) % 3][(i + 1) % 3] * M[(j + 2) % 3][(i + 2) % 3]
              - M[(j + 1) % 3][(i + 2) % 3] * M[(j + 2) % 3][(i + 1) % 3]) / d for j in range(3)]
            for i in range(3)]


def _solve3(M, b):
    inv = _inv3(M)
    if inv is None:
        return None
    return [sum(inv[i][j] * b[j] for j in range(3)) for i in range(3)]
