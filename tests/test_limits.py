"""What the host tools assume about the robot is what the firmware says."""

import re
from pathlib import Path

from sur import limits

FW = Path(__file__).resolve().parent.parent / "firmware" / "atmega2560"


def test_mission_capacity_matches_the_firmware_store():
    m = re.search(r"#define\s+MSTORE_CAPACITY\s+(\d+)u?", (FW / "core" / "mstore.h").read_text())
    assert m is not None
    assert limits.MISSION_CAPACITY == int(m.group(1)) == 128


def test_work_volume_matches_the_firmware_parameter_defaults():
    text = (FW / "core" / "params.c").read_text()
    fw = {}
    for axis in "XYZ":
        for end in ("MIN", "MAX"):
            name = f"WV_{axis}_{end}"
            m = re.search(r'\[PARAM_' + name + r'\]\s*=\s*\{\s*"' + name + r'"\s*,\s*(-?[0-9.]+)f?\s*,', text)
            assert m is not None, name
            fw[name] = float(m.group(1))
    host = {f"WV_{a.upper()}_{end}": limits.WORK_VOLUME_M[a][i]
            for a in "xyz" for i, end in enumerate(("MIN", "MAX"))}
    assert host == fw
    assert fw == {"WV_X_MIN": 0.0, "WV_X_MAX": 3.0, "WV_Y_MIN": 0.0, "WV_Y_MAX": 2.0,
                  "WV_Z_MIN": 0.0, "WV_Z_MAX": 0.6}


def test_outside_work_volume_names_each_coordinate_and_bound():
    assert limits.outside_work_volume((0.0, 0.0, 0.0)) == []
    assert limits.outside_work_volume((3.0, 2.0, 0.6)) == []  # the bounds are inside
    assert limits.outside_work_volume((5.0, 1.0, -3.0)) == [
        "x = 5 m is beyond WV_X_MAX = 3 m", "z = -3 m is below WV_Z_MIN = 0 m (above the surface)"]
    assert limits.outside_work_volume((-0.01, 2.5, 0.61)) == [
        "x = -0.01 m is below WV_X_MIN = 0 m", "y = 2.5 m is beyond WV_Y_MAX = 2 m",
        "z = 0.61 m is beyond WV_Z_MAX = 0.6 m"]
