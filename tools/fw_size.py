"""Report the flash and static-RAM use of an AVR image and fail when over budget.

    python tools/fw_size.py build/avr/sur.elf --flash-max 65536 --ram-max 4096

Flash = .text + .data (the initialisers live in flash); static RAM = .data + .bss + .noinit.
"""

import argparse
import subprocess
import sys


def sections(elf):
    out = subprocess.run(["avr-size", "-A", elf], check=True, capture_output=True, text=True).stdout
    sizes = {}
    for line in out.splitlines():
        f = line.split()
        if len(f) >= 3 and f[0].startswith(".") and f[1].isdigit():
            sizes[f[0]] = int(f[1])
    return sizes


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("elf")
    ap.add_argument("--flash-max", type=int, required=True)
    ap.add_argument("--ram-max", type=int, required=True)
    a = ap.parse_args(argv)
    s = sections(a.elf)
    flash = s.get(".text", 0) + s.get(".data", 0)
    ram = s.get(".data", 0) + s.get(".bss", 0) + s.get(".noinit", 0)
    print(f"{a.elf}: flash {flash} B of {a.flash_max} ({100.0 * flash / a.flash_max:.1f}%), "
          f"static RAM {ram} B of {a.ram_max} ({100.0 * ram / a.ram_max:.1f}%) "
          f"[.data {s.get('.data', 0)}, .bss {s.get('.bss', 0)}, .noinit {s.get('.noinit', 0)}], "
          f"EEPROM image {s.get('.eeprom', 0)} B")
    bad = []
    if flash > a.flash_max:
        bad.append(f"flash {flash} B exceeds the budget of {a.flash_max} B")
    if ram > a.ram_max:
        bad.append(f"static RAM {ram} B exceeds the budget of {a.ram_max} B")
    for b in bad:
        print(f"fw_size: {b}", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
