/*
 * ring.h - single-producer single-consumer byte rings shared between an ISR and the main
 * loop. Sizes are powers of two up to 256; indices are uint8_t, so reads and writes of an
 * index are atomic on the AVR and no lock is needed: the ISR owns one index, the loop the other.
 */
#ifndef SUR_RING_H
#define SUR_RING_H

#include <stdint.h>
#include "port.h"

typedef struct {
    uint8_t *buf;
    uint8_t mask;            /* size - 1 */
    volatile uint8_t head;   /* written by the producer */
    volatile uint8_t tail;   /* written by the consumer */
} ring_t;

static inline uint8_t ring_used(const ring_t *r) { return (uint8_t)((r->head - r->tail) & r->mask); }
static inline uint8_t ring_free(const ring_t *r) { return (uint8_t)(r->mask - ring_used(r)); }

static inline void ring_put(ring_t *r, uint8_t c)
{
    r->buf[r->head] = c;
    PORT_BARRIER(); /* the byte is in place before the index says so */
    r->head = (uint8_t)((r->head + 1u) & r->mask);
}

static inline uint8_t ring_get(ring_t *r)
{
    uint8_t c = r->buf[r->tail];
    PORT_BARRIER(); /* the byte is read before its place is handed back */
    r->tail = (uint8_t)((r->tail + 1u) & r->mask);
    return c;
}

#endif /* SUR_RING_H */
