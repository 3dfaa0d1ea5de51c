"""The firmware core's pure modules (JY901 parser, MS5837 arithmetic, PID, mixer, avoidance, dead
reckoning) through cffi, for unit and property tests: the same objects as the native build (its static library
build/native/libsurfw.a, the core compiled with the robot's warning flags), called directly.

    units = load()
    j = units.ffi.new("jy901_t *"); units.lib.jy901_init(j)
"""

from __future__ import annotations

import importlib.machinery
import importlib.util

from hil.backends import native_build

CDEF = """
typedef struct {
    float accel_mps2[3];
    float rate_rps[3];
    float euler_rad[3];
    float temp_c;
    uint16_t good, bad;
    ...;
} jy901_t;
void jy901_init(jy901_t *j);
uint8_t jy901_feed(jy901_t *j, const uint8_t *data, uint8_t n);
void jy901_setup_cmd(uint8_t i, uint8_t out[5]);

uint8_t ms5837_crc4(const uint16_t prom[8]);
void ms5837_compensate(const uint16_t prom[8], uint32_t d1, uint32_t d2, int32_t *temp_c100, int32_t *p_mbar10);

typedef struct {
    float kp, ki, kd, d_hz, i_max, out_max;
    bool wrap;
    float integ, d_filt, last_meas;
    bool primed;
    ...;
} pid_loop_t;
void pid_init(pid_loop_t *p, float kp, float ki, float kd, float d_hz, float i_max, float out_max, bool wrap);
void pid_reset(pid_loop_t *p);
float pid_update(pid_loop_t *p, float setpoint, float measurement, float dt_s, int sat);
float pid_wrap_pi(float x);

typedef struct { float azimuth_rad, r_m, h_m; } mix_unit_t;
typedef struct {
    float b[6][8];
    float nz_val[48];
    uint8_t nz_row[48], nz_end[6], nz_gend[6];
    float t_max_n;
    float alpha_rad[4];
    float thrust_n[4];
    float unit_ft[4], unit_fz[4];
    uint8_t sat_pos, sat_neg;
    ...;
} mix_t;
int mix_init(mix_t *x, float t_max_n);
void mix_frame(uint8_t i, mix_unit_t *u);
void mix_update(mix_t *x, const float wrench[6], uint16_t pulse_us[8]);
void mix_neutral(mix_t *x, uint16_t pulse_us[8]);

bool avoid_conflict(float px, float py, float vx, float vy, float r, float rv);
float avoid_time_to_zone(float px, float py, float vx, float vy, float r);
bool avoid_boundary_velocity(float px, float py, float r, float rv, float ox, float oy, float s, int8_t side,
                             float *vx, float *vy);
float avoid_turn_time(float dpsi, float w0, float w_max, float a_max);
typedef struct {
    float p[3], v[3];
    float radius_m, half_height_m, sigma_pos_m, sigma_vel_mps;
    uint32_t t_ms;
    uint8_t id, flags;
    uint8_t n;
    bool used;
    bool lost;
} obst_t;
typedef struct { obst_t o[4]; ...; } obst_table_t;
typedef struct {
    uint8_t mode;
    float k_timing, k_sigma, margin_m, w_max, a_max, hold_s, speed_mps;
    float x_min, x_max, y_min, y_max, z_min, z_max;
} avoid_cfg_t;
typedef struct { float x, y, z, yaw, yaw_rate; float des_x, des_y, des_yaw, des_speed; } avoid_robot_t;
typedef struct {
    float px, py, ox, oy, r, rv, p2, h2, q;
    bool in_way;
    ...;
} avoid_geo_t;
typedef struct {
    avoid_geo_t g[4];
    float s_yaw[2], s_t[2], s_dev[2];
    float tl, trr, prim_t;
    int8_t prim;
    uint8_t conflicts, prim_id, prim_flags, prim_n;
    bool skip;
    ...;
} avoid_work_t;
typedef struct {
    uint8_t state;
    int8_t side;
    uint8_t obst_id, obst_idx;
    bool active;
    float t_zone, t_left, t_right, clearance_m;
    float yaw_cmd, depth_cmd;
    float t_end_s, t_occ_s;
    uint8_t occ_id;
    uint16_t manoeuvres;
    uint8_t flips;
    uint8_t side_id;
    avoid_work_t w;
    ...;
} avoid_t;
void avoid_target_changed(avoid_t *a);
void avoid_reset(avoid_t *a);
void avoid_init(avoid_t *a);
bool avoid_update(avoid_t *a, const avoid_cfg_t *c, const obst_table_t *t, const avoid_robot_t *r, float tx,
                  float ty, float tz, float depth_des, uint32_t now_ms, float dt_s);
void obst_init(obst_table_t *t);
typedef struct {
    uint32_t time_boot_ms;
    float x, y, z, vx, vy, vz, radius, half_height, sigma_pos, sigma_vel, sigma_radius;
    uint8_t id, flags;
    ...;
} mavlink_sur_obstacle_t;

typedef struct {
    float m_eff_kg, k_lin, k_quad, tau_thrust_s, yaw0_w_rad, dr_err, dr_err0, depth_ofs_m, z_sigma_m;
    float inv_m_eff;
    int16_t lag_q16, srv_k_q16, srv_step;
    float ft_n_lsb, fz_n_lsb;
} nav_cfg_t;
typedef struct {
    float roll, pitch, yaw;
    float rate[3];
    float x, y, z;
    float u, v;
    float vx, vy, vz;
    float path_m;
    float sigma_h_m, sigma_z_m;
    int16_t unit_tq[4], unit_x[4];
    float wall_c[2];
    uint8_t wall, wall_out;
    bool have_att, have_depth, have_acc;
    ...;
} nav_t;
void nav_init(nav_t *n);
void nav_reset_origin(nav_t *n, const nav_cfg_t *c);
void nav_attitude(nav_t *n, const nav_cfg_t *c, const float euler_rad[3], const float rate_rps[3]);
void nav_accel(nav_t *n, const float acc_b[3]);
void nav_depth(nav_t *n, const nav_cfg_t *c, float sensor_depth_m, uint32_t t_ms);
void nav_propagate(nav_t *n, const nav_cfg_t *c, const float ft[4], const float fz[4], const float b[3][8], float dt_s);
void nav_actuators(nav_t *n, const nav_cfg_t *c, const uint16_t servo_us[4], const uint16_t motor_us[4], float ft[4],
                   float fz[4]);
void obst_ingest(obst_table_t *t, const mavlink_sur_obstacle_t *r, const nav_t *n, uint32_t now_ms);
float obst_moves(const obst_t *o);
"""

_mod = None


def load():
    """The cffi module (built into build/native/units when missing or older than the core)."""
    global _mod
    if _mod is not None:
        return _mod
    native_build.build("plain")  # the core's objects, in libsurfw.a
    v = native_build.VARIANTS["plain"]
    lib = v["dir"] / "libsurfw.a"
    out = v["dir"] / "units"
    out.mkdir(parents=True, exist_ok=True)
    name = "_sur_core_units"
    built = sorted(out.glob(name + "*.so"))
    stamp = out / "cdef.txt"  # the declarations it was built with: a change here rebuilds it too
    if (not built or built[0].stat().st_mtime < lib.stat().st_mtime or not stamp.exists()
            or stamp.read_text() != CDEF):
        from cffi import FFI
        ffi = FFI()
        ffi.cdef(CDEF)
        core = native_build.FW / "core"
        ffi.set_source(name, '#include "jy901.h"\n#include "ms5837.h"\n#include "pid.h"\n#include "mix.h"\n'
                             '#include "avoid.h"\n#include "nav.h"\n',
                       include_dirs=[str(native_build.FW), str(core), str(native_build.FW / "port" / "native"),
                                     str(native_build.GEN / "c"), str(native_build.GEN / "c" / "sur")],
                       extra_objects=[str(lib)],
                       # (MAVLink's generated headers warn in the wrapper, not in the core)
                       extra_compile_args=v["cflags"] + ["-Wno-address-of-packed-member"],
                       extra_link_args=v["ldflags"] + ["-lm"])
        for old in built:
            old.unlink()
        ffi.compile(tmpdir=str(out), verbose=False)
        stamp.write_text(CDEF)
        built = sorted(out.glob(name + "*.so"))
    loader = importlib.machinery.ExtensionFileLoader(name, str(built[0]))
    spec = importlib.util.spec_from_file_location(name, str(built[0]), loader=loader)
    mod = importlib.util.module_from_spec(spec)
    loader.exec_module(mod)
    _mod = mod
    return mod
