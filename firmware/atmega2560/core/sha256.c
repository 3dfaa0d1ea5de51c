/* sha256.c - see sha256.h. FIPS 180-4, one block at a time, the message schedule kept as a
 * ring of 16 words over the block buffer. */
#include "sha256.h"
#include "hal.h"

#include <string.h>

static const SUR_FLASH uint32_t k256[64] = {
    0x428a2f98UL, 0x71374491UL, 0xb5c0fbcfUL, 0xe9b5dba5UL, 0x3956c25bUL, 0x59f111f1UL, 0x923f82a4UL, 0xab1c5ed5UL,
    0xd807aa98UL, 0x12835b01UL, 0x243185beUL, 0x550c7dc3UL, 0x72be5d74UL, 0x80deb1feUL, 0x9bdc06a7UL, 0xc19bf174UL,
    0xe49b69c1UL, 0xefbe4786UL, 0x0fc19dc6UL, 0x240ca1ccUL, 0x2de92c6fUL, 0x4a7484aaUL, 0x5cb0a9dcUL, 0x76f988daUL,
    0x983e5152UL, 0xa831c66dUL, 0xb00327c8UL, 0xbf597fc7UL, 0xc6e00bf3UL, 0xd5a79147UL, 0x06ca6351UL, 0x14292967UL,
    0x27b70a85UL, 0x2e1b2138UL, 0x4d2c6dfcUL, 0x53380d13UL, 0x650a7354UL, 0x766a0abbUL, 0x81c2c92eUL, 0x92722c85UL,
    0xa2bfe8a1UL, 0xa81a664bUL, 0xc24b8b70UL, 0xc76c51a3UL, 0xd192e819UL, 0xd6990624UL, 0xf40e3585UL, 0x106aa070UL,
    0x19a4c116UL, 0x1e376c08UL, 0x2748774cUL, 0x34b0bcb5UL, 0x391c0cb3UL, 0x4ed8aa4aUL, 0x5b9cca4fUL, 0x682e6ff3UL,
    0x748f82eeUL, 0x78a5636fUL, 0x84c87814UL, 0x8cc70208UL, 0x90befffaUL, 0xa4506cebUL, 0xbef9a3f7UL, 0xc67178f2UL,
};

/* Rotations as byte moves (free on an 8-bit core) plus at most 4 one-bit steps: a shift by
 * a constant that is not a multiple of 8 costs avr-gcc a loop of one-bit shifts. */
static inline uint32_t r1(uint32_t x) { return (x >> 1) | (x << 31); }
static inline uint32_t l1(uint32_t x) { return (x << 1) | (x >> 31); }
static inline uint32_t r8(uint32_t x) { return (x >> 8) | (x << 24); }
static inline uint32_t r16(uint32_t x) { return (x >> 16) | (x << 16); }
static inline uint32_t l8(uint32_t x) { return (x << 8) | (x >> 24); }

static uint32_t big_sigma0(uint32_t a) /* ror 2 ^ ror 13 ^ ror 22 */
{
    uint32_t t2 = r1(r1(a));
    uint32_t t13 = l1(l1(l1(r16(a))));
    uint32_t t22 = l1(l1(l8(a)));
    return t2 ^ t13 ^ t22;
}

static uint32_t big_sigma1(uint32_t e) /* ror 6 ^ ror 11 ^ ror 25 */
{
    uint32_t t6 = l1(l1(r8(e)));
    uint32_t t11 = r1(r1(r1(r8(e))));
    uint32_t t25 = r1(l8(e));
    return t6 ^ t11 ^ t25;
}

static uint32_t small_sigma0(uint32_t a) /* ror 7 ^ ror 18 ^ shr 3 */
{
    return l1(r8(a)) ^ r1(r1(r16(a))) ^ (a >> 3);
}

static uint32_t small_sigma1(uint32_t b) /* ror 17 ^ ror 19 ^ shr 10 */
{
    uint32_t t17 = r1(r16(b));
    return t17 ^ r1(r1(t17)) ^ ((b >> 8) >> 2);
}

static void block(mavlink_sha256_ctx *m)
{
    uint32_t w[16];
    for (uint8_t i = 0; i < 16; i++) {
        const uint8_t *b = &m->buf[4u * i];
        w[i] = ((uint32_t)b[0] << 24) | ((uint32_t)b[1] << 16) | ((uint32_t)b[2] << 8) | b[3];
    }
    uint32_t a = m->h[0], b = m->h[1], c = m->h[2], d = m->h[3];
    uint32_t e = m->h[4], f = m->h[5], g = m->h[6], h = m->h[7];
    for (uint8_t i = 0; i < 64; i++) {
        uint32_t x;
        if (i < 16) {
            x = w[i];
        } else {
            x = w[i & 15u] + small_sigma0(w[(i + 1u) & 15u]) + w[(i + 9u) & 15u] + small_sigma1(w[(i + 14u) & 15u]);
            w[i & 15u] = x;
        }
        uint32_t t1 = h + big_sigma1(e) + ((e & f) ^ (~e & g)) + k256[i] + x;
        uint32_t t2 = big_sigma0(a) + ((a & b) ^ (c & (a ^ b)));
        h = g;
        g = f;
        f = e;
        e = d + t1;
        d = c;
        c = b;
        b = a;
        a = t1 + t2;
    }
    m->h[0] += a;
    m->h[1] += b;
    m->h[2] += c;
    m->h[3] += d;
    m->h[4] += e;
    m->h[5] += f;
    m->h[6] += g;
    m->h[7] += h;
}

void mavlink_sha256_init(mavlink_sha256_ctx *m)
{
    static const SUR_FLASH uint32_t h0[8] = {
        0x6a09e667UL, 0xbb67ae85UL, 0x3c6ef372UL, 0xa54ff53aUL, 0x510e527fUL, 0x9b05688cUL, 0x1f83d9abUL, 0x5be0cd19UL,
    };
    for (uint8_t i = 0; i < 8; i++) {
        m->h[i] = h0[i];
    }
    m->total = 0;
}

void mavlink_sha256_update(mavlink_sha256_ctx *m, const void *v, uint32_t len)
{
    const uint8_t *p = v;
    while (len--) {
        m->buf[m->total++ & 63u] = *p++;
        if ((m->total & 63u) == 0) {
            block(m);
        }
    }
}

static void finish(mavlink_sha256_ctx *m)
{
    uint32_t bits = (uint32_t)m->total * 8u;
    uint8_t n = (uint8_t)(m->total & 63u);
    m->buf[n++] = 0x80;
    if (n > 56) {
        memset(&m->buf[n], 0, 64u - n);
        block(m);
        n = 0;
    }
    memset(&m->buf[n], 0, 60u - n);
    m->buf[60] = (uint8_t)(bits >> 24);
    m->buf[61] = (uint8_t)(bits >> 16);
    m->buf[62] = (uint8_t)(bits >> 8);
    m->buf[63] = (uint8_t)bits;
    block(m);
}

void mavlink_sha256_final_48(mavlink_sha256_ctx *m, uint8_t result[6])
{
    finish(m);
    for (uint8_t i = 0; i < 6; i++) {
        result[i] = (uint8_t)(m->h[i >> 2] >> (24u - 8u * (i & 3u)));
    }
}

void sha256_final(mavlink_sha256_ctx *m, uint8_t digest[32])
{
    finish(m);
    for (uint8_t i = 0; i < 32; i++) {
        digest[i] = (uint8_t)(m->h[i >> 2] >> (24u - 8u * (i & 3u)));
    }
}
