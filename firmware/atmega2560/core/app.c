/* app.c - see app.h. */
#include "app.h"
#include "hal.h"

#include <string.h>

typedef char ee_map_fits[(APP_EE_END <= HAL_EEPROM_SIZE && APP_EE_MISSION == 464u) ? 1 : -1];

#define FW_VERSION 0x00010000UL /* 0.1.0, MAVLink flight_sw_version layout major.minor.patch.type */

static void send(const link_t *l, const mavlink_message_t *msg)
{
    (void)link_send(l, msg);
}

/* STATUSTEXT copies all 50 text bytes: it gets a full, NUL-padded buffer, "prefix", then the
 * decimal of v unless v is TEXT_NO_NUMBER, then "suffix" (cut at 50 characters). */
#define TEXT_NO_NUMBER 0xFFFFFFFFUL
static void send_text_parts(app_t *a, uint8_t severity, const SUR_FLASH char *prefix, uint32_t v,
                            const SUR_FLASH char *suffix)
{
    char buf[MAVLINK_MSG_STATUSTEXT_FIELD_TEXT_LEN] = {0};
    size_t n = 0;
    while (*prefix && n < sizeof buf) {
        buf[n++] = *prefix++;
    }
    if (v != TEXT_NO_NUMBER) {
        char digits[10];
        uint8_t k = 0;
        do {
            digits[k++] = (char)('0' + v % 10u);
            v /= 10u;
        } while (v && k < sizeof digits);
        while (k && n < sizeof buf) {
            buf[n++] = digits[--k];
        }
    }
    while (*suffix && n < sizeof buf) {
        buf[n++] = *suffix++;
    }
    mavlink_message_t msg;
    mavlink_msg_statustext_pack_chan(SUR_SYSID, SUR_COMPID, a->host.chan, &msg, severity, buf, 0, 0);
    send(&a->host, &msg);
}

static void send_text(app_t *a, uint8_t severity, const SUR_FLASH char *text)
{
    send_text_parts(a, severity, text, TEXT_NO_NUMBER, SUR_FSTR(""));
}

static void send_heartbeat(app_t *a)
{
    mavlink_message_t msg;
    uint8_t base = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
    if (a->armed) {
        base |= MAV_MODE_FLAG_SAFETY_ARMED;
    }
    if (a->ctl.mode == SUR_MODE_MISSION) {
        base |= MAV_MODE_FLAG_AUTO_ENABLED;
    }
    uint8_t status = a->ctl.mode == SUR_MODE_FAULT ? MAV_STATE_CRITICAL : (a->armed ? MAV_STATE_ACTIVE : MAV_STATE_STANDBY);
    mavlink_msg_heartbeat_pack_chan(SUR_SYSID, SUR_COMPID, a->host.chan, &msg, MAV_TYPE_SUBMARINE,
                                    MAV_AUTOPILOT_GENERIC, base, a->ctl.mode, status);
    send(&a->host, &msg);
}

static void send_status(app_t *a)
{
    mavlink_message_t msg;
    uint16_t busy;
    uint32_t step;
    hal_cpu_load(&busy, &step);
    uint32_t lost = a->host.bad_frames + a->camera.bad_frames;
    for (uint8_t u = 0; u < HAL_UART_COUNT; u++) {
        lost += hal_uart_rx_lost(u);
    }
    mavlink_msg_sur_status_pack_chan(SUR_SYSID, SUR_COMPID, a->host.chan, &msg, hal_millis(), step,
                                     mstore_count(&a->mission.store), a->mission.current, busy, hal_stack_free(),
                                     (uint16_t)(lost > 0xFFFFu ? 0xFFFFu : lost), hal_eeprom_pending(), a->ctl.mode,
                                     a->ctl.avoid.state, hal_reset_cause());
    send(&a->host, &msg);
}

/* MISSION_CURRENT, the one place its state is worked out (periodic and in replies). */
static void send_mission_current(app_t *a)
{
    mavlink_message_t msg;
    uint16_t n = mstore_count(&a->mission.store);
    uint8_t state = n == 0 ? MISSION_STATE_NO_MISSION
                  : a->ctl.mode == SUR_MODE_MISSION ? MISSION_STATE_ACTIVE
                  : a->ctl.mode == SUR_MODE_HOLD ? MISSION_STATE_PAUSED
                  : a->ctl.mode == SUR_MODE_DONE ? MISSION_STATE_COMPLETE : MISSION_STATE_NOT_STARTED;
    mavlink_msg_mission_current_pack_chan(SUR_SYSID, SUR_COMPID, a->host.chan, &msg, a->mission.current, n, state, 0);
    send(&a->host, &msg);
}

/* MISSION_SET_CURRENT and MAV_CMD_DO_SET_MISSION_CURRENT (mavlink.io mission protocol): a
 * valid seq becomes the current item and MISSION_CURRENT answers; an invalid one is
 * refused with a STATUSTEXT and the current item stays. */
static bool set_current(app_t *a, uint16_t seq)
{
    uint16_t n = mstore_count(&a->mission.store);
    if (seq >= n || mission_is_home(&a->mission, seq)) {
        send_text_parts(a, MAV_SEVERITY_WARNING, SUR_FSTR("set current: no swimmable item "), seq, SUR_FSTR(""));
        return false;
    }
    a->mission.current = seq;
    send_mission_current(a);
    return true;
}

/* Why a mission cannot start now, as a STATUSTEXT; true when it can. */
static bool start_allowed(app_t *a)
{
    if (!a->armed) {
        send_text(a, MAV_SEVERITY_WARNING, SUR_FSTR("start refused: not armed"));
        return false;
    }
    if (mission_busy(&a->mission)) {
        send_text(a, MAV_SEVERITY_WARNING, SUR_FSTR("start refused: a mission transfer is in progress"));
        return false;
    }
    uint16_t n = mstore_count(&a->mission.store);
    if (n == 0 || (n == 1 && mission_is_home(&a->mission, 0))) {
        send_text(a, MAV_SEVERITY_WARNING, SUR_FSTR("start refused: no mission"));
        return false;
    }
    int out = mission_first_outside(&a->mission, &a->params);
    if (out >= 0) {
        send_text_parts(a, MAV_SEVERITY_WARNING, SUR_FSTR("start refused: item "), (uint16_t)out, SUR_FSTR(" outside the work volume"));
        return false;
    }
    return true;
}

static void send_param(app_t *a, uint8_t i)
{
    mavlink_message_t msg;
    char name[PARAM_NAME_LEN];
    params_name(i, name);
    mavlink_msg_param_value_pack_chan(SUR_SYSID, SUR_COMPID, a->host.chan, &msg, name, params_get(&a->params, (param_id_t)i),
                                      MAV_PARAM_TYPE_REAL32, PARAM_COUNT, i);
    send(&a->host, &msg);
}

static void send_autopilot_version(app_t *a)
{
    /* Sent with the 60-byte base payload (no uid2 extension) to fit the 64-byte buffers. */
    mavlink_autopilot_version_t v;
    memset(&v, 0, sizeof v);
    v.capabilities = MAV_PROTOCOL_CAPABILITY_MISSION_INT | MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                   | MAV_PROTOCOL_CAPABILITY_MAVLINK2;
    v.flight_sw_version = FW_VERSION;
    mavlink_message_t msg;
    msg.msgid = MAVLINK_MSG_ID_AUTOPILOT_VERSION;
    memcpy(_MAV_PAYLOAD_NON_CONST(&msg), &v, MAVLINK_MSG_ID_AUTOPILOT_VERSION_MIN_LEN);
    mavlink_finalize_message_chan(&msg, SUR_SYSID, SUR_COMPID, a->host.chan, MAVLINK_MSG_ID_AUTOPILOT_VERSION_MIN_LEN,
                                  MAVLINK_MSG_ID_AUTOPILOT_VERSION_MIN_LEN, MAVLINK_MSG_ID_AUTOPILOT_VERSION_CRC);
    send(&a->host, &msg);
}

static void send_command_ack(app_t *a, const mavlink_message_t *req, uint16_t cmd, uint8_t result)
{
    mavlink_message_t msg;
    mavlink_msg_command_ack_pack_chan(SUR_SYSID, SUR_COMPID, a->host.chan, &msg, cmd, result, 0, 0, req->sysid, req->compid);
    send(&a->host, &msg);
}

/* Item seq of the stored mission as guidance takes it. */
static bool load_item(app_t *a, uint16_t seq, guide_item_t *g)
{
    mstore_item_t it;
    if (mstore_read(&a->mission.store, seq, &it) != HAL_OK) {
        return false;
    }
    g->x = (float)it.x_e4 / 1e4f;
    g->y = (float)it.y_e4 / 1e4f;
    g->z = (float)it.z_e4 / 1e4f;
    g->accept_m = it.accept_mm ? (float)it.accept_mm / 1000.0f : params_get(&a->params, PARAM_WP_RADIUS);
    bool turns = (it.flags & MSTORE_F_TURNS) != 0;
    g->turns = turns ? (float)it.hold_cs / 100.0f : 0.0f;
    g->hold_s = turns ? 0.0f : (float)it.hold_cs / 100.0f;
    return true;
}

/* The first item at or after seq that is swum (not the home item), or the count. */
static uint16_t swimmable(app_t *a, uint16_t seq)
{
    return (seq == 0 && mission_is_home(&a->mission, 0)) ? 1u : seq;
}

static uint8_t start_mission(app_t *a)
{
    if (!start_allowed(a)) {
        return MAV_RESULT_DENIED;
    }
    const SUR_FLASH char *why = ctl_start_blocker(&a->ctl, &a->params, hal_millis());
    if (why != NULL) {
        send_text(a, MAV_SEVERITY_WARNING, why);
        return MAV_RESULT_DENIED;
    }
    uint16_t seq = swimmable(a, a->mission.current);
    guide_item_t g;
    if (seq >= mstore_count(&a->mission.store) || !load_item(a, seq, &g)) {
        seq = swimmable(a, 0);
        if (!load_item(a, seq, &g)) {
            return MAV_RESULT_FAILED;
        }
    }
    a->mission.current = seq;
    ctl_start(&a->ctl, &a->params, &g, seq);
    a->host_lost = false;
    send_mission_current(a);
    return MAV_RESULT_ACCEPTED;
}

static uint8_t do_command(app_t *a, const mavlink_command_long_t *c)
{
    switch (c->command) {
    case MAV_CMD_COMPONENT_ARM_DISARM:
        if (c->param1 == 1.0f) {
            a->armed = true;
        } else if (c->param1 == 0.0f) {
            a->armed = false;
            ctl_set_mode(&a->ctl, SUR_MODE_IDLE);
        } else {
            return MAV_RESULT_DENIED;
        }
        return MAV_RESULT_ACCEPTED;
    case MAV_CMD_MISSION_START:
        return start_mission(a);
    case MAV_CMD_DO_SET_MISSION_CURRENT: /* param1: seq (-1: keep), param2: 1 resets the mission */
        if (c->param1 != -1.0f) {
            if (!(c->param1 >= 0.0f && c->param1 < 65535.0f) || !set_current(a, (uint16_t)c->param1)) {
                return MAV_RESULT_DENIED;
            }
        } else {
            send_mission_current(a);
        }
        return MAV_RESULT_ACCEPTED;
    case MAV_CMD_DO_PAUSE_CONTINUE: /* param1 0: hold, 1: continue */
        if (c->param1 == 0.0f && a->ctl.mode == SUR_MODE_MISSION) {
            ctl_set_mode(&a->ctl, SUR_MODE_HOLD);
            return MAV_RESULT_ACCEPTED;
        }
        if (c->param1 == 1.0f && a->ctl.mode == SUR_MODE_HOLD) {
            ctl_set_mode(&a->ctl, SUR_MODE_MISSION);
            return MAV_RESULT_ACCEPTED;
        }
        return MAV_RESULT_DENIED;
    case MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN:
        if (c->param1 == 1.0f && !a->armed) {
            a->reset_pending = true;
            return MAV_RESULT_ACCEPTED;
        }
        return MAV_RESULT_DENIED;
    case MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
        send_autopilot_version(a);
        return MAV_RESULT_ACCEPTED;
    case MAV_CMD_REQUEST_MESSAGE:
        if (c->param1 == (float)MAVLINK_MSG_ID_AUTOPILOT_VERSION) {
            send_autopilot_version(a);
            return MAV_RESULT_ACCEPTED;
        }
        if (c->param1 == (float)MAVLINK_MSG_ID_HEARTBEAT) {
            send_heartbeat(a);
            return MAV_RESULT_ACCEPTED;
        }
        return MAV_RESULT_UNSUPPORTED;
    default:
        return MAV_RESULT_UNSUPPORTED;
    }
}

/* What follows from the parameters, in every module that keeps a copy. */
static void configure(app_t *a)
{
    ctl_configure(&a->ctl, &a->params);
    a->mission.retries = (uint8_t)params_get(&a->params, PARAM_MIS_RETRIES);
    a->mission.timeout_ms = (uint16_t)(params_get(&a->params, PARAM_MIS_TIMEOUT) * 1000.0f);
}

static void handle_host(app_t *a, const mavlink_message_t *msg)
{
    if (!sign_check(&a->sign, msg)) {
        return; /* refused by signing (counted), or SETUP_SIGNING */
    }
    switch (msg->msgid) {
    case MAVLINK_MSG_ID_HEARTBEAT:
        if (mavlink_msg_heartbeat_get_type(msg) == MAV_TYPE_GCS) {
            a->gcs_seen = true;
            a->gcs_hb_ms = hal_millis();
        }
        return;
    case MAVLINK_MSG_ID_COMMAND_LONG: {
        mavlink_command_long_t c;
        mavlink_msg_command_long_decode(msg, &c);
        if (link_for_us(c.target_system, c.target_component)) {
            send_command_ack(a, msg, c.command, do_command(a, &c));
        }
        return;
    }
    case MAVLINK_MSG_ID_PARAM_REQUEST_LIST: {
        mavlink_param_request_list_t r;
        mavlink_msg_param_request_list_decode(msg, &r);
        if (link_for_us(r.target_system, r.target_component)) {
            a->param_stream = 0;
            a->param_peer_sys = msg->sysid;
            a->param_peer_comp = msg->compid;
        }
        return;
    }
    case MAVLINK_MSG_ID_PARAM_REQUEST_READ: {
        mavlink_param_request_read_t r;
        mavlink_msg_param_request_read_decode(msg, &r);
        if (!link_for_us(r.target_system, r.target_component)) {
            return;
        }
        int i = r.param_index >= 0 ? r.param_index : params_find(r.param_id);
        if (i >= 0 && i < PARAM_COUNT) {
            send_param(a, (uint8_t)i);
        }
        return;
    }
    case MAVLINK_MSG_ID_PARAM_SET: {
        mavlink_param_set_t s;
        mavlink_msg_param_set_decode(msg, &s);
        if (!link_for_us(s.target_system, s.target_component)) {
            return;
        }
        int i = params_find(s.param_id);
        if (i < 0) {
            return; /* unknown names get no answer (the protocol's convention) */
        }
        int why = params_check(&a->params, (uint8_t)i, s.param_value);
        if (why == PARAMS_EORDER) {
            send_text(a, MAV_SEVERITY_WARNING, SUR_FSTR("PARAM_SET rejected: work volume min above max"));
        } else if (why != PARAMS_OK) {
            send_text(a, MAV_SEVERITY_WARNING, SUR_FSTR("PARAM_SET rejected: value outside limits"));
        } else {
            (void)params_set(&a->params, (uint8_t)i, s.param_value);
            configure(a);
        }
        send_param(a, (uint8_t)i); /* the value now in force */
        return;
    }
    case MAVLINK_MSG_ID_MISSION_SET_CURRENT: {
        mavlink_mission_set_current_t s;
        mavlink_msg_mission_set_current_decode(msg, &s);
        if (link_for_us(s.target_system, s.target_component)) {
            (void)set_current(a, s.seq);
        }
        return;
    }
    default:
        mission_handle(&a->mission, &a->params, &a->host, msg, hal_millis());
        return;
    }
}

void app_init(app_t *a)
{
    memset(a, 0, sizeof *a);
    link_init(&a->host, MAV_CHAN_HOST, HAL_UART_HOST);
    link_init(&a->camera, MAV_CHAN_CAMERA, HAL_UART_CAMERA);
    params_init(&a->params, APP_EE_PARAMS);
    mission_init(&a->mission, APP_EE_MISSION);
    ctl_init(&a->ctl, &a->params, hal_millis());
    obst_init(&a->obst);
    configure(a);
    telem_init(&a->telem);
    a->param_stream = PARAM_COUNT;
    sign_init(&a->sign, APP_EE_SIGN_META, APP_EE_SIGN_KEY, a->host.chan, hal_key_jumper());
}

bool app_busy(const app_t *a)
{
    return a->tick_events || a->beat_due || a->telem_due || a->ctl.avoid_due || a->ctl.avoid.w.stage != AVOID_STAGE_IDLE || mission_busy(&a->mission) || a->params.dirty || a->params.w_state != 0
        || a->param_stream < PARAM_COUNT
        || a->reset_pending || sign_busy(&a->sign) || a->ctl.sense.baro.in_flight || a->ctl.sense.cfg_step != 0 || hal_eeprom_pending() != 0;
}

static void send_reached(app_t *a, uint16_t seq)
{
    mavlink_message_t msg;
    mavlink_msg_mission_item_reached_pack_chan(SUR_SYSID, SUR_COMPID, a->host.chan, &msg, seq);
    send(&a->host, &msg);
}

/* SUR_AVOIDANCE: on every change of the state, at 5 Hz while not clear, 1 Hz when clear. */
static void send_avoidance(app_t *a)
{
    const avoid_t *v = &a->ctl.avoid;
    if (!link_can_send(&a->host, MAVLINK_MSG_ID_SUR_AVOIDANCE_LEN)) {
        return;
    }
    mavlink_message_t msg;
    mavlink_msg_sur_avoidance_pack_chan(SUR_SYSID, SUR_COMPID, a->host.chan, &msg, hal_millis(), v->t_zone, v->t_left,
                                        v->t_right, v->clearance_m, a->ctl.guide.yaw_sp, a->ctl.guide.depth_sp,
                                        v->obst_id, v->state);
    send(&a->host, &msg);
}

/* What the control step reported: the next item or the end (in the tick, at once). */
static void on_events(app_t *a, uint8_t ev)
{
    if (ev & CTL_EV_DONE) {
        uint16_t next = (uint16_t)(a->ctl.seq + 1u);
        guide_item_t g;
        if (next < mstore_count(&a->mission.store) && load_item(a, next, &g)) {
            a->mission.current = next;
            ctl_next(&a->ctl, &g, next);
        } else {
            ctl_set_mode(&a->ctl, SUR_MODE_DONE); /* thrusters neutral: it surfaces */
        }
    }
    a->tick_events |= ev;
}

/* ... and what the ground station hears of it, from app_poll. */
static void send_events(app_t *a)
{
    uint8_t ev = a->tick_events;
    a->tick_events = 0;
    if (ev & CTL_EV_REACHED) {
        send_reached(a, a->ctl.reached_seq);
    }
    if (ev & CTL_EV_DONE) {
        if (a->ctl.mode == SUR_MODE_DONE) {
            send_text(a, MAV_SEVERITY_INFO, SUR_FSTR("mission complete"));
        }
        send_mission_current(a);
    }
    if (ev & CTL_EV_SKIPPED) {
        send_text_parts(a, MAV_SEVERITY_WARNING, SUR_FSTR("item "), a->ctl.skipped_seq,
                        SUR_FSTR(" skipped: a static obstacle occupies it"));
    }
    if (ev & CTL_EV_AVOID) {
        send_avoidance(a);
    }
    if (ev & CTL_EV_FAULT_IMU) {
        send_text(a, MAV_SEVERITY_CRITICAL, SUR_FSTR("FAULT: IMU silent, thrusters off"));
    }
    if (ev & CTL_EV_FAULT_DEPTH) {
        send_text(a, MAV_SEVERITY_CRITICAL, SUR_FSTR("FAULT: depth sensor failed, thrusters off"));
    }
}

/* The camera's obstacle table: expiry, the camera's silence (a STATUSTEXT, the table
 * cleared), and every 5th tick one entry as SUR_TRACK on the host link (10 Hz over the
 * table's entries in turn). */
static void camera_watch(app_t *a, uint32_t now)
{
    obst_expire(&a->obst, &a->ctl.nav, now);
    bool ok = obst_camera_ok(&a->obst, now);
    if (a->obst.seen && !ok && !a->camera_lost) {
        a->camera_lost = true;
        send_text(a, MAV_SEVERITY_WARNING, SUR_FSTR("camera silent: obstacle table cleared"));
        for (uint8_t i = 0; i < OBST_MAX; i++) {
            a->obst.o[i].used = false;
        }
    } else if (ok) {
        a->camera_lost = false;
    }
    uint8_t phase = a->tick_phase; /* ticks % 50: % 10 and % 5 of it are those of ticks */
    if (phase % 10u == 7u && (a->ctl.avoid.state != SUR_AVOID_STATE_CLEAR || phase == 7u)) {
        send_avoidance(a);
    }
    if (phase % 5u != 0u) {
        return;
    }
    for (uint8_t k = 0; k < OBST_MAX; k++) {
        const obst_t *o = &a->obst.o[(uint8_t)((a->track_next + k) % OBST_MAX)];
        if (!o->used) {
            continue;
        }
        if (!link_can_send(&a->host, MAVLINK_MSG_ID_SUR_TRACK_LEN)) {
            return;
        }
        mavlink_message_t msg;
        uint32_t age = now - o->t_ms;
        mavlink_msg_sur_track_pack_chan(SUR_SYSID, SUR_COMPID, a->host.chan, &msg, o->t_ms, o->p[0], o->p[1], o->p[2],
                                        o->v[0], o->v[1], o->v[2], o->radius_m, o->half_height_m, o->sigma_pos_m,
                                        o->sigma_vel_mps, (uint16_t)(age > 0xFFFFu ? 0xFFFFu : age), o->id, o->flags);
        send(&a->host, &msg);
        a->track_next = (uint8_t)((a->track_next + k + 1u) % OBST_MAX);
        return;
    }
}

void app_poll(app_t *a)
{
    /* The sensors first (the IMU's 64-byte ring fills in 17 ms), then a bounded share of
     * each link: frames per link per wake, bytes per call (link_recv), so that a link at
     * full line rate starves neither the other link nor the sensors. */
    sense_poll(&a->ctl.sense, hal_millis(), params_get(&a->params, PARAM_IMU_AUTOCFG) >= 0.5f);
    if (a->beat_due) { /* the tick's once-a-second message, first as when the tick sent it */
        uint8_t due = a->beat_due;
        a->beat_due = 0;
        if (due & APP_BEAT_HEARTBEAT) {
            send_heartbeat(a);
        }
        if (due & APP_BEAT_STATUS) {
            send_status(a);
        }
        if (due & APP_BEAT_MISSION_CURRENT) {
            send_mission_current(a);
        }
    }
    uint8_t budget = sign_frames_per_poll(&a->sign, 8);
    while (budget-- && link_recv(&a->host, &a->msg)) {
        handle_host(a, &a->msg);
    }
    budget = 2; /* a camera report costs ~30 000 cycles to parse and take in */
    while (budget-- && link_recv(&a->camera, &a->msg)) {
        if (a->msg.msgid == MAVLINK_MSG_ID_SUR_OBSTACLE) {
            mavlink_sur_obstacle_t r;
            mavlink_msg_sur_obstacle_decode(&a->msg, &r);
            obst_ingest(&a->obst, &r, &a->ctl.nav, hal_millis());
        } else if (a->msg.msgid == MAVLINK_MSG_ID_HEARTBEAT) {
            obst_heard(&a->obst, hal_millis());
        }
    }
    uint32_t now = hal_millis();
    mission_poll(&a->mission, &a->host, now);
    if (a->mission.committed) { /* a new mission: the old one's progress means nothing */
        a->mission.committed = false;
        if (a->ctl.mode == SUR_MODE_MISSION || a->ctl.mode == SUR_MODE_HOLD || a->ctl.mode == SUR_MODE_DONE) {
            ctl_set_mode(&a->ctl, SUR_MODE_IDLE);
        }
    }
    params_poll(&a->params);
    sign_poll(&a->sign, &a->host, now);
    if (a->param_stream < PARAM_COUNT && link_can_send(&a->host, MAVLINK_MSG_ID_PARAM_VALUE_LEN)) {
        send_param(a, (uint8_t)a->param_stream++);
    }
    if (a->reset_pending && hal_eeprom_pending() == 0) {
        hal_request_reset();
    }
    if (a->tick_events) {
        send_events(a);
    }
    while (a->telem_due) {
        a->telem_due--;
        telem_tick(&a->telem, &a->ctl, &a->params, &a->host, &a->camera, now);
        camera_watch(a, now);
    }
    if (a->ctl.avoid_due || a->ctl.avoid.w.stage != AVOID_STAGE_IDLE) {
        hal_trace(HAL_TRACE_AVOID_BEGIN);
        on_events(a, ctl_avoid(&a->ctl, &a->obst, hal_millis()));
        hal_trace(HAL_TRACE_AVOID_END);
    }
}

/* The host link failsafe: a ground station was there and went quiet. */
static void host_link_check(app_t *a, uint32_t now)
{
    if (!a->gcs_seen || a->host_lost
        || (uint32_t)(now - a->gcs_hb_ms) < (uint32_t)params_get(&a->params, PARAM_FS_HOST_MS)) {
        if (a->host_lost && (uint32_t)(now - a->gcs_hb_ms) < 1000u) {
            a->host_lost = false; /* it is back */
        }
        return;
    }
    a->host_lost = true;
    if (a->ctl.mode == SUR_MODE_MISSION && params_get(&a->params, PARAM_FS_HOST_ACT) >= 0.5f) {
        ctl_set_mode(&a->ctl, SUR_MODE_HOLD);
        send_text(a, MAV_SEVERITY_WARNING, SUR_FSTR("host link lost: holding"));
    }
}

void app_tick(app_t *a)
{
    a->ticks++;
    uint8_t phase = (uint8_t)(a->tick_phase + 1u);
    a->tick_phase = phase = (phase == APP_TICK_HZ || a->ticks == 0u) ? 0u : phase;
    uint32_t now = hal_millis();
    on_events(a, ctl_tick(&a->ctl, &a->params, now, 1.0f / (float)APP_TICK_HZ));
    host_link_check(a, now);
    if (phase == 1u) {
        a->beat_due |= APP_BEAT_HEARTBEAT;
    } else if (phase == 2u) {
        a->beat_due |= APP_BEAT_STATUS;
    } else if (phase == 3u) {
        a->beat_due |= APP_BEAT_MISSION_CURRENT;
    }
    a->telem_due++;
}
