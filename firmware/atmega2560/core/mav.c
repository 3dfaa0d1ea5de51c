/* mav.c - the single definitions the generated MAVLink library needs (see mav.h). */
#include "mav.h"
#include "hal.h"

/* The generated helpers (finalize, parse, sign), defined here once (MAVLINK_SEPARATE_HELPERS). */
#include "mavlink_helpers.h"

mavlink_status_t m_mavlink_status[MAVLINK_COMM_NUM_BUFFERS];

#define ENTRY(NAME) { MAVLINK_MSG_ID_##NAME, MAVLINK_MSG_ID_##NAME##_CRC, \
                      MAVLINK_MSG_ID_##NAME##_MIN_LEN, MAVLINK_MSG_ID_##NAME##_LEN, 0, 0, 0 }

/* Messages the firmware receives, in flash. Keep MAVLINK_MAX_PAYLOAD_LEN >= each _LEN. */
static const SUR_FLASH mavlink_msg_entry_t rx_entries[] = {
    ENTRY(HEARTBEAT),
    ENTRY(PARAM_REQUEST_READ),
    ENTRY(PARAM_REQUEST_LIST),
    ENTRY(PARAM_SET),
    ENTRY(MISSION_ITEM),
    ENTRY(MISSION_REQUEST),
    ENTRY(MISSION_SET_CURRENT),
    ENTRY(MISSION_REQUEST_LIST),
    ENTRY(MISSION_COUNT),
    ENTRY(MISSION_CLEAR_ALL),
    ENTRY(MISSION_ACK),
    ENTRY(MISSION_REQUEST_INT),
    ENTRY(MISSION_ITEM_INT),
    ENTRY(COMMAND_LONG),
    ENTRY(SUR_OBSTACLE),
    ENTRY(SETUP_SIGNING),
};

/* Every message packed by the firmware must fit the shrunken payload buffer. */
#define FITS(NAME) typedef char fits_##NAME[(MAVLINK_MSG_ID_##NAME##_LEN <= MAVLINK_MAX_PAYLOAD_LEN) ? 1 : -1]
FITS(HEARTBEAT); FITS(PARAM_VALUE); FITS(PARAM_SET); FITS(MISSION_ITEM); FITS(MISSION_ITEM_INT);
FITS(MISSION_COUNT); FITS(MISSION_ACK); FITS(MISSION_REQUEST_INT); FITS(MISSION_CURRENT);
FITS(MISSION_ITEM_REACHED); FITS(COMMAND_LONG); FITS(COMMAND_ACK); FITS(STATUSTEXT);
FITS(ATTITUDE); FITS(LOCAL_POSITION_NED); FITS(SUR_OBSTACLE); FITS(SUR_STATUS); FITS(SUR_AVOIDANCE);
FITS(SETUP_SIGNING); FITS(SUR_SIGNING);
FITS(SERVO_OUTPUT_RAW); FITS(SCALED_PRESSURE); FITS(ESTIMATOR_STATUS); FITS(SUR_TRACK);
/* AUTOPILOT_VERSION (78 bytes with extensions) is sent with its 60-byte base only. */
typedef char fits_AUTOPILOT_VERSION_MIN[(MAVLINK_MSG_ID_AUTOPILOT_VERSION_MIN_LEN <= MAVLINK_MAX_PAYLOAD_LEN) ? 1 : -1];

const mavlink_msg_entry_t *mavlink_get_msg_entry(uint32_t msgid)
{
    static mavlink_msg_entry_t found; /* copied out of flash for the parser */
    for (uint8_t i = 0; i < sizeof rx_entries / sizeof rx_entries[0]; i++) {
        if (rx_entries[i].msgid == msgid) {
            found = rx_entries[i];
            return &found;
        }
    }
    return NULL;
}
