"""TE MS5837-30BA, the numbers side: PROM, CRC-4, the datasheet's compensation and its inverse.

The bus side (address 0x76, commands, conversion times) is the C slave hil/parts/ms5837_slave.c;
this module makes the raw values it returns: :func:`raw_for` gives the integer D1, D2 that the
datasheet's first- and second-order compensation (with floor divisions, SENSORS.md) turns into
the true pressure and temperature, to the part's resolution (P in 0.1 mbar = 10 Pa, about 1 mm
of water; TEMP in 0.01 degC).
"""

from __future__ import annotations

import functools

import numpy as np

__all__ = ["C_DATASHEET", "VERSION_30BA26", "prom_words", "crc4", "compensate", "raw_for",
           "DepthSensorModel", "pressure_pa"]

#: the datasheet's calibration example C1..C6
C_DATASHEET = (34982, 36352, 20328, 22354, 26646, 26146)
#: PROM word 0 bits 11..5 of the 30BA (Blue Robotics' MS5837_30BA26 = 0x1A)
VERSION_30BA26 = 0x1A
G = 9.80665


def crc4(words) -> int:
    """The MS5837's CRC-4 over 8 PROM words (word 0's CRC bits and word 7 taken as 0)."""
    n = [int(w) & 0xFFFF for w in words] + [0] * (8 - len(words))
    n[0] &= 0x0FFF
    n[7] = 0
    rem = 0
    for cnt in range(16):
        rem ^= (n[cnt >> 1] & 0xFF) if cnt % 2 else (n[cnt >> 1] >> 8)
        for _ in range(8):
            rem = ((rem << 1) ^ 0x3000) if rem & 0x8000 else (rem << 1)
            rem &= 0xFFFF
    return (rem >> 12) & 0xF


def prom_words(c=C_DATASHEET, version: int = VERSION_30BA26, factory: int = 0) -> list[int]:
    """The 8 PROM words (0xA0..0xAE): word 0 = CRC << 12 | version << 5 | factory bits,
    words 1..6 = C1..C6, word 7 = 0."""
    w = [((version & 0x7F) << 5) | (factory & 0x1F)] + [int(v) for v in c] + [0]
    w[0] |= crc4(w) << 12
    return w


def _temp_off_sens(d2: int, c, second_order: bool = True) -> tuple[int, int, int]:
    """TEMP, OFF and SENS of the datasheet's compensation: they depend on D2 only."""
    c1, c2, c3, c4, c5, c6 = (int(v) for v in c)
    dt = d2 - c5 * 2 ** 8
    temp = 2000 + (dt * c6) // 2 ** 23
    off = c2 * 2 ** 16 + (c4 * dt) // 2 ** 7
    sens = c1 * 2 ** 15 + (c3 * dt) // 2 ** 8
    if second_order:
        if temp < 2000:
            ti = (3 * dt * dt) // 2 ** 33
            offi = (3 * (temp - 2000) ** 2) // 2
            sensi = (5 * (temp - 2000) ** 2) // 8
            if temp < -1500:
                offi += 7 * (temp + 1500) ** 2
                sensi += 4 * (temp + 1500) ** 2
        else:
            ti = (2 * dt * dt) // 2 ** 37
            offi = ((temp - 2000) ** 2) // 16
            sensi = 0
        off -= offi
        sens -= sensi
        temp -= ti
    return temp, off, sens


def compensate(d1: int, d2: int, c=C_DATASHEET, second_order: bool = True) -> tuple[int, int]:
    """(TEMP in 0.01 degC, P in 0.1 mbar) from the raw values, datasheet formulas with floor
    divisions (Python's // and >>; C's truncating / gives TEMP 1982 for the example)."""
    temp, off, sens = _temp_off_sens(d2, c, second_order)
    p = ((d1 * sens) // 2 ** 21 - off) // 2 ** 13
    return temp, p


def _lowest(f, target, lo=0, hi=(1 << 24) - 1) -> int:
    """Smallest integer x in [lo, hi] with f(x) >= target (f non-decreasing), or hi."""
    while lo < hi:
        mid = (lo + hi) // 2
        if f(mid) >= target:
            hi = mid
        else:
            lo = mid + 1
    return lo


def raw_for(pressure_pa: float, temp_c: float, c=C_DATASHEET) -> tuple[int, int]:
    """Integer (D1, D2) that compensate() turns into round(P / 10 Pa) and round(T * 100)
    (within one LSB where the 24-bit ADC cannot hit the value exactly).

    The same numbers as :func:`_raw_for_bisect` (two bisections over compensate()), found
    faster: D2 depends on the temperature only (kept per temperature), and with D2 fixed
    P = ((D1 SENS) // 2^21 - OFF) // 2^13 is inverted exactly in integers:
    P >= target  <=>  D1 SENS >= (target 2^13 + OFF) 2^21."""
    t_target = int(round(temp_c * 100))
    p_target = int(round(pressure_pa / 10.0))
    c = tuple(int(v) for v in c)
    d2, off, sens = _d2_for(t_target, c)
    hi = (1 << 24) - 1
    if sens <= 0:                       # not a real part's calibration: the general search
        return _lowest(lambda d: compensate(d, d2, c)[1], p_target), d2
    need = (p_target * 2 ** 13 + off) * 2 ** 21
    d1 = max(-((-need) // sens), 0)     # ceil(need / sens)
    return min(d1, hi), d2


@functools.lru_cache(maxsize=64)
def _d2_for(t_target: int, c: tuple) -> tuple[int, int, int]:
    d2 = _lowest(lambda d: compensate(0, d, c)[0], t_target)
    _, off, sens = _temp_off_sens(d2, c)
    return d2, off, sens


def _raw_for_bisect(pressure_pa: float, temp_c: float, c=C_DATASHEET) -> tuple[int, int]:
    """raw_for by two bisections over compensate() (the reference the tests hold it to)."""
    t_target = int(round(temp_c * 100))
    p_target = int(round(pressure_pa / 10.0))
    d2 = _lowest(lambda d: compensate(0, d, c)[0], t_target)
    d1 = _lowest(lambda d: compensate(d, d2, c)[1], p_target)
    return d1, d2


def pressure_pa(depth_m: float, surface_pa: float = 101325.0, rho: float = 997.0) -> float:
    """Absolute pressure at a depth (sensor ports below the surface; above it: the air)."""
    return surface_pa + rho * G * max(depth_m, 0.0)


class DepthSensorModel:
    """True depth of the sensor -> raw D1, D2 with the scenario's noise (sigma_m of water)."""

    def __init__(self, sigma_m: float, seed: int, temp_c: float = 20.0, surface_pa: float = 101325.0,
                 rho: float = 997.0, c=C_DATASHEET):
        self.sigma_m, self.temp_c, self.surface_pa, self.rho, self.c = sigma_m, temp_c, surface_pa, rho, c
        self.rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x5837]))
        self.prom = prom_words(c)

    def raw(self, depth_m: float) -> tuple[int, int]:
        noise = self.sigma_m * float(self.rng.standard_normal()) if self.sigma_m > 0 else 0.0
        return raw_for(pressure_pa(depth_m, self.surface_pa, self.rho) + self.rho * G * noise, self.temp_c, self.c)
