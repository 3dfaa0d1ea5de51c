"""Mission transfers through a faulty link (hil.link.faults), trial after trial on one
simulated robot, in simulated time: what tests/test_link_faults.py and bench/link_faults.py
measure. Each trial uploads a new mission with sur.mission through the faults, downloads it
back through them, then reads what the robot stored over a clean link (SimGcs): the stored
mission must be the one sent or the one before, never anything else."""

from __future__ import annotations

from dataclasses import dataclass

from hil.link.faults import Faults, SimSerial
from hil.simgcs import SimGcs, expect_items, pool_points
from sur import mission, wpl
from sur.errors import SurError
from sur.link import Link


@dataclass
class Trial:
    ok: bool                 #: upload accepted and the download through the faults identical
    uploaded: bool           #: sur.mission.upload returned (the robot accepted)
    error: str | None        #: the SurError's message, when one ended the trial
    exit_code: int           #: the error's exit code (0 when ok)
    retries: int             #: TransferStats.retries of the upload and the download
    sim_s: float             #: simulated time of the upload and the download
    stored: str              #: what the robot holds after: "new", "old" or "other"


def run_trials(robot, n: int, up: Faults | None, down: Faults | None, seed: int = 0, items: int = 30,
               timeout_s: float = mission.TIMEOUT_S, retries: int = mission.RETRIES,
               heartbeat_timeout_s: float = 6.0, robot_params: dict | None = None) -> list[Trial]:
    """n trials; heartbeat_timeout_s: 6 s (at 1 % byte loss three heartbeats in a row are
    lost about once in 100 trials, and that is not what is measured here); robot_params:
    parameters set on the robot first, over the clean link (e.g. the mission protocol's
    retry budget, MIS_RETRIES and MIS_TIMEOUT, for a lossy link)."""
    gcs = SimGcs(robot)
    gcs.run(0.3)
    for name, value in (robot_params or {}).items():
        gcs.send(gcs.tx_param_set(name, value))
        got = gcs.recv("PARAM_VALUE", timeout_s=0.5, pred=lambda m, k=name: m.param_id == k)
        assert got is not None and abs(got.param_value - value) < 1e-6, f"the robot refused {name} = {value}"
    old = pool_points(items, seed=seed * 1000)
    assert gcs.upload(old) == 0, "the clean upload before the trials failed"
    out = []
    for k in range(n):
        new = pool_points(items, seed=seed * 1000 + k + 1)
        ser = SimSerial(robot, up=up, down=down, seed=seed * 1000 + k)
        link = Link.from_serial(ser, clock=ser.clock)
        stats = mission.TransferStats()
        t0 = robot.time_s
        uploaded, ok, err, code = False, False, None, 0
        try:
            sent = wpl.waypoints(new)
            mission.upload(link, sent, stats=stats, timeout_s=timeout_s, retries=retries,
                           heartbeat_timeout_s=heartbeat_timeout_s)
            uploaded = True
            back = mission.download(link, stats=stats, timeout_s=timeout_s, retries=retries)
            ok = len(back) == len(sent) and all(a.same_as(b) for a, b in zip(sent, back))
        except SurError as e:
            err, code = str(e), e.exit_code
        sim_s = robot.time_s - t0
        link.close()
        gcs.run(2.0)  # an abandoned transfer ends on the robot (its 1.5 s timeout)
        # The robot's parser may still hold a frame that lost a byte on the faulty link (it
        # waits for the rest of its declared length, up to 76 bytes): zeros complete it.
        gcs.send_raw(bytes(80))
        gcs.run(0.05)
        got = gcs.download()
        stored = "new" if got == expect_items(new) else "old" if got == expect_items(old) else "other"
        if stored == "new":
            old = new
        out.append(Trial(ok=ok, uploaded=uploaded, error=err, exit_code=code, retries=stats.retries,
                         sim_s=sim_s, stored=stored))
    return out
