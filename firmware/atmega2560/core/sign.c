/* sign.c - see sign.h. */
#include "sign.h"
#include "hal.h"
#include "slot.h" /* slot_crc: the CRC-16 of the EEPROM records */

#include <string.h>

#define KEY_MAGIC 0x53u /* 'S' */
/* The 16-byte record at ee_meta: magic, check (2), lease 0 (4 + 1), lease 1 (4 + 1), spare. */
#define M_MAGIC 0u
#define M_CHECK 1u
#define M_LEASE0 3u
#define LEASE_REC 5u
#define INSTALL_BYTES (1u + SIGN_KEY_BYTES + 2u * LEASE_REC + 2u + 1u)
/* Timestamps at or above this leave no room for a lease (a 32-bit count of 2^16 units) above
 * them: refused (a key holder could otherwise wrap the lease). */
#define TS_LIMIT (((uint64_t)(0xFFFFFFFFUL - 4u * SIGN_LEASE_UNITS)) << 16)

static void put32(uint8_t *p, uint32_t v)
{
    for (uint8_t i = 0; i < 4; i++) {
        p[i] = (uint8_t)(v >> (8u * i));
    }
}

static uint32_t get32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

/* The key's check: CRC-16 of the magic and the key, top bit clear (so never 0xFFFF, the
 * erased "no key"). */
static uint16_t key_check(const uint8_t key[SIGN_KEY_BYTES])
{
    uint8_t m = KEY_MAGIC;
    return (uint16_t)(slot_crc(slot_crc(SLOT_CRC_INIT, &m, 1), key, SIGN_KEY_BYTES) & 0x7FFFu);
}

static void lease_encode(uint32_t v, uint8_t out[LEASE_REC])
{
    put32(out, v);
    out[4] = (uint8_t)slot_crc(SLOT_CRC_INIT, out, 4);
}

/* A lease record's value, or 0 when it is not valid (erased or torn). */
static uint32_t lease_decode(const uint8_t in[LEASE_REC])
{
    uint32_t v = get32(in);
    return (v != 0xFFFFFFFFUL && v != 0 && in[4] == (uint8_t)slot_crc(SLOT_CRC_INIT, in, 4)) ? v : 0;
}

static uint64_t ts_of(const uint8_t *p)
{
    uint64_t t = 0;
    for (uint8_t i = 6; i--;) {
        t = (t << 8) | p[i];
    }
    return t;
}

static void activate(sign_t *s, uint64_t ts, uint32_t lease)
{
    s->state = SUR_SIGNING_STATE_ACTIVE;
    s->mav.flags = MAVLINK_SIGNING_FLAG_SIGN_OUTGOING;
    s->mav.link_id = 0;
    s->mav.timestamp = ts;
    s->floor = ts;
    s->clock_ts = ts;
    s->lease = lease;
    s->nstreams = 0;
    m_mavlink_status[s->chan].signing = &s->mav;
}

static void deactivate(sign_t *s)
{
    s->state = SUR_SIGNING_STATE_NONE;
    memset(&s->mav, 0, sizeof s->mav);
    s->nstreams = 0;
    m_mavlink_status[s->chan].signing = NULL;
}

void sign_init(sign_t *s, uint16_t ee_meta, uint16_t ee_key, uint8_t chan, bool jumper)
{
    memset(s, 0, sizeof *s);
    s->ee_meta = ee_meta;
    s->ee_key = ee_key;
    s->chan = chan;
    s->now_ms = hal_millis();
    s->renew_ms = (uint32_t)(s->now_ms - SIGN_RENEW_MIN_MS); /* the first renewal may come at once */
    m_mavlink_status[chan].signing = NULL;
    uint8_t m[SIGN_META_BYTES];
    hal_eeprom_read(ee_meta, m, sizeof m);
    bool erased = m[M_MAGIC] == 0xFFu && m[M_CHECK] == 0xFFu && m[M_CHECK + 1u] == 0xFFu;
    if (jumper) {
        if (!erased) {
            s->w_state = 1; /* sign_poll queues the removal (the queue is empty at boot) */
        }
        s->flags = SUR_SIGNING_FLAGS_JUMPER;
        return;
    }
    if (erased) {
        return;
    }
    s->state = SUR_SIGNING_STATE_LOCKED;
    if (m[M_MAGIC] != KEY_MAGIC) {
        return;
    }
    hal_eeprom_read(ee_key, s->mav.secret_key, SIGN_KEY_BYTES);
    uint32_t l0 = lease_decode(&m[M_LEASE0]), l1 = lease_decode(&m[M_LEASE0 + LEASE_REC]);
    if (key_check(s->mav.secret_key) != (uint16_t)(m[M_CHECK] | (m[M_CHECK + 1u] << 8)) || (l0 | l1) == 0) {
        memset(s->mav.secret_key, 0, SIGN_KEY_BYTES);
        return;
    }
    uint32_t lease = l0 > l1 ? l0 : l1;
    s->lease_slot = l0 > l1 ? 1u : 0u; /* overwrite the older one */
    activate(s, (uint64_t)lease << 16, lease);
}

bool sign_writes(uint32_t msgid)
{
    switch (msgid) {
    case MAVLINK_MSG_ID_MISSION_COUNT:
    case MAVLINK_MSG_ID_MISSION_ITEM:
    case MAVLINK_MSG_ID_MISSION_ITEM_INT:
    case MAVLINK_MSG_ID_MISSION_CLEAR_ALL:
    case MAVLINK_MSG_ID_MISSION_SET_CURRENT:
    case MAVLINK_MSG_ID_MISSION_ACK:
    case MAVLINK_MSG_ID_PARAM_SET:
    case MAVLINK_MSG_ID_COMMAND_LONG:
    case MAVLINK_MSG_ID_SETUP_SIGNING:
        return true;
    default:
        return false;
    }
}

uint8_t sign_verify(sign_t *s, const mavlink_message_t *msg)
{
    if (!(msg->incompat_flags & MAVLINK_IFLAG_SIGNED)) {
        return SIGN_UNSIGNED;
    }
    if (s->state != SUR_SIGNING_STATE_ACTIVE) {
        return SIGN_OTHER;
    }
    const uint8_t *sig = msg->signature;
    uint8_t mine[6];
    mavlink_sha256_ctx ctx;
    mavlink_sha256_init(&ctx);
    mavlink_sha256_update(&ctx, s->mav.secret_key, SIGN_KEY_BYTES);
    mavlink_sha256_update(&ctx, &msg->magic, MAVLINK_NUM_HEADER_BYTES);
    mavlink_sha256_update(&ctx, _MAV_PAYLOAD(msg), msg->len);
    mavlink_sha256_update(&ctx, msg->ck, 2);
    mavlink_sha256_update(&ctx, sig, 7);
    mavlink_sha256_final_48(&ctx, mine);
    uint8_t diff = 0;
    for (uint8_t i = 0; i < 6; i++) {
        diff |= (uint8_t)(mine[i] ^ sig[7u + i]);
    }
    if (diff) {
        return SIGN_BAD;
    }
    uint64_t ts = ts_of(&sig[1]);
    if (ts >= TS_LIMIT) {
        return SIGN_OTHER;
    }
    uint8_t i = 0;
    while (i < s->nstreams
           && !(s->st[i].sysid == msg->sysid && s->st[i].compid == msg->compid && s->st[i].link_id == sig[0])) {
        i++;
    }
    if (i < s->nstreams) {
        if (ts <= s->st[i].ts) {
            return SIGN_REPLAY;
        }
    } else if (ts <= s->floor || ts + SIGN_NEW_STREAM_SLACK < s->mav.timestamp) {
        return SIGN_REPLAY;
    } else if (i == SIGN_STREAMS) {
        return SIGN_OTHER;
    }
    if ((ts >> 16) >= s->lease) {
        uint32_t w = (uint32_t)(ts >> 16);
        if (w > s->want) {
            s->want = w; /* sign_poll renews the lease; the sender's next frame gets through */
        }
        return SIGN_OTHER;
    }
    if (i == s->nstreams) {
        s->nstreams++;
        s->st[i].sysid = msg->sysid;
        s->st[i].compid = msg->compid;
        s->st[i].link_id = sig[0];
    }
    s->st[i].ts = ts;
    if (ts > s->mav.timestamp) {
        s->mav.timestamp = ts;
        s->clock_ts = ts;
    }
    return SIGN_OK;
}

static void count(sign_t *s, uint8_t r)
{
    uint16_t *c = r == SIGN_UNSIGNED ? &s->n_unsigned : r == SIGN_BAD ? &s->n_bad
                : r == SIGN_REPLAY ? &s->n_replay : &s->n_other;
    if (*c < 0xFFFFu) {
        (*c)++;
    }
}

static void on_setup(sign_t *s, const mavlink_message_t *msg)
{
    mavlink_setup_signing_t u;
    mavlink_msg_setup_signing_decode(msg, &u);
    if (u.target_system != SUR_SYSID || u.target_component != SUR_COMPID) {
        return; /* only for exactly this vehicle, never broadcast */
    }
    if (s->state != SUR_SIGNING_STATE_NONE) {
        uint8_t r = sign_verify(s, msg);
        if (r != SIGN_OK) {
            count(s, r);
            return;
        }
        s->accepted++;
    }
    if (s->w_state != 0) {
        return; /* one install at a time: the sender tries again */
    }
    bool zero = true;
    for (uint8_t i = 0; i < SIGN_KEY_BYTES; i++) {
        zero = zero && u.secret_key[i] == 0;
    }
    if (zero && s->state == SUR_SIGNING_STATE_NONE) {
        return; /* nothing to remove */
    }
    if (u.initial_timestamp >= TS_LIMIT) {
        return; /* no room for a lease above it in the 48-bit timestamp */
    }
    memcpy(s->w_key, u.secret_key, SIGN_KEY_BYTES);
    s->w_ts = u.initial_timestamp;
    s->w_state = 1;
}

bool sign_check(sign_t *s, const mavlink_message_t *msg)
{
    if (msg->msgid == MAVLINK_MSG_ID_SETUP_SIGNING) {
        on_setup(s, msg);
        return false;
    }
    if (s->state == SUR_SIGNING_STATE_NONE) {
        return true;
    }
    bool writes = sign_writes(msg->msgid);
    if (!writes && !(msg->incompat_flags & MAVLINK_IFLAG_SIGNED)) {
        return true;
    }
    uint8_t r = sign_verify(s, msg);
    if (!writes) {
        return true;
    }
    if (r != SIGN_OK) {
        count(s, r);
        return false;
    }
    s->accepted++;
    return true;
}

static bool all_zero(const uint8_t *p, uint8_t n)
{
    uint8_t acc = 0;
    while (n--) {
        acc |= *p++;
    }
    return acc == 0;
}

/* Queues an install (or a removal) whole, or nothing while the queue lacks room. */
static void write_key(sign_t *s)
{
    if (all_zero(s->w_key, SIGN_KEY_BYTES)) {
        static const uint8_t erased[3] = {0xFF, 0xFF, 0xFF};
        if (hal_eeprom_write_free() >= 3u) {
            (void)hal_eeprom_write((uint16_t)(s->ee_meta + M_CHECK), erased, 2);
            (void)hal_eeprom_write(s->ee_meta, erased, 1); /* the magic last */
            s->w_state = 2;
        }
        return;
    }
    if (hal_eeprom_write_free() < INSTALL_BYTES) {
        return;
    }
    static const uint8_t zero = 0;
    uint8_t m[2u + 2u * LEASE_REC];
    uint16_t c = key_check(s->w_key);
    uint32_t lease = (uint32_t)(s->w_ts >> 16) + SIGN_LEASE_UNITS;
    m[0] = (uint8_t)c;
    m[1] = (uint8_t)(c >> 8);
    lease_encode(lease, &m[2]);
    lease_encode(lease, &m[2u + LEASE_REC]);
    uint8_t magic = KEY_MAGIC;
    (void)hal_eeprom_write(s->ee_meta, &zero, 1); /* invalid (LOCKED) until the magic lands */
    (void)hal_eeprom_write(s->ee_key, s->w_key, SIGN_KEY_BYTES);
    (void)hal_eeprom_write((uint16_t)(s->ee_meta + M_CHECK), m, sizeof m);
    (void)hal_eeprom_write(s->ee_meta, &magic, 1);
    s->w_state = 2;
}

static void land_key(sign_t *s)
{
    s->w_state = 0;
    s->flags &= (uint8_t)~SUR_SIGNING_FLAGS_WRITING;
    if (all_zero(s->w_key, SIGN_KEY_BYTES)) {
        deactivate(s);
        return;
    }
    memcpy(s->mav.secret_key, s->w_key, SIGN_KEY_BYTES);
    memset(s->w_key, 0, SIGN_KEY_BYTES);
    s->lease_slot = 0;
    s->want = 0;
    s->lease_q = 0;
    activate(s, s->w_ts, (uint32_t)(s->w_ts >> 16) + SIGN_LEASE_UNITS);
}

static void renew(sign_t *s, uint32_t now_ms)
{
    if (s->lease_q != 0) {
        if (hal_eeprom_pending() == 0) {
            s->lease = s->lease_q; /* programmed */
            s->lease_q = 0;
        }
        return;
    }
    uint32_t ours = (uint32_t)(s->mav.timestamp >> 16);
    uint32_t base = s->want > ours ? s->want : ours;
    if (base + SIGN_LEASE_UNITS / 2u < s->lease || (uint32_t)(now_ms - s->renew_ms) < SIGN_RENEW_MIN_MS
        || hal_eeprom_write_free() < LEASE_REC) {
        return;
    }
    uint8_t r[LEASE_REC];
    uint32_t v = base + SIGN_LEASE_UNITS;
    lease_encode(v, r);
    (void)hal_eeprom_write((uint16_t)(s->ee_meta + M_LEASE0 + s->lease_slot * LEASE_REC), r, LEASE_REC);
    s->lease_slot ^= 1u;
    s->lease_q = v;
    s->want = 0;
    s->renew_ms = now_ms;
}

void sign_poll(sign_t *s, const link_t *host, uint32_t now_ms)
{
    uint32_t dt_ms = now_ms - s->now_ms;
    s->now_ms = now_ms;
    if (s->state == SUR_SIGNING_STATE_ACTIVE) {
        /* Our timestamp runs with our clock from the last one we took (10 us units); the
         * clock's part is added up per poll (no 64-bit multiply, no overflow). */
        s->clock_ts += (uint64_t)(dt_ms < 40000000UL ? dt_ms * 100UL : 4000000000UL);
        if (s->clock_ts > s->mav.timestamp && s->clock_ts < TS_LIMIT) {
            s->mav.timestamp = s->clock_ts;
        }
    }
    if (s->w_state == 1) {
        s->flags |= SUR_SIGNING_FLAGS_WRITING;
        write_key(s);
    } else if (s->w_state == 2 && hal_eeprom_pending() == 0) {
        land_key(s);
    } else if (s->w_state == 0 && s->state == SUR_SIGNING_STATE_ACTIVE) {
        renew(s, now_ms);
    }
    if ((uint32_t)(now_ms - s->status_ms) >= SIGN_STATUS_MS && link_can_send(host, MAVLINK_MSG_ID_SUR_SIGNING_LEN)) {
        s->status_ms = now_ms;
        mavlink_message_t msg;
        mavlink_msg_sur_signing_pack_chan(SUR_SYSID, SUR_COMPID, host->chan, &msg, s->mav.timestamp, s->accepted,
                                          s->n_unsigned, s->n_bad, s->n_replay, s->n_other, s->state, s->flags,
                                          s->nstreams);
        (void)link_send(host, &msg);
    }
}

bool sign_busy(const sign_t *s)
{
    return s->w_state != 0 || s->lease_q != 0;
}
