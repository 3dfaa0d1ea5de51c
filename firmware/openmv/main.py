# SUR IV camera: OpenMV4 H7, firmware 4.8 (MicroPython 1.26). Owns the hardware (sensor,
# UART 3 to the autopilot, the clock) and loops snapshot -> detect -> track -> send; every
# other module is plain MicroPython. An exception inside the loop is printed (the OpenMV
# IDE's terminal, when connected) and the loop goes on with the next frame.
import sensor
import time
import pyb

import config
import pipeline

sensor.reset()
sensor.set_pixformat(sensor.RGB565)
sensor.set_framesize(sensor.QVGA)
sensor.skip_frames(time=config.SETTLE_MS)   # let auto gain / white balance settle
sensor.set_auto_gain(False)                 # then freeze them: LAB thresholds need it
sensor.set_auto_whitebal(False)

uart = pyb.UART(config.UART_BUS, config.BAUD, timeout_char=config.UART_TIMEOUT_CHAR_MS)
cam = pipeline.Camera(config, sensor.width(), sensor.height())
thresholds = cam.thresholds


def same_class(a, b):
    return a.code() == b.code()


# time.ticks_ms() (ms since boot) wraps at MicroPython's ticks period; keep it unwrapped.
last_ticks = time.ticks_ms()
now_ms = last_ticks
errors = 0

while True:
    try:
        img = sensor.snapshot()
        t = time.ticks_ms()
        now_ms += time.ticks_diff(t, last_ticks)
        last_ticks = t
        n = uart.any()
        if n:
            cam.feed(uart.read(n), now_ms)
        blobs = img.find_blobs(thresholds, x_stride=config.X_STRIDE, y_stride=config.Y_STRIDE,
                               pixels_threshold=config.PIXELS_THRESHOLD,
                               area_threshold=config.AREA_THRESHOLD, merge=True,
                               margin=config.MERGE_MARGIN, merge_cb=same_class)
        out = cam.step(blobs, now_ms)
        if out:
            uart.write(out)
    except Exception as e:  # never die on the robot: log and take the next frame
        errors += 1
        print("main: frame error", errors, repr(e))
