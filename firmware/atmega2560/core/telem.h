/*
 * telem.h - periodic telemetry, each stream at the rate of its parameter (Hz, 0: off),
 * spread over different 50 Hz ticks: ATTITUDE, LOCAL_POSITION_NED (+ ESTIMATOR_STATUS with
 * the dead-reckoning sigma at a fifth of its rate), SERVO_OUTPUT_RAW, SCALED_PRESSURE on the
 * host link; ATTITUDE and LOCAL_POSITION_NED on the camera link (the camera removes the
 * robot's own motion with them). One stream a tick at most, to bound the step's cycles; a
 * stream whose frame does not fit the TX queue this tick is skipped, not queued.
 */
#ifndef SUR_TELEM_H
#define SUR_TELEM_H

#include <stdint.h>
#include "ctl.h"
#include "link.h"

enum { TEL_ATT = 0, TEL_POS, TEL_EST, TEL_SRV, TEL_PRS, TEL_CAM, TEL_STREAMS };

typedef struct {
    int16_t countdown[TEL_STREAMS]; /* ticks to a stream's next frame; below 0: it waits */
    uint8_t cam_n; /* camera pose frames sent (mod 256): walks their phase */
} telem_t;

void telem_init(telem_t *t);

/* Sends what is due this tick. */
void telem_tick(telem_t *t, const ctl_t *c, const params_t *p, const link_t *host, const link_t *camera, uint32_t now_ms);

#endif /* SUR_TELEM_H */
