/*
 * mission.h - the MAVLink mission protocol, vehicle side (https://mavlink.io/en/services/mission.html).
 *
 * Upload: MISSION_COUNT -> MISSION_REQUEST_INT per item -> MISSION_ACK once the mission is
 * committed in EEPROM. Items arrive as MISSION_ITEM_INT or the deprecated MISSION_ITEM. The
 * next item is requested only when the EEPROM queue has room for it, so the upload runs at
 * the EEPROM's pace. Timeouts as the spec recommends: an unanswered request is resent after
 * MISSION_ITEM_TIMEOUT_MS, at most MISSION_RETRIES times; the transfer is cancelled
 * (OPERATION_CANCELLED) when the owner has sent nothing useful for MISSION_TIMEOUT_MS. An
 * item with an unexpected sequence number is dropped and the expected one requested again
 * (it counts as a retry). A bad item ends the upload with its MAV_MISSION_RESULT and nothing
 * is committed.
 * One transfer at a time, owned by the (sysid, compid) that started it: another station's
 * MISSION_COUNT or MISSION_CLEAR_ALL gets MISSION_ACK(DENIED) and its items are ignored.
 * Item 0 may be a home position in a global frame, as QGroundControl and MAVProxy write
 * it: a MAV_CMD_NAV_WAYPOINT in MAV_FRAME_GLOBAL* as item 0 is stored as the home item (its
 * coordinates are not kept or checked: the robot's home is the origin of W) and not swum;
 * a download returns it as MAV_FRAME_GLOBAL 0, 0, 0.
 * Download: MISSION_REQUEST_LIST -> MISSION_COUNT; MISSION_REQUEST_INT (or MISSION_REQUEST)
 * -> MISSION_ITEM_INT (or MISSION_ITEM), served at any time from the committed mission.
 * Clear: MISSION_CLEAR_ALL -> commit of an empty mission -> MISSION_ACK.
 * A MISSION_ACK other than ACCEPTED from the peer mid-upload cancels it (nothing committed).
 * Only MAV_MISSION_TYPE_MISSION is stored; fence and rally lists are empty and not writable.
 */
#ifndef SUR_MISSION_H
#define SUR_MISSION_H

#include <stdbool.h>
#include <stdint.h>
#include "link.h"
#include "mstore.h"
#include "params.h"

#define MISSION_ITEM_TIMEOUT_MS 250u /* mavlink.io: item timeout */
/* The defaults of the parameters MIS_RETRIES and MIS_TIMEOUT (mavlink.io's recommendation);
 * a lossy link (a long cable, a radio) wants more: e.g. 15 retries and 4.5 s. */
#define MISSION_TIMEOUT_MS 1500u     /* mavlink.io: the default timeout, for the transfer */
#define MISSION_RETRIES 5u

typedef enum {
    MIS_IDLE = 0,
    MIS_BEGIN,    /* transfer accepted, waiting for EEPROM room to invalidate the slot */
    MIS_REQUEST,  /* waiting for EEPROM room to request item `next` */
    MIS_WAIT,     /* item `next` requested */
    MIS_COMMIT,   /* all items in; waiting for room to queue the header */
    MIS_LANDING,  /* header queued; waiting for the EEPROM to program it */
} mission_state_t;

typedef struct {
    mstore_t store;
    mission_state_t state;
    uint16_t count;     /* items announced by the peer (0: a clear) */
    uint16_t next;      /* next item to request */
    uint8_t peer_sys, peer_comp;
    uint8_t tries;      /* requests sent for item `next` */
    uint32_t t_ms;      /* when the last request went out */
    uint32_t t_peer_ms; /* when the owner last moved the transfer on (count or a good item) */
    uint16_t current;   /* current mission item (MISSION_CURRENT / MISSION_SET_CURRENT) */
    /* The last finished upload, to repeat its ACK when the peer missed it. */
    uint16_t done_count;
    uint8_t done_sys, done_comp;
    bool done_valid;
    bool committed;     /* set when an upload or clear committed; the app clears it */
    uint8_t retries;    /* requests again for an item at most (MIS_RETRIES) */
    uint16_t timeout_ms; /* the transfer's timeout (MIS_TIMEOUT) */
} mission_t;

void mission_init(mission_t *m, uint16_t ee_base);

/* True when the position (x, y, z in 0.1 mm) lies in the work volume of the parameters. */
bool mission_in_volume(const params_t *p, int32_t x_e4, int32_t y_e4, int32_t z_e4);

/* The first item of the stored mission (home excluded) outside the work volume, or -1. The
 * volume can be narrowed after an upload; a mission start checks it again. */
int mission_first_outside(const mission_t *m, const params_t *p);

/* True when item seq of the stored mission is the home item (not swum). */
bool mission_is_home(const mission_t *m, uint16_t seq);

/* Handles one message from the host link; ignores what is not for the mission protocol
 * (MISSION_SET_CURRENT is the app's: it knows the mission state). */
void mission_handle(mission_t *m, const params_t *p, const link_t *l, const mavlink_message_t *msg, uint32_t now_ms);

/* Advances transfers: requests, resends, timeouts, commit. Call on every wake. */
void mission_poll(mission_t *m, const link_t *l, uint32_t now_ms);

/* True while an upload or clear is in progress. */
static inline bool mission_busy(const mission_t *m) { return m->state != MIS_IDLE; }

#endif /* SUR_MISSION_H */
