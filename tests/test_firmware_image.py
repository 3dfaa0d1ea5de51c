"""The robot image as avrdude would flash it: budgets, sections, the HEX file."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
ELF = REPO / "build" / "avr" / "sur.elf"
HEX = REPO / "build" / "avr" / "sur.hex"
FW_SIZE = [sys.executable, str(REPO / "tools" / "fw_size.py"), str(ELF)]


def test_image_is_within_budget_and_size_check_passes():
    r = subprocess.run(FW_SIZE + ["--flash-max", "65536", "--ram-max", "4096"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "flash" in r.stdout and "static RAM" in r.stdout


def test_size_check_fails_and_names_the_budget_it_breaks():
    r = subprocess.run(FW_SIZE + ["--flash-max", "1024", "--ram-max", "256"], capture_output=True, text=True)
    assert r.returncode == 1
    assert "flash" in r.stderr and "exceeds the budget of 1024 B" in r.stderr
    assert "static RAM" in r.stderr and "exceeds the budget of 256 B" in r.stderr


def test_hex_holds_exactly_the_flash_image_without_the_simavr_section():
    """Intel HEX data records cover .text + .data only (no .mmcu at 0x910000, no .eeprom)."""
    total, top = 0, 0
    base = 0
    for line in HEX.read_text().split():
        assert line.startswith(":")
        n, addr, kind = int(line[1:3], 16), int(line[3:7], 16), int(line[7:9], 16)
        if kind == 0:
            total += n
            top = max(top, base + addr + n)
        elif kind == 4:
            base = int(line[9:13], 16) << 16
        elif kind == 2:
            base = int(line[9:13], 16) << 4
    out = subprocess.run(["avr-size", "-A", str(ELF)], capture_output=True, text=True, check=True).stdout
    sec = {f[0]: int(f[1]) for f in (l.split() for l in out.splitlines()) if len(f) >= 3 and f[1].isdigit()}
    assert total == sec[".text"] + sec[".data"]
    assert top <= 256 * 1024 and top == total  # contiguous from address 0
