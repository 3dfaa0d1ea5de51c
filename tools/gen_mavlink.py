"""Generate the C headers and the Python module of the SUR dialect with pymavlink's mavgen.

    python tools/gen_mavlink.py --xml firmware/protocol/sur.xml --out build/gen

writes build/gen/c/<dialect>/*.h (MAVLink 2 C library, header-only) and
build/gen/python/sur_mavlink.py. The included XML files (common.xml and what it includes)
are taken from the installed pymavlink, so the wire matches the pinned pymavlink exactly.
"""

import argparse
import os
import shutil
import sys
import tempfile


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--xml", required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args(argv)

    import pymavlink
    from pymavlink.generator import mavgen

    defs = os.path.join(os.path.dirname(pymavlink.__file__), "dialects", "v20")
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("common.xml", "standard.xml", "minimal.xml"):
            shutil.copy(os.path.join(defs, name), tmp)
        xml = os.path.join(tmp, os.path.basename(a.xml))
        shutil.copy(a.xml, xml)
        c_out = os.path.join(a.out, "c")
        py_out = os.path.join(a.out, "python")
        for d in (c_out, py_out):
            shutil.rmtree(d, ignore_errors=True)
            os.makedirs(d)
        for lang, out in (("C", c_out), ("Python3", os.path.join(py_out, "sur_mavlink.py"))):
            opts = mavgen.Opts(out, wire_protocol="2.0", language=lang, validate=True)
            if not mavgen.mavgen(opts, [xml]):
                print(f"gen_mavlink: mavgen failed for {lang}", file=sys.stderr)
                return 1
    # Make targets depend on these two files; touch them so make sees them as new.
    for f in (os.path.join(c_out, "sur", "mavlink.h"), os.path.join(py_out, "sur_mavlink.py")):
        os.utime(f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
