"""Sensor models: the JY901 IMU byte stream (hil.sensors.jy901) and the MS5837-30BA's numbers
(hil.sensors.ms5837; its bus behaviour is the C slave hil/parts/ms5837_slave.c)."""

from .jy901 import Jy901, packet, parse_packets
from .ms5837 import DepthSensorModel, compensate, crc4, prom_words, raw_for

__all__ = ["Jy901", "packet", "parse_packets", "DepthSensorModel", "compensate", "crc4", "prom_words", "raw_for"]
