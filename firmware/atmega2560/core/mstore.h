/*
 * mstore.h - the mission table in EEPROM: MSTORE_CAPACITY waypoints, committed atomically.
 *
 * Two slots (slot.h); an upload streams items into the slot that does not hold the current
 * mission and commits with the header last, so a reset at any moment leaves the previous
 * mission or the new one, whole. Items are kept at the resolution of the wire: positions in
 * 0.1 mm (MISSION_ITEM_INT's x, y units for local frames; z quantised likewise), hold time in
 * 10 ms, acceptance radius in 1 mm. A value given at that resolution comes back identical.
 */
#ifndef SUR_MSTORE_H
#define SUR_MSTORE_H

#include <stdbool.h>
#include <stdint.h>
#include "slot.h"

#define MSTORE_CAPACITY 128u
#define MSTORE_ITEM_BYTES 14u
#define MSTORE_SLOT_BYTES (SLOT_HDR_BYTES + MSTORE_CAPACITY * MSTORE_ITEM_BYTES)
#define MSTORE_POS_MAX_E4 8388607L /* int24: +-838.8607 m */

enum {
    MSTORE_F_AUTOCONTINUE = 0x01, /* go on to the next item after this one */
    MSTORE_F_YAW_NAN = 0x02,      /* param4 (yaw) was NaN: keep heading; else it was 0 */
    MSTORE_F_HOME = 0x04,         /* item 0 given as a home position in a global frame */
    MSTORE_F_TURNS = 0x08,        /* MAV_CMD_NAV_LOITER_TURNS, radius 0: hold_cs holds turns x 100 */
};

typedef struct {
    int32_t x_e4, y_e4, z_e4; /* W frame position, 0.1 mm, |v| <= MSTORE_POS_MAX_E4 */
    uint16_t hold_cs;         /* param1: hold time at the waypoint, 10 ms */
    uint16_t accept_mm;       /* param2: acceptance radius, mm (0: the WP_RADIUS parameter) */
    uint8_t flags;            /* MSTORE_F_* */
} mstore_item_t;

typedef enum {
    MSTORE_IDLE = 0,
    MSTORE_WRITING,    /* begun: items being appended */
    MSTORE_COMMITTING, /* header queued, EEPROM still programming */
} mstore_state_t;

typedef struct {
    uint16_t base;     /* EEPROM address of slot A; slot B follows it */
    int8_t active;     /* slot holding the current mission, -1 for none */
    uint8_t gen;       /* its generation */
    uint16_t count;    /* its item count */
    mstore_state_t state;
    uint8_t w_slot;    /* slot being written */
    uint16_t w_count;  /* items announced */
    uint16_t w_next;   /* items appended so far */
    uint16_t w_crc;    /* CRC of the appended item bytes */
} mstore_t;

/* Finds the newer valid mission in the two slots at base (reads and checks both). */
void mstore_init(mstore_t *s, uint16_t base);

/* Items of the current mission (0 when there is none). */
uint16_t mstore_count(const mstore_t *s);

/* Reads item seq of the current mission. HAL_OK, or -HAL_EINVAL when seq >= count. */
int mstore_read(const mstore_t *s, uint16_t seq, mstore_item_t *it);

/* Starts writing a mission of count items into the other slot (aborting any write in
 * progress). HAL_OK; -HAL_EINVAL when count > MSTORE_CAPACITY; -HAL_ENOSPC when the EEPROM
 * queue cannot take the invalidation now or a commit is still landing (retry later). The current mission is untouched. */
int mstore_begin(mstore_t *s, uint16_t count);

/* Appends the next item. HAL_OK; -HAL_ENOSPC when the EEPROM queue lacks room for it (retry
 * later, nothing was queued); -HAL_EINVAL when not writing, all items are in, or a position
 * is out of the int24 range. */
int mstore_append(mstore_t *s, const mstore_item_t *it);

/* Queues the header once all items are appended. HAL_OK; -HAL_ENOSPC retry; -HAL_EINVAL
 * when items are missing or not writing. */
int mstore_commit(mstore_t *s);

/* Advances a commit: returns true once, when the header has been programmed; the new
 * mission is then the current one. */
bool mstore_poll(mstore_t *s);

/* Forgets a write in progress; the current mission stays. */
void mstore_abort(mstore_t *s);

/* The 14-byte EEPROM encoding of an item, and back. */
void mstore_encode(const mstore_item_t *it, uint8_t out[MSTORE_ITEM_BYTES]);
void mstore_decode(const uint8_t in[MSTORE_ITEM_BYTES], mstore_item_t *it);

#endif /* SUR_MSTORE_H */
