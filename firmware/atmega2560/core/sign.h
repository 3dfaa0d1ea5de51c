/*
 * sign.h - MAVLink 2 message signing on the host link (mavlink.io, "Message Signing").
 *
 * A frame is signed with the first 48 bits of SHA-256(secret key + header + payload + CRC +
 * link id + timestamp); the timestamp (10 us units since 2015-01-01) must grow on every
 * (sysid, compid, link id) stream. While a key is set, the host messages that change state
 * (sign_writes) are obeyed only when signed with it, fresh; the others (HEARTBEAT, the
 * parameter and mission reads) and the telemetry flow as before. The robot signs everything
 * it sends on the host link (the generated library does it in mavlink_finalize_message_*,
 * with the key and timestamp in sign_t.mav), so a ground station holding the key, which
 * refuses unsigned frames (pymavlink, MAVProxy), hears it.
 *
 * SETUP_SIGNING (targeted at exactly this vehicle) installs a key and the initial
 * timestamp; without a key it is taken unsigned (first install), with one it must be signed
 * with the current key; an all-zero key removes the key. The key is used once it is
 * programmed (the EEPROM queue has drained), so a signed answer proves it is stored.
 *
 * Our timestamp runs with our clock (100 units a millisecond) from the last one we took, and
 * jumps to any newer one verified; so a ground station that starts from its wall clock meets
 * a robot that has been powered since its last session within the spec's one minute (a new
 * stream that far behind is refused by pymavlink and MAVProxy). After a power-off it starts
 * from the stored lease, behind the wall clock: the first signed frame of the ground station
 * then moves it up (sur sends a signed PARAM_REQUEST_READ for that while it waits).
 *
 * Persistence (EEPROM, two regions, see app.h and docs/firmware.md): the 32-byte key, and a
 * 16-byte record with its magic, its check and two lease records. A lease L promises that no
 * timestamp at or above L << 16 has been accepted or sent; a verified timestamp or our own
 * that comes within SIGN_LEASE_UNITS / 2 of it queues a new lease SIGN_LEASE_UNITS ahead
 * (335 s) into the older record, and timestamps at or above the programmed lease wait for it
 * (refused, counted as other). At boot the larger valid lease is the floor: a new stream's
 * first timestamp must be above it, so nothing heard before the reboot can be replayed.
 *
 * Key record states: erased (magic and check 0xFF) is "no key"; magic + a check that holds
 * is the key; anything else (an install or removal cut short) is LOCKED: nothing that
 * changes state is obeyed until the key-clear jumper removes the record at boot.
 */
#ifndef SUR_SIGN_H
#define SUR_SIGN_H

#include <stdbool.h>
#include <stdint.h>
#include "link.h"

#define SIGN_KEY_BYTES 32u
#define SIGN_META_BYTES 16u
#define SIGN_STREAMS 6u
#define SIGN_LEASE_UNITS 512u         /* units of 2^16 x 10 us (0.655 s): a lease runs 335 s ahead */
#define SIGN_NEW_STREAM_SLACK 6000000ULL /* 60 s: a new stream may start this far behind us (spec) */
#define SIGN_RENEW_MIN_MS 1000u        /* at most one lease write a second */
#define SIGN_STATUS_MS 1000u           /* SUR_SIGNING period */

/* What sign_verify found. */
enum {
    SIGN_OK = 0,
    SIGN_UNSIGNED = 1, /* no signature */
    SIGN_BAD = 2,      /* the signature does not match our key */
    SIGN_REPLAY = 3,   /* timestamp not newer than its stream's, not above the floor, or too old */
    SIGN_OTHER = 4,    /* no key, no free stream, or beyond the programmed lease */
};

typedef struct {
    uint64_t ts;
    uint8_t link_id, sysid, compid;
} sign_stream_t;

typedef struct {
    mavlink_signing_t mav;   /* key, link id 0 and our timestamp: the library signs with it */
    uint16_t ee_meta, ee_key;
    uint8_t chan;            /* the host link's MAVLink channel */
    uint8_t state;           /* SUR_SIGNING_STATE_* */
    uint8_t flags;           /* SUR_SIGNING_FLAGS_* */
    uint64_t floor;          /* a new stream's first timestamp must be above this */
    uint32_t lease;          /* programmed lease */
    uint32_t lease_q;        /* a lease queued, in force once the EEPROM queue drains (0: none) */
    uint32_t want;           /* a verified timestamp >> 16 that the lease must pass (0: none) */
    uint32_t renew_ms;
    uint8_t lease_slot;      /* the lease record the next renewal overwrites */
    uint8_t w_state;         /* install / removal: 0 none, 1 waiting for queue room, 2 landing */
    uint8_t w_key[SIGN_KEY_BYTES]; /* the key being installed (all zero: removal) */
    uint64_t w_ts;
    uint8_t nstreams;
    sign_stream_t st[SIGN_STREAMS];
    uint32_t accepted;
    uint16_t n_unsigned, n_bad, n_replay, n_other;
    uint32_t status_ms;
    uint32_t now_ms;         /* hal_millis at the last sign_poll */
    uint64_t clock_ts;       /* the newest timestamp taken, run on by our clock (100 units a ms) */
} sign_t;

/* Loads the key records at ee_meta (SIGN_META_BYTES) and ee_key (SIGN_KEY_BYTES); with
 * jumper true (the key-clear jumper fitted at boot) queues their removal instead. Call after
 * link_init of the host link (chan): signing of outgoing frames is set up on its status. */
void sign_init(sign_t *s, uint16_t ee_meta, uint16_t ee_key, uint8_t chan, bool jumper);

/* True for the messages that change state (mission writes, clears, the current item,
 * PARAM_SET, COMMAND_LONG, SETUP_SIGNING, and MISSION_ACK, which ends an upload). */
bool sign_writes(uint32_t msgid);

/* Checks msg's signature and timestamp; on SIGN_OK records the stream's timestamp and moves
 * ours up to it. Only a good signature changes any state. */
uint8_t sign_verify(sign_t *s, const mavlink_message_t *msg);

/* The gate in front of the host dispatcher: true when msg may be handled. Refused messages
 * (false) are counted; SETUP_SIGNING is consumed here (false). A signed read-only message is
 * verified too (it brings the ground station's timestamp, and renews the lease after a long
 * power-off), and passes either way, as do unsigned read-only messages. */
bool sign_check(sign_t *s, const mavlink_message_t *msg);

/* Lands installs, removals and lease renewals; sends SUR_SIGNING every SIGN_STATUS_MS. */
void sign_poll(sign_t *s, const link_t *host, uint32_t now_ms);

/* Host frames app_poll may take per wake: unsigned, up to max; with a key 2, because each
 * verified frame costs two SHA-256 blocks (~110 000 cycles on the AVR) and so does each
 * signed answer, and a wake must stay well inside the 64 ms watchdog. */
#define SIGN_FRAMES_PER_POLL 2u
static inline uint8_t sign_frames_per_poll(const sign_t *s, uint8_t max)
{
    return s->state == SUR_SIGNING_STATE_ACTIVE && max > SIGN_FRAMES_PER_POLL ? SIGN_FRAMES_PER_POLL : max;
}

/* True while sign_poll has EEPROM work to do. */
bool sign_busy(const sign_t *s);

#endif /* SUR_SIGN_H */
