/* mission.c - see mission.h. */
#include "mission.h"
#include "hal.h"

#include <math.h>
#include "fmath.h"

/* One received item in either wire form, positions already in 0.1 mm where the wire has ints. */
typedef struct {
    uint16_t seq;
    uint16_t command;
    uint8_t frame, autocontinue, mission_type;
    float p1, p2, p3, p4;
    int32_t x_e4, y_e4;
    bool x_ok, y_ok; /* false when a float position was not finite */
    float z;
} rx_item_t;

static int32_t e4(float v)
{
    return (int32_t)lroundf(v * 1e4f);
}

static void send_ack(const link_t *l, uint8_t sys, uint8_t comp, uint8_t type, uint8_t mission_type)
{
    mavlink_message_t msg;
    mavlink_msg_mission_ack_pack_chan(SUR_SYSID, SUR_COMPID, l->chan, &msg, sys, comp, type, mission_type);
    (void)link_send(l, &msg);
}

static bool send_request(const link_t *l, const mission_t *m)
{
    mavlink_message_t msg;
    if (!link_can_send(l, MAVLINK_MSG_ID_MISSION_REQUEST_INT_LEN)) {
        return false;
    }
    mavlink_msg_mission_request_int_pack_chan(SUR_SYSID, SUR_COMPID, l->chan, &msg, m->peer_sys, m->peer_comp,
                                              m->next, MAV_MISSION_TYPE_MISSION);
    return link_send(l, &msg);
}

/* MAV_MISSION_ACCEPTED and *out filled, or the result that rejects the item. */
static bool global_frame(uint8_t f)
{
    return f == MAV_FRAME_GLOBAL || f == MAV_FRAME_GLOBAL_RELATIVE_ALT || f == MAV_FRAME_GLOBAL_INT
        || f == MAV_FRAME_GLOBAL_RELATIVE_ALT_INT || f == MAV_FRAME_GLOBAL_TERRAIN_ALT
        || f == MAV_FRAME_GLOBAL_TERRAIN_ALT_INT;
}

/* True when v (0.1 mm) lies in the work volume along axis 0 (x), 1 (y) or 2 (z). */
F_NOINLINE static bool in_wv(const params_t *p, uint8_t axis, int32_t v)
{
    param_id_t lo = (param_id_t)(PARAM_WV_X_MIN + 2u * axis);
    return v >= e4(params_get(p, lo)) && v <= e4(params_get(p, (param_id_t)(lo + 1)));
}

/* True when the position (x, y, z in 0.1 mm) lies in the work volume. */
bool mission_in_volume(const params_t *p, int32_t x_e4, int32_t y_e4, int32_t z_e4)
{
    return in_wv(p, 0, x_e4) && in_wv(p, 1, y_e4) && in_wv(p, 2, z_e4);
}

static uint8_t validate(const rx_item_t *r, const params_t *p, mstore_item_t *out)
{
    if (r->seq == 0 && r->command == MAV_CMD_NAV_WAYPOINT && global_frame(r->frame)) {
        *out = (mstore_item_t){.flags = MSTORE_F_HOME | MSTORE_F_AUTOCONTINUE};
        return MAV_MISSION_ACCEPTED; /* the home item of QGC / MAVProxy files */
    }
    if (r->frame != MAV_FRAME_LOCAL_NED) {
        return MAV_MISSION_UNSUPPORTED_FRAME;
    }
    bool turns = r->command == MAV_CMD_NAV_LOITER_TURNS;
    if (r->command != MAV_CMD_NAV_WAYPOINT && !turns) {
        return MAV_MISSION_UNSUPPORTED;
    }
    if (turns ? (!f_isfinite(r->p1) || !(r->p1 > 0.0f) || r->p1 > 100.0f)
              : (!f_isfinite(r->p1) || r->p1 < 0.0f || r->p1 > 655.35f)) {
        return MAV_MISSION_INVALID_PARAM1; /* hold time, s; or turns (0, 100] */
    }
    if (turns ? r->p2 != 0.0f : (!f_isfinite(r->p2) || r->p2 < 0.0f || r->p2 > 65.535f)) {
        return MAV_MISSION_INVALID_PARAM2; /* acceptance radius, m; turns: heading-required 0 */
    }
    if (r->p3 != 0.0f) {
        return MAV_MISSION_INVALID_PARAM3; /* pass radius / loiter radius: only 0 (in place) */
    }
    if (!f_isnan(r->p4) && r->p4 != 0.0f) {
        return MAV_MISSION_INVALID_PARAM4; /* yaw at the waypoint: not supported */
    }
    if (!r->x_ok || !in_wv(p, 0, r->x_e4)) {
        return MAV_MISSION_INVALID_PARAM5_X;
    }
    if (!r->y_ok || !in_wv(p, 1, r->y_e4)) {
        return MAV_MISSION_INVALID_PARAM6_Y;
    }
    if (!f_isfinite(r->z) || f_abs(r->z) > 800.0f) {
        return MAV_MISSION_INVALID_PARAM7;
    }
    int32_t z = e4(r->z);
    if (!in_wv(p, 2, z)) {
        return MAV_MISSION_INVALID_PARAM7;
    }
    out->x_e4 = r->x_e4;
    out->y_e4 = r->y_e4;
    out->z_e4 = z;
    out->hold_cs = (uint16_t)lroundf(r->p1 * 100.0f);
    out->accept_mm = (uint16_t)lroundf(r->p2 * 1000.0f);
    out->flags = (uint8_t)((r->autocontinue ? MSTORE_F_AUTOCONTINUE : 0) | (f_isnan(r->p4) ? MSTORE_F_YAW_NAN : 0)
                           | (turns ? MSTORE_F_TURNS : 0));
    return MAV_MISSION_ACCEPTED;
}

static bool owner(const mission_t *m, const mavlink_message_t *msg)
{
    return msg->sysid == m->peer_sys && msg->compid == m->peer_comp;
}

static void end_transfer(mission_t *m, const link_t *l, uint8_t result)
{
    mstore_abort(&m->store);
    send_ack(l, m->peer_sys, m->peer_comp, result, MAV_MISSION_TYPE_MISSION);
    m->state = MIS_IDLE;
}

static void start_transfer(mission_t *m, const mavlink_message_t *msg, uint16_t count, uint32_t now_ms)
{
    mstore_abort(&m->store);
    m->state = MIS_BEGIN;
    m->count = count;
    m->next = 0;
    m->tries = 0;
    m->peer_sys = msg->sysid;
    m->peer_comp = msg->compid;
    m->t_peer_ms = now_ms;
    m->done_valid = false;
}

/* A transfer is running and msg is from another station: it is told so and nothing changes. */
static bool deny_other(const mission_t *m, const link_t *l, const mavlink_message_t *msg, uint8_t mission_type)
{
    if (m->state == MIS_IDLE || owner(m, msg)) {
        return false;
    }
    send_ack(l, msg->sysid, msg->compid, MAV_MISSION_DENIED, mission_type);
    return true;
}

int mission_first_outside(const mission_t *m, const params_t *p)
{
    uint16_t n = mstore_count(&m->store);
    for (uint16_t i = 0; i < n; i++) {
        mstore_item_t it;
        if (mstore_read(&m->store, i, &it) == HAL_OK && !(it.flags & MSTORE_F_HOME)
            && !mission_in_volume(p, it.x_e4, it.y_e4, it.z_e4)) {
            return i;
        }
    }
    return -1;
}

bool mission_is_home(const mission_t *m, uint16_t seq)
{
    mstore_item_t it;
    return seq == 0 && mstore_read(&m->store, 0, &it) == HAL_OK && (it.flags & MSTORE_F_HOME);
}

static void on_item(mission_t *m, const params_t *p, const link_t *l, const mavlink_message_t *msg, const rx_item_t *r,
                    uint32_t now_ms)
{
    if (r->mission_type != MAV_MISSION_TYPE_MISSION) {
        return;
    }
    if (m->state == MIS_IDLE) {
        /* The peer missed our final ACK and resent its last item: repeat the ACK. */
        if (m->done_valid && msg->sysid == m->done_sys && msg->compid == m->done_comp && r->seq + 1u == m->done_count) {
            send_ack(l, msg->sysid, msg->compid, MAV_MISSION_ACCEPTED, MAV_MISSION_TYPE_MISSION);
        }
        return;
    }
    if (!owner(m, msg) || (m->state != MIS_WAIT && m->state != MIS_REQUEST)) {
        return; /* not our transfer, or a repeat while the commit lands */
    }
    if (r->seq != m->next) {
        /* Out of sequence (mavlink.io: recoverable): drop it and ask for the expected item
         * again at once; it counts as a retry, so a peer stuck on the wrong item ends. */
        if (m->state == MIS_WAIT) {
            m->t_ms = now_ms - MISSION_ITEM_TIMEOUT_MS;
            m->t_peer_ms = now_ms; /* the peer is alive: it resent its last item */
        }
        return;
    }
    mstore_item_t it;
    uint8_t res = validate(r, p, &it);
    if (res != MAV_MISSION_ACCEPTED) {
        end_transfer(m, l, res);
        return;
    }
    if (mstore_append(&m->store, &it) != HAL_OK) {
        m->state = MIS_REQUEST; /* no room after all: ask for the same item again */
        return;
    }
    m->next++;
    m->tries = 0;
    m->t_peer_ms = now_ms;
    m->state = (m->next == m->count) ? MIS_COMMIT : MIS_REQUEST;
}

static void send_item(const mission_t *m, const link_t *l, const mavlink_message_t *req, uint16_t seq, bool as_int)
{
    mstore_item_t it;
    mavlink_message_t msg;
    if (mstore_read(&m->store, seq, &it) != HAL_OK) {
        send_ack(l, req->sysid, req->compid, MAV_MISSION_INVALID_SEQUENCE, MAV_MISSION_TYPE_MISSION);
        return;
    }
    uint8_t frame = (it.flags & MSTORE_F_HOME) ? MAV_FRAME_GLOBAL : MAV_FRAME_LOCAL_NED;
    uint16_t command = (it.flags & MSTORE_F_TURNS) ? MAV_CMD_NAV_LOITER_TURNS : MAV_CMD_NAV_WAYPOINT;
    float p1 = (float)it.hold_cs / 100.0f;
    float p2 = (float)it.accept_mm / 1000.0f;
    float p4 = (it.flags & MSTORE_F_YAW_NAN) ? F_NAN : 0.0f;
    float z = (float)it.z_e4 / 1e4f;
    uint8_t cur = seq == m->current;
    uint8_t ac = (it.flags & MSTORE_F_AUTOCONTINUE) ? 1 : 0;
    if (as_int) {
        mavlink_msg_mission_item_int_pack_chan(SUR_SYSID, SUR_COMPID, l->chan, &msg, req->sysid, req->compid, seq,
                                               frame, command, cur, ac, p1, p2, 0.0f, p4,
                                               it.x_e4, it.y_e4, z, MAV_MISSION_TYPE_MISSION);
    } else {
        mavlink_msg_mission_item_pack_chan(SUR_SYSID, SUR_COMPID, l->chan, &msg, req->sysid, req->compid, seq,
                                           frame, command, cur, ac, p1, p2, 0.0f, p4,
                                           (float)it.x_e4 / 1e4f, (float)it.y_e4 / 1e4f, z, MAV_MISSION_TYPE_MISSION);
    }
    (void)link_send(l, &msg);
}

void mission_init(mission_t *m, uint16_t ee_base)
{
    *m = (mission_t){.retries = MISSION_RETRIES, .timeout_ms = MISSION_TIMEOUT_MS};
    mstore_init(&m->store, ee_base);
}

void mission_handle(mission_t *m, const params_t *p, const link_t *l, const mavlink_message_t *msg, uint32_t now_ms)
{
    mavlink_message_t out;
    switch (msg->msgid) {
    case MAVLINK_MSG_ID_MISSION_COUNT: {
        mavlink_mission_count_t c;
        mavlink_msg_mission_count_decode(msg, &c);
        if (!link_for_us(c.target_system, c.target_component) || deny_other(m, l, msg, c.mission_type)
            || m->state == MIS_LANDING) {
            return; /* while a commit lands (< 0.3 s) the peer's retry finds us ready */
        }
        if (c.mission_type != MAV_MISSION_TYPE_MISSION) {
            send_ack(l, msg->sysid, msg->compid, MAV_MISSION_UNSUPPORTED, c.mission_type);
        } else if (c.count > MSTORE_CAPACITY) {
            mstore_abort(&m->store);
            m->state = MIS_IDLE;
            send_ack(l, msg->sysid, msg->compid, MAV_MISSION_NO_SPACE, c.mission_type);
        } else {
            start_transfer(m, msg, c.count, now_ms);
            mission_poll(m, l, now_ms);
        }
        return;
    }
    case MAVLINK_MSG_ID_MISSION_CLEAR_ALL: {
        mavlink_mission_clear_all_t c;
        mavlink_msg_mission_clear_all_decode(msg, &c);
        if (!link_for_us(c.target_system, c.target_component) || deny_other(m, l, msg, c.mission_type)
            || m->state == MIS_LANDING) {
            return;
        }
        if (c.mission_type != MAV_MISSION_TYPE_MISSION && c.mission_type != MAV_MISSION_TYPE_ALL) {
            send_ack(l, msg->sysid, msg->compid, MAV_MISSION_ACCEPTED, c.mission_type); /* already empty */
            return;
        }
        start_transfer(m, msg, 0, now_ms);
        mission_poll(m, l, now_ms);
        return;
    }
    case MAVLINK_MSG_ID_MISSION_ITEM_INT: {
        mavlink_mission_item_int_t i;
        mavlink_msg_mission_item_int_decode(msg, &i);
        if (!link_for_us(i.target_system, i.target_component)) {
            return;
        }
        rx_item_t r = {.seq = i.seq, .command = i.command, .frame = i.frame, .autocontinue = i.autocontinue,
                       .mission_type = i.mission_type, .p1 = i.param1, .p2 = i.param2, .p3 = i.param3, .p4 = i.param4,
                       .x_e4 = i.x, .y_e4 = i.y, .x_ok = true, .y_ok = true, .z = i.z};
        on_item(m, p, l, msg, &r, now_ms);
        return;
    }
    case MAVLINK_MSG_ID_MISSION_ITEM: {
        mavlink_mission_item_t i;
        mavlink_msg_mission_item_decode(msg, &i);
        if (!link_for_us(i.target_system, i.target_component)) {
            return;
        }
        bool xok = f_isfinite(i.x) && f_abs(i.x) < 800.0f, yok = f_isfinite(i.y) && f_abs(i.y) < 800.0f;
        rx_item_t r = {.seq = i.seq, .command = i.command, .frame = i.frame, .autocontinue = i.autocontinue,
                       .mission_type = i.mission_type, .p1 = i.param1, .p2 = i.param2, .p3 = i.param3, .p4 = i.param4,
                       .x_e4 = xok ? e4(i.x) : 0, .y_e4 = yok ? e4(i.y) : 0, .x_ok = xok, .y_ok = yok, .z = i.z};
        on_item(m, p, l, msg, &r, now_ms);
        return;
    }
    case MAVLINK_MSG_ID_MISSION_REQUEST_LIST: {
        mavlink_mission_request_list_t r;
        mavlink_msg_mission_request_list_decode(msg, &r);
        if (!link_for_us(r.target_system, r.target_component)) {
            return;
        }
        uint16_t n = r.mission_type == MAV_MISSION_TYPE_MISSION ? mstore_count(&m->store) : 0;
        mavlink_msg_mission_count_pack_chan(SUR_SYSID, SUR_COMPID, l->chan, &out, msg->sysid, msg->compid, n,
                                            r.mission_type);
        (void)link_send(l, &out);
        return;
    }
    case MAVLINK_MSG_ID_MISSION_REQUEST_INT:
    case MAVLINK_MSG_ID_MISSION_REQUEST: {
        /* The two messages share their layout up to mission_type (seq, target ids, type). */
        mavlink_mission_request_int_t r;
        mavlink_msg_mission_request_int_decode(msg, &r);
        if (!link_for_us(r.target_system, r.target_component)) {
            return;
        }
        if (r.mission_type != MAV_MISSION_TYPE_MISSION) {
            send_ack(l, msg->sysid, msg->compid, MAV_MISSION_INVALID_SEQUENCE, r.mission_type);
            return;
        }
        send_item(m, l, msg, r.seq, msg->msgid == MAVLINK_MSG_ID_MISSION_REQUEST_INT);
        return;
    }
    case MAVLINK_MSG_ID_MISSION_ACK: {
        /* A peer cancels its upload with MAV_MISSION_OPERATION_CANCELLED (any ACK but
         * ACCEPTED mid-upload ends it): stop requesting, commit nothing. */
        mavlink_mission_ack_t k;
        mavlink_msg_mission_ack_decode(msg, &k);
        if (link_for_us(k.target_system, k.target_component) && k.mission_type == MAV_MISSION_TYPE_MISSION
            && owner(m, msg) && k.type != MAV_MISSION_ACCEPTED
            && m->state != MIS_IDLE && m->state != MIS_LANDING) {
            mstore_abort(&m->store);
            m->state = MIS_IDLE;
        }
        return;
    }
    default:
        return;
    }
}

void mission_poll(mission_t *m, const link_t *l, uint32_t now_ms)
{
    switch (m->state) {
    case MIS_BEGIN:
        if (mstore_begin(&m->store, m->count) == HAL_OK) {
            m->state = m->count ? MIS_REQUEST : MIS_COMMIT;
        }
        break;
    case MIS_REQUEST:
        if (hal_eeprom_write_free() >= MSTORE_ITEM_BYTES && send_request(l, m)) {
            m->tries = 1;
            m->t_ms = now_ms;
            m->t_peer_ms = now_ms; /* the peer's time runs from our request, not the EEPROM's wait */
            m->state = MIS_WAIT;
        }
        break;
    case MIS_WAIT:
        if ((uint32_t)(now_ms - m->t_peer_ms) >= m->timeout_ms) {
            end_transfer(m, l, MAV_MISSION_OPERATION_CANCELLED);
        } else if ((uint32_t)(now_ms - m->t_ms) >= MISSION_ITEM_TIMEOUT_MS) {
            if (m->tries > m->retries) {
                end_transfer(m, l, MAV_MISSION_OPERATION_CANCELLED);
            } else if (send_request(l, m)) {
                m->tries++;
                m->t_ms = now_ms;
            }
        }
        break;
    case MIS_COMMIT:
        if (mstore_commit(&m->store) == HAL_OK) {
            m->state = MIS_LANDING;
        }
        break;
    case MIS_LANDING:
        if (mstore_poll(&m->store)) {
            send_ack(l, m->peer_sys, m->peer_comp, MAV_MISSION_ACCEPTED, MAV_MISSION_TYPE_MISSION);
            m->state = MIS_IDLE;
            m->current = 0;
            m->done_valid = true;
            m->done_sys = m->peer_sys;
            m->done_comp = m->peer_comp;
            m->done_count = m->count;
            m->committed = true;
        }
        break;
    case MIS_IDLE:
    default:
        break;
    }
}
