/* app.c - see app.h. */
#include "app.h"
#include "hal.h"

#include <string.h>

typedef char ee_map_fits[(APP_EE_END <= HAL_EEPROM_SIZE) ? 1 : -1];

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
    if (a->mode == SUR_MODE_MISSION) {
        base |= MAV_MODE_FLAG_AUTO_ENABLED;
    }
    uint8_t status = a->mode == SUR_MODE_FAULT ? MAV_STATE_CRITICAL : (a->armed ? MAV_STATE_ACTIVE : MAV_STATE_STANDBY);
    mavlink_msg_heartbeat_pack_chan(SUR_SYSID, SUR_COMPID, a->host.chan, &msg, MAV_TYPE_SUBMARINE,
                                    MAV_AUTOPILOT_GENERIC, base, a->mode, status);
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
                                     (uint16_t)(lost > 0xFFFFu ? 0xFFFFu : lost), hal_eeprom_pending(), a->mode,
                                     SUR_AVOID_STATE_CLEAR, hal_reset_cause());
    send(&a->host, &msg);
}

/* MISSION_CURRENT, the one place its state is worked out (periodic and in replies). */
static void send_mission_current(app_t *a)
{
    mavlink_message_t msg;
    uint16_t n = mstore_count(&a->mission.store);
    uint8_t state = n == 0 ? MISSION_STATE_NO_MISSION
                  : a->mode == SUR_MODE_MISSION ? MISSION_STATE_ACTIVE
                  : a->mode == SUR_MODE_HOLD ? MISSION_STATE_PAUSED
                  : a->mode == SUR_MODE_DONE ? MISSION_STATE_COMPLETE : MISSION_STATE_NOT_STARTED;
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

static uint8_t do_command(app_t *a, const mavlink_command_long_t *c)
{
    switch (c->command) {
    case MAV_CMD_COMPONENT_ARM_DISARM:
        if (c->param1 == 1.0f) {
            a->armed = true;
        } else if (c->param1 == 0.0f) {
            a->armed = false;
            a->mode = SUR_MODE_IDLE;
        } else {
            return MAV_RESULT_DENIED;
        }
        return MAV_RESULT_ACCEPTED;
    case MAV_CMD_MISSION_START:
        if (!start_allowed(a)) {
            return MAV_RESULT_DENIED;
        }
        a->mode = SUR_MODE_MISSION;
        return MAV_RESULT_ACCEPTED;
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
        if (c->param1 == 0.0f && a->mode == SUR_MODE_MISSION) {
            a->mode = SUR_MODE_HOLD;
            return MAV_RESULT_ACCEPTED;
        }
        if (c->param1 == 1.0f && a->mode == SUR_MODE_HOLD) {
            a->mode = SUR_MODE_MISSION;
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

static void handle_host(app_t *a, const mavlink_message_t *msg)
{
    switch (msg->msgid) {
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
    a->param_stream = PARAM_COUNT;
    a->mode = SUR_MODE_IDLE;
}

void app_poll(app_t *a)
{
    uint8_t budget = 8; /* frames per link per wake: keeps one link from starving the other */
    while (budget-- && link_recv(&a->host, &a->msg)) {
        handle_host(a, &a->msg);
    }
    budget = 8;
    while (budget-- && link_recv(&a->camera, &a->msg)) {
        if (a->msg.msgid == MAVLINK_MSG_ID_SUR_OBSTACLE) {
            a->obstacles++;
        }
    }
    uint8_t scratch[16];
    size_t n;
    while ((n = hal_uart_read(HAL_UART_IMU, scratch, sizeof scratch)) > 0) {
        a->imu_bytes = (uint16_t)(a->imu_bytes + n);
    }
    mission_poll(&a->mission, &a->host, hal_millis());
    params_poll(&a->params);
    if (a->param_stream < PARAM_COUNT && link_can_send(&a->host, MAVLINK_MSG_ID_PARAM_VALUE_LEN)) {
        send_param(a, (uint8_t)a->param_stream++);
    }
    if (a->reset_pending && hal_eeprom_pending() == 0) {
        hal_request_reset();
    }
}

void app_tick(app_t *a)
{
    a->ticks++;
    uint32_t phase = a->ticks % APP_TICK_HZ;
    if (phase == 1) {
        send_heartbeat(a);
    } else if (phase == 2) {
        send_status(a);
    } else if (phase == 3) {
        send_mission_current(a);
    }
}
