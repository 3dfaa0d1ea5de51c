/*
 * app.h - the autopilot: every core module wired together. The port owns one app_t, calls
 * app_init once after reset, app_poll on every wake-up (bytes may have arrived) and
 * app_tick at APP_TICK_HZ from its timer. app is the dispatcher: messages to the mission
 * protocol, the parameters and the commands. The tick runs the control step (ctl.h) and
 * its mission logic (the next item, the end, the failsafes); the messages that follow from
 * it (MISSION_ITEM_REACHED, MISSION_CURRENT, STATUSTEXT), the once-a-second HEARTBEAT,
 * SUR_STATUS and MISSION_CURRENT and the telemetry streams (telem.h) go out from the
 * app_poll right after it, so that the step itself stays short.
 */
#ifndef SUR_APP_H
#define SUR_APP_H

#include <stdbool.h>
#include <stdint.h>
#include "ctl.h"
#include "link.h"
#include "mission.h"
#include "obst.h"
#include "params.h"
#include "sign.h"
#include "telem.h"

#define APP_TICK_HZ 50u

/* The once-a-second messages, each on its own tick of the second (app_tick marks it due,
 * the app_poll right after sends it). */
#define APP_BEAT_HEARTBEAT 1u
#define APP_BEAT_STATUS 2u
#define APP_BEAT_MISSION_CURRENT 4u

/* EEPROM map: parameters (two slots), the signing record, the mission (two slots, at 464 as
 * before signing), the signing key (the last 32 bytes). */
#define APP_EE_PARAMS 0u
#define APP_EE_SIGN_META (APP_EE_PARAMS + 2u * PARAMS_SLOT_BYTES)
#define APP_EE_MISSION (APP_EE_SIGN_META + SIGN_META_BYTES)
#define APP_EE_SIGN_KEY (APP_EE_MISSION + 2u * MSTORE_SLOT_BYTES)
#define APP_EE_END (APP_EE_SIGN_KEY + SIGN_KEY_BYTES)

typedef struct {
    link_t host;            /* USART0 */
    link_t camera;          /* USART1 */
    mavlink_message_t msg;  /* the frame being handled (one at a time, any link) */
    params_t params;
    mission_t mission;
    uint32_t ticks;         /* app_tick calls since init */
    uint8_t tick_phase;     /* ticks % APP_TICK_HZ, kept (a 32-bit modulo costs ~600 cycles) */
    uint8_t beat_due;       /* APP_BEAT_*: the tick's periodic message that app_poll sends */
    uint16_t param_stream;  /* next index of a PARAM_REQUEST_LIST stream; PARAM_COUNT: none */
    uint8_t param_peer_sys, param_peer_comp;
    bool armed;
    bool reset_pending;     /* reboot once the COMMAND_ACK is out */
    bool gcs_seen;          /* a ground station's HEARTBEAT came since boot */
    bool host_lost;         /* ... and none for FS_HOST_MS: the host link failsafe acted */
    uint32_t gcs_hb_ms;     /* when the last one came */
    obst_table_t obst;      /* the camera's obstacles in W */
    bool camera_lost;       /* the camera went silent (reported once) */
    uint8_t track_next;     /* the table entry SUR_TRACK sends next */
    ctl_t ctl;              /* sensors, navigation, guidance, control, mixer; the mode */
    telem_t telem;
    uint8_t tick_events;    /* CTL_EV_* of ticks whose messages app_poll has not sent yet */
    uint8_t telem_due;      /* ticks whose telemetry app_poll has not sent yet */
    sign_t sign;            /* MAVLink 2 signing of the host link */
} app_t;

void app_init(app_t *a);
void app_poll(app_t *a);
void app_tick(app_t *a);

/* True when app_poll has work even without new input (a transfer or an EEPROM write in
 * progress, a parameter list being streamed, a sensor transaction): the port then polls
 * on every wake instead of only for host bytes and ticks. */
bool app_busy(const app_t *a);

#endif /* SUR_APP_H */
