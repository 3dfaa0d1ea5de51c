/*
 * nav.h - where the robot is: attitude from the IMU, depth from the pressure sensor, the
 * horizontal position by dead reckoning, as the paper does (section 4.2: distance and angle
 * from the start), with a speed model driven by the thrust the mixer really commands.
 *
 * Attitude: the JY901's roll and pitch; yaw in W is the IMU's yaw minus its value at the
 * mission start plus NAV_YAW0 (the robot is put in the water at the start point facing
 * NAV_YAW0; the IMU's yaw zero is its power-on heading). Depth of the centre: the sensor's
 * depth plus DEPTH_OFS (the sensor sits that far above the centre); its rate vz: the readings'
 * differences over their real interval (from the driver's clock: ~21 ms polled often, ~84 ms
 * on the AVR image), low-passed over NAV_TAU_VZ_S (one difference is mostly noise).
 * Speed: surge u from m_eff du/dt = F_x - (k_l u + k_q u|u|) with the body force F_x the
 * jets give: each unit's thrust and nozzle angle follow what the mixer commands through the
 * motor's lag NAV_TAU_T and the servo's rate-limited lag (nav_actuators: a nozzle that swings
 * through the vertical to reverse its tangential force takes up to half a second, and a
 * lag on the commanded force alone made the estimate 20 % slow in fast turns), and the drag
 * coefficients as parameters (the same law the guidance inverts), the quadratic part on the
 * speed through the water, vz's included (a sphere's drag opposes the velocity: a dive slows
 * the surge; without it the 12-target tour's estimate ended 0.08-0.11 m off); sway likewise;
 * the turn rate couples them (u' += r v, v' -= r u: the momentum stays in the water's
 * frame). Position: x, y integrate the body velocity rotated by yaw. The water's current
 * and any unmodelled force are not seen: the horizontal error grows with the path, and the
 * honest figure is sigma_h = NAV_DR_ERR * path + NAV_DR_ERR0 (a parameter the lab
 * fits in the pool; the simulator's campaigns measure it). The vertical sigma is the
 * sensor's, a parameter too.
 *
 * Contacts: the pool's walls stop the robot while the speed model, which knows only the
 * jets, would swim on through them (the estimate then runs off by the rest of the leg). The
 * accelerometer sees a contact: its horizontal specific force, gravity removed with roll
 * and pitch, departs from the model's acceleration by more than NAV_CONTACT_A (|ex| + |ey|
 * in W: a bump on a wall gives 0.6-3 m/s^2, the model's error while swimming < 0.1, the
 * sensor's noise with the attitude's 0.2 deg error ~0.04 per axis). The departure's
 * direction, snapped to the nearest axis (W's axes run along the pool's walls, DESIGN.md),
 * is the wall's normal: the estimate's speed into the wall is dropped (the robot pressed
 * against it, or sliding along it) until the estimate is NAV_CONTACT_OFF_M clear of the
 * wall (the jets pushing it away). One wall per axis (a corner holds two); a new contact
 * replaces its axis's. The bump's impulse itself is not integrated: it takes off the speed
 * into the wall, which is what is dropped.
 */
#ifndef SUR_NAV_H
#define SUR_NAV_H

#include <stdbool.h>
#include <stdint.h>

typedef struct {
    /* the first seven in the parameters' order, PARAM_NAV_M_EFF .. PARAM_NAV_DR_ERR0 */
    float m_eff_kg;     /* mass plus added mass */
    float k_lin, k_quad; /* drag: N/(m/s), N/(m/s)^2 */
    float tau_thrust_s; /* NAV_TAU_T: a motor's thrust follows its pulse with this lag */
    float yaw0_w_rad;   /* NAV_YAW0 */
    float dr_err, dr_err0;
    float depth_ofs_m;  /* DEPTH_OFS */
    float z_sigma_m;
    float inv_m_eff;      /* 1 / m_eff_kg, kept by the owner of the config (no divides per step) */
    /* kept by the owner too, for its step dt: */
    int16_t lag_q16;      /* the motor's lag over a step, dt / (tau_thrust + dt / 2) in Q16 (0: none) */
    int16_t srv_k_q16;    /* the servo's lag over a step, dt / NAV_SERVO_TAU_S in Q16 (< 0.5) ... */
    int16_t srv_step;     /* ... at most this many 1/32 us a step (NAV_SERVO_RPS) */
    float ft_n_lsb, fz_n_lsb; /* N per unit of nav_actuators' thrust x sin, thrust x cos products */
} nav_cfg_t;

typedef struct {
    float roll, pitch, yaw;   /* rad; yaw in W */
    float rate[3];            /* body rates, rad/s */
    float x, y, z;            /* W, m (z: depth of the centre) */
    float u, v;               /* body surge / sway speed, m/s */
    float vx, vy, vz;         /* W velocity, m/s (vz low-passed, NAV_TAU_VZ_S) */
    float path_m;             /* dead-reckoned path since the reset */
    float sigma_h_m, sigma_z_m;
    float yaw_imu_ref;        /* IMU yaw at the last position reset */
    uint32_t z_t_ms;          /* when the last depth reading was taken (for vz) */
    float fx_n, fy_n;         /* the body force the speed model is driven by (heading frame) */
    int16_t unit_tq[4];       /* each unit's thrust as it really is: 1/32 us of motor pulse ... */
    int16_t unit_x[4];        /* ... and its nozzle: 1/32 us of servo pulse from the vertical */
    float acc_b[2];           /* the accelerometer's body x, y specific force, m/s^2 */
    float wall_c[2];          /* the walls met last along x and y: at wall_c[axis] ... */
    uint8_t wall;             /* ... while bit axis is set, ... */
    uint8_t wall_out;         /* ... with the pool on its + side (bit set) or - side */
    bool have_att, have_depth, have_acc;
} nav_t;

#define NAV_G 9.80665f         /* m/s^2 */
#define NAV_CONTACT_A 0.4f      /* m/s^2: |ex| + |ey| (measured less modelled) above this is a contact */
#define NAV_CONTACT_OFF_M 0.05f /* a contact holds until the estimate is this far clear of its plane */
#define NAV_SERVO_TAU_S 0.05f   /* the nozzle servo: a first-order lag ... */
#define NAV_SERVO_RPS 6.0f      /* ... at most this fast (rad/s) */
#define NAV_TAU_VZ_S 0.25f      /* vz: the depth readings' differences low-passed with this lag */

void nav_init(nav_t *n);

/* Start point: position (0, 0), path 0, yaw referenced to the IMU's present yaw. */
void nav_reset_origin(nav_t *n, const nav_cfg_t *c);

/* New IMU attitude (body Euler angles, IMU yaw) and rates. */
void nav_attitude(nav_t *n, const nav_cfg_t *c, const float euler_rad[3], const float rate_rps[3]);

/* New accelerometer sample: specific force in B, m/s^2 (JY901). */
void nav_accel(nav_t *n, const float acc_b[3]);

/* New sensor depth, m, taken at t_ms (the driver's clock, ms): z, and vz from the readings'
 * differences over their real interval, low-passed (NAV_TAU_VZ_S). */
void nav_depth(nav_t *n, const nav_cfg_t *c, float sensor_depth_m, uint32_t t_ms);

/* Dead reckoning over dt from the jets' forces (tangential ft, downward fz, per unit, as
 * nav_actuators gives them: finite by construction, not checked again): their body force
 * through b (the mixer's effectiveness rows Fx, Fy, Fz), its horizontal parts along and
 * across the heading with the roll and pitch (small angles: a tilted robot's vertical
 * thrust pushes it forward or sideways too). No trigonometry but the heading's. */
void nav_propagate(nav_t *n, const nav_cfg_t *c, const float ft[4], const float fz[4], const float b[3][8], float dt_s);

/* The units' force as it really is, from the pulses the mixer writes: the motor's thrust
 * follows its pulse (1000-2000 us over 0-T_max) with NAV_TAU_T, the nozzle its servo's pulse
 * (1000-2000 us over [0, pi]) with the servo's lag NAV_SERVO_TAU_S at most NAV_SERVO_RPS
 * (DESIGN.md's servo). Writes each unit's tangential and vertical force, ft[i] and fz[i],
 * for nav_propagate, one step on. Integer arithmetic but the last two products. */
void nav_actuators(nav_t *n, const nav_cfg_t *c, const uint16_t servo_us[4], const uint16_t motor_us[4], float ft[4],
                   float fz[4]);

/* The surge force that holds speed u against the drag law (the guidance's feedforward). */
float nav_drag_n(const nav_cfg_t *c, float u);

#endif /* SUR_NAV_H */
