# SUR IV camera configuration: everything the lab may change, in one place (SI units).
# Plain MicroPython (also imported by CPython tests and the PC emulation).

# ---- camera link (DESIGN.md: 250000 8N1 is exact at the autopilot's 16 MHz)
UART_BUS = 3                 # OpenMV4 H7: UART 3 is P4 (TX) / P5 (RX)
BAUD = 250000
UART_TIMEOUT_CHAR_MS = 2     # a char is 40 us at 250000 baud; 2 ms is far above
SYSID = 1                    # the robot's system id
COMPID = 100                 # MAV_COMP_ID_CAMERA
AUTOPILOT_SYSID = 1          # ATTITUDE / LOCAL_POSITION_NED come from sysid 1 compid 1
AUTOPILOT_COMPID = 1
HEARTBEAT_PERIOD_MS = 1000
MAX_REPORTS_PER_FRAME = 4    # nearest tracks first; 62 bytes each

# ---- sensor and lens (QVGA RGB565; DESIGN.md: horizontal FOV 90 deg, vertical from 4:3)
WIDTH = 320
HEIGHT = 240
HFOV_DEG = 90.0
SETTLE_MS = 2000             # auto gain / white balance settle, then they are frozen
FRAME_LATENCY_MS = 0         # exposure-to-snapshot delay subtracted from the frame time
LENS_OFFSET_B = (0.20, 0.0, 0.0)   # lens position in body B (front of the sphere), m;
                                   # the camera looks along body x, image right = body y,
                                   # image down = body z

# ---- detection: find_blobs arguments
X_STRIDE = 2
Y_STRIDE = 1
PIXELS_THRESHOLD = 12
AREA_THRESHOLD = 12
MERGE_MARGIN = 2             # blobs of the same class closer than this (pixels) are merged
BORDER_PX = 1                # a blob this close to the frame edge is truncated
# A sphere cut by the left or right border only is measured from its top, bottom and inner
# edges (camgeom.measure_clipped) when its visible part is at least:
CLIP_MIN_H_PX = 16           # its height: the range's 1-sigma from the edges is about
                             # CLIP_EDGE_SIGMA_PX sqrt(2) / h, 9 % at 16 px (the area of a
                             # whole blob gives < 1 %); a 0.125 m sphere at the view's edge is
                             # 16 px high at ~3.5 m, 19 px at 3 m
CLIP_MIN_W_PX = 8            # its width: a few columns of edge noise or a merged speck must
                             # not pass for a sphere (the tangent test also wants about half
                             # the disc, so this binds only for small discs)
CLIP_EDGE_SIGMA_PX = 1.0     # 1-sigma of one edge of a clipped blob as the tracker is told:
                             # twice the single-frame spread (0.5 px: quantisation 0.29 px and
                             # the limb's colour against the threshold), because the edges'
                             # errors step slowly as a sphere moves (correlated over seconds),
                             # which a white-noise Kalman filter would otherwise trust too much
                             # (bench/camera.py: reported sigma_vel 0.6x of the velocity error
                             # at 0.5 px, 0.8x at 1.0 px, 2 m)
# Any other cut of a sphere (a near one at the edge of the view: cut at a corner, or its
# tangent points beyond the border) is fitted (camgeom.measure_cut): the silhouette the frame
# cuts, against the blob's box (each edge CLIP_EDGE_SIGMA_PX) and the square root of its
# pixels (this part of it: the rendered limb's threshold makes the area ~1 % short)
CUT_AREA_SIGMA = 0.01
CUT_MIN_W_PX = 16            # the visible part at least this wide and high: a narrower sliver's
CUT_MIN_H_PX = 32            # fit is far by 4-40 % (its limb is most of it), beyond its sigma
CUT_MAX_RMS = 2.0            # the fit's RMS residual in sigmas at most, else no measurement
CUT_MAX_REL_SIGMA = 0.25     # ... and its range's 1-sigma at most this part of the range
CUT_ROWS = 12                # the fit's pixels and centroid over this many rows at most (its cost)

# One entry per colour class, in find_blobs threshold order (blob.code() = 1 << index; a
# pixel goes to the first class that takes it). The defaults are tuned on the renderer's
# pool (hil/camera/render.py: pale blue tiles, LAB A <= -4 and B <= -3) for SCENARIO.md's
# colours red [220, 40, 40], green [40, 200, 60], yellow [230, 220, 40] out to 2.5-3 m, where
# the water has taken most of the red: measure them again in the real pool. Yellow and green
# differ in LAB mostly by B (yellow's lit top reaches A -43 like green): B 44 splits them.
# lab: (L_min, L_max, A_min, A_max, B_min, B_max), OpenMV's LAB.
# shape: "sphere", "hemisphere" (flat face up), "cylinder" (vertical axis).
# radius_m, half_height_m: the physical size the lab measured. Range comes from the blob's
# apparent size against this size (see camgeom.py): a wrong size scales the range.
# sigma_radius_m: how well the lab knows that size.
CLASSES = (
    {"name": "red", "lab": (5, 95, 8, 127, -5, 127), "shape": "sphere",
     "radius_m": 0.125, "half_height_m": 0.125, "sigma_radius_m": 0.005},
    {"name": "yellow", "lab": (20, 100, -45, 20, 44, 127), "shape": "hemisphere",
     "radius_m": 0.15, "half_height_m": 0.075, "sigma_radius_m": 0.005},
    {"name": "green", "lab": (5, 95, -128, -41, 12, 43), "shape": "cylinder",
     "radius_m": 0.10, "half_height_m": 0.50, "sigma_radius_m": 0.005},
)

# ---- measurement noise model (1 sigma), used by the tracker
BEARING_SIGMA_PX = 0.35      # centroid noise, pixels
AREA_SIGMA_K = 0.25          # relative area noise = AREA_SIGMA_K / sqrt(pixels)
RANGE_SIGMA_FRAC = 0.03      # floors, as parts of the range, in quadrature: along the ray and
LAT_SIGMA_FRAC = 0.015       # across it. A near blob's pixel noise alone claims millimetres,
                             # but its shading, the threshold and the pose hold it off by
                             # centimetres for seconds: a track that trusted the pixels took
                             # the next frames for another obstacle (D1 of Figs. 32-33 ran
                             # as three tracks at 0.7 m, one of them with a made-up velocity)

# ---- tracker
GATE_CHI2 = 16.0             # association gate on the 3-axis normalised innovation
CONFIRM_HITS = 3             # detections before a track is reported
EXPIRY_MS = 500              # a track not seen for this long is dropped (reported LOST once)
HOLD_MS = 1500               # ... unless it is hidden in a sphere blob that is not whole (a
                             # merge with another of its colour, or cut): held, up to this long
WHOLE_TOL = 0.08             # a sphere's blob is whole when its width and height are within
WHOLE_TOL_PX = 2.0           # this part of its silhouette's (from the area's range), plus this
ACCEL_SIGMA = 0.03           # white-acceleration process noise, m/s^2/sqrt(Hz)
VEL_PRIOR_SIGMA = 0.3        # velocity spread of a new track, m/s
DYNAMIC_SPEED_MIN = 0.03     # m/s: slower than this is static whatever the sigma
DYNAMIC_K = 2.5             # dynamic when speed > DYNAMIC_K * sigma_vel (and the minimum)
MAX_TRACKS = 8

# ---- robot pose (ATTITUDE / LOCAL_POSITION_NED from the autopilot at 10 Hz)
POSE_EXTRAPOLATE_MS = 300    # beyond this past the newest pose sample, hold it
OFFSET_SLEW_PPM = 200        # clock offset filter: how fast the estimate may sink
