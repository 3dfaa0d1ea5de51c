"""What the host tools assume about the robot is what the firmware says."""

import re
from pathlib import Path

from sur import limits

FW = Path(__file__).resolve().parent.parent / "firmware" / "atmega2560"


def test_mission_capacity_matches_the_firmware_store():
    m = re.search(r"#define\s+MSTORE_CAPACITY\s+(\d+)u?", (FW / "core" / "mstore.h").read_text())
    assert m is not None
    assert limits.MISSION_CAPACITY == int(m.group(1)) == 128
