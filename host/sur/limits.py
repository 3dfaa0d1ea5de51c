"""Limits of the robot that the host tools must respect (checked against the firmware's
headers by tests/test_limits.py)."""

#: Mission items the firmware stores (MSTORE_CAPACITY in firmware/atmega2560/core/mstore.h).
MISSION_CAPACITY = 128
