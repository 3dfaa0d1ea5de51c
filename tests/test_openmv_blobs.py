"""find_blobs of the OpenMV emulation: the shared conformance case (OpenMV's own unit test
on blobs.ppm) and cases of OpenMV's documented behaviour (imlib blob.c, find_blobs docs)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hil.openmv import image, imlib

SHARED = Path(__file__).resolve().parents[2] / "shared" / "conformance" / "openmv"
if not SHARED.is_dir():  # CI lays shared/ beside the clone
    SHARED = Path("/work/shared/conformance/openmv")

RED = (255, 0, 0)
GREEN = (0, 255, 0)
WHITE = (255, 255, 255)
RED_T = (40, 70, 60, 100, 50, 90)      # pure red is LAB (53, 80, 67)
GREEN_T = (70, 100, -100, -70, 70, 100)  # pure green is (87, -87, 83)
ANY_COLOUR_T = (0, 100, 20, 127, -128, 127)  # A > 20: red and magenta-ish


def img_of(rgb: np.ndarray) -> image.Image:
    return image.Image.from_array(imlib.rgb888_to_rgb565(rgb.astype(np.uint8)))


def canvas(w=64, h=48, bg=WHITE):
    a = np.empty((h, w, 3), dtype=np.uint8)
    a[:] = bg
    return a


def test_shared_conformance_case_blobs_ppm():
    case = json.loads((SHARED / "blobs.json").read_text())
    img = image.Image(str(SHARED / case["image"]))
    assert (img.width(), img.height(), img.format()) == (160, 120, image.RGB565)
    call = case["call"]
    blobs = img.find_blobs(call["thresholds"], pixels_threshold=call["pixels_threshold"],
                           area_threshold=call["area_threshold"])
    exp = case["expected"]
    tol = case["tolerance"]
    assert len(blobs) == len(exp)
    for b, e in zip(blobs, exp):  # in the camera's order
        assert (b.x(), b.y(), b.w(), b.h()) == (e["x"], e["y"], e["w"], e["h"])
        assert abs(b.pixels() - e["pixels"]) <= tol["pixels_fraction"] * e["pixels"]
        assert abs(b.cx() - e["cx"]) <= tol["cx"] and abs(b.cy() - e["cy"]) <= tol["cy"]
    # what we measure today, so a change shows: pixels 1555/1295/992 against 1556/1294/1004
    assert [b.pixels() for b in blobs] == [1555, 1295, 992]
    assert [b.code() for b in blobs] == [1, 2, 4]


def test_lab_conversion_of_primaries_and_rgb565_rounding():
    assert image.rgb_to_lab(RED) == (53, 80, 67)
    assert image.rgb_to_lab(GREEN) == (87, -87, 83)
    assert image.rgb_to_lab((0, 0, 0)) == (0, 0, 0)
    L, A, B = image.rgb_to_lab(WHITE)
    assert L == 100 and abs(A) <= 1 and abs(B) <= 1
    # RGB888 -> RGB565 truncates, RGB565 -> RGB888 rounds: 255 survives, 7 becomes 0
    px = imlib.rgb888_to_rgb565(np.array([[255, 255, 255], [7, 3, 7], [8, 4, 8]], dtype=np.uint8))
    assert px.tolist() == [0xFFFF, 0x0000, 0x0821]
    assert imlib.rgb565_to_rgb888(px).tolist() == [[255, 255, 255], [0, 0, 0], [8, 4, 8]]


def test_rect_pixels_centroid_of_a_square():
    a = canvas()
    a[10:20, 30:40] = RED  # x 30..39, y 10..19
    (b,) = img_of(a).find_blobs([RED_T])
    assert b.rect() == (30, 10, 10, 10) and b.pixels() == 100
    assert b.cxf() == pytest.approx(34.5) and b.cyf() == pytest.approx(14.5)
    assert b.code() == 1 and b.count() == 1
    assert b[0:5] == (30, 10, 10, 10, 100)
    assert b.density() == pytest.approx(1.0)


def test_invert_selects_the_complement():
    a = canvas(32, 24)
    a[4:8, 4:8] = RED
    blobs = img_of(a).find_blobs([RED_T], invert=True, pixels_threshold=1, area_threshold=1)
    assert len(blobs) == 1
    assert blobs[0].pixels() == 32 * 24 - 16 and blobs[0].rect() == (0, 0, 32, 24)


def test_four_connectivity_diagonal_pixels_are_separate_blobs():
    a = canvas(16, 16)
    a[4:6, 4:6] = RED
    a[6:8, 6:8] = RED  # touches the first only at a corner
    blobs = img_of(a).find_blobs([RED_T], x_stride=1, pixels_threshold=1, area_threshold=1)
    assert sorted(b.rect() for b in blobs) == [(4, 4, 2, 2), (6, 6, 2, 2)]


def test_roi_clips_the_region_and_its_statistics():
    a = canvas()
    a[10:20, 10:30] = RED
    (b,) = img_of(a).find_blobs([RED_T], roi=(20, 0, 20, 48))
    assert b.rect() == (20, 10, 10, 10) and b.pixels() == 100


def test_x_stride_misses_a_one_pixel_wide_line_on_the_skipped_columns():
    a = canvas(16, 16)
    a[2:14, 5] = RED  # x = 5: odd
    img = img_of(a)
    # rows y start at x = y % 2 and step 2: odd rows hit x = 5, so the line is found
    assert len(img.find_blobs([RED_T], x_stride=2, pixels_threshold=1, area_threshold=1)) == 1
    # x_stride 4: seeds at x = y % 4 + 4k never reach 5 on rows with y % 4 in {0, 2, 3}, but
    # rows with y % 4 == 1 do; a line on y 2..13 has such rows
    assert len(img.find_blobs([RED_T], x_stride=4, pixels_threshold=1, area_threshold=1)) == 1
    # y_stride 4 from y 0 scans rows 0, 4, 8, 12 only, whose x start is 0: x=5 never seeded
    assert img.find_blobs([RED_T], x_stride=2, y_stride=4, pixels_threshold=1, area_threshold=1) == []
    # once found, the blob is the whole line (the fill is not strided)
    (b,) = img.find_blobs([RED_T], x_stride=1, pixels_threshold=1, area_threshold=1)
    assert b.pixels() == 12 and b.rect() == (5, 2, 1, 12)


def test_area_threshold_is_the_bounding_box_and_pixels_threshold_the_count():
    a = canvas()
    a[5, 5:25] = RED   # a 20 px line: box 20 x 1
    a[5:25, 40] = RED  # and a vertical one
    a[30:40, 30] = RED
    a[30, 30:40] = RED  # an L: 19 pixels, box 10 x 10 = 100
    img = img_of(a)
    both = dict(x_stride=1)
    got = img.find_blobs([RED_T], area_threshold=50, pixels_threshold=1, **both)
    assert [b.rect() for b in got] == [(30, 30, 10, 10)]
    got = img.find_blobs([RED_T], area_threshold=1, pixels_threshold=20, **both)
    assert sorted(b.pixels() for b in got) == [20, 20]


def test_blobs_come_in_seed_raster_order():
    a = canvas()
    a[30:34, 2:6] = RED
    a[2:6, 50:54] = RED
    a[10:14, 20:24] = RED
    got = img_of(a).find_blobs([RED_T], pixels_threshold=1, area_threshold=1)
    assert [b.y() for b in got] == [2, 10, 30]


def test_a_pixel_claimed_by_an_earlier_threshold_is_not_seen_by_a_later_one():
    a = canvas(32, 16)
    a[4:8, 4:12] = RED
    img = img_of(a)
    got = img.find_blobs([RED_T, ANY_COLOUR_T], pixels_threshold=1, area_threshold=1)
    assert [(b.code(), b.pixels()) for b in got] == [(1, 32)]
    got = img.find_blobs([ANY_COLOUR_T, RED_T], pixels_threshold=1, area_threshold=1)
    assert [(b.code(), b.pixels()) for b in got] == [(1, 32)]


def test_merge_joins_overlapping_boxes_and_margin_grows_them():
    a = canvas()
    a[10:20, 10:14] = RED
    a[10:20, 16:20] = RED     # 2 px gap
    a[10:20, 30:34] = GREEN   # 12 px further, other colour
    img = img_of(a)
    kw = dict(pixels_threshold=1, area_threshold=1)
    assert len(img.find_blobs([RED_T, GREEN_T], merge=True, **kw)) == 3  # boxes don't overlap
    # boxes [10, 14) and [16, 20): grown by 2 the second starts at 14, which does not overlap
    # (rectangle_overlap is strict); by 3 it does
    assert len(img.find_blobs([RED_T, GREEN_T], merge=True, margin=2, **kw)) == 3
    got = img.find_blobs([RED_T, GREEN_T], merge=True, margin=3, **kw)
    assert sorted((b.rect(), b.pixels(), b.code(), b.count()) for b in got) == \
        [((10, 10, 10, 10), 80, 1, 2), ((30, 10, 4, 10), 40, 2, 1)]
    merged = [b for b in got if b.count() == 2][0]
    assert merged.cxf() == pytest.approx((11.5 * 40 + 17.5 * 40) / 80)
    got = img.find_blobs([RED_T, GREEN_T], merge=True, margin=12, **kw)
    assert len(got) == 1 and got[0].code() == 3 and got[0].pixels() == 120
    got = img.find_blobs([RED_T, GREEN_T], merge=True, margin=12,
                         merge_cb=lambda p, q: p.code() == q.code(), **kw)
    assert sorted(b.code() for b in got) == [1, 2]


def test_threshold_cb_filters_blobs():
    a = canvas()
    a[2:6, 2:6] = RED
    a[20:30, 20:30] = RED
    got = img_of(a).find_blobs([RED_T], threshold_cb=lambda b: b.pixels() > 50)
    assert [b.pixels() for b in got] == [100]


def test_threshold_tuples_are_clamped_and_ordered():
    assert imlib.parse_threshold((70, 40, 100, 60, 90, 50), False) == (40, 70, 60, 100, 50, 90)
    assert imlib.parse_threshold((0, 200), False) == (0, 100, -128, 127, -128, 127)
    with pytest.raises(ValueError):
        canvas_img = img_of(canvas())
        canvas_img.find_blobs([RED_T], roi=(100, 100, 10, 10))


def test_image_files_ppm_p3_pgm_and_bmp_load_to_the_same_pixels(tmp_path):
    rng = np.random.default_rng(5)
    rgb = rng.integers(0, 256, (6, 5, 3), dtype=np.uint8)
    (tmp_path / "a.ppm").write_bytes(b"P6\n# c\n5 6\n255\n" + rgb.tobytes())
    (tmp_path / "a3.ppm").write_text("P3\n5 6\n255\n" + " ".join(str(v) for v in rgb.ravel()))
    row = ((5 * 24 + 31) // 32) * 4
    body = b"".join(rgb[y, :, ::-1].tobytes().ljust(row, b"\0") for y in range(5, -1, -1))
    hdr = b"BM" + (54 + len(body)).to_bytes(4, "little") + b"\0\0\0\0" + (54).to_bytes(4, "little")
    dib = (40).to_bytes(4, "little") + (5).to_bytes(4, "little") + (6).to_bytes(4, "little", signed=True) \
        + (1).to_bytes(2, "little") + (24).to_bytes(2, "little") + bytes(24)
    (tmp_path / "a.bmp").write_bytes(hdr + dib + body)
    grey = rgb[..., 0]
    (tmp_path / "g.pgm").write_bytes(b"P5\n5 6\n255\n" + grey.tobytes())
    want = imlib.rgb888_to_rgb565(rgb)
    for name in ("a.ppm", "a3.ppm", "a.bmp"):
        img = image.Image(str(tmp_path / name))
        assert img.format() == image.RGB565
        assert np.array_equal(img.array, want), name
    g = image.Image(str(tmp_path / "g.pgm"))
    assert g.format() == image.GRAYSCALE and np.array_equal(g.array, grey)
    (tmp_path / "bad.ppm").write_bytes(b"P7\n")
    with pytest.raises(OSError):
        image.Image(str(tmp_path / "bad.ppm"))
