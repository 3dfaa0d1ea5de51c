"""One campaign trial: ``run_scenario`` of the base with the trial's overrides and seed, as a row.

Runs on a dask worker: returns a small dict (no files, unless ``out_dir`` is given). Any
exception, including a bad value or the wall-clock timeout, is the row's ``error`` with
``result = "error"``: the campaign goes on. The figures are the report's (already rounded to
the microsecond / micrometre there), so a rerun with `sur-sim run` gives the same numbers.
"""

from __future__ import annotations

import time

__all__ = ["run_trial", "FIGURES", "TrialTimeout", "stalled_trial", "collisions_after_complete",
           "collided_in_mission"]

#: the report's figures a row carries, in trials.csv order (after trial, the cell, seed)
FIGURES = ("result", "min_clearance_m", "collisions", "collisions_after_complete", "path_length_m",
           "mission_time_s", "sim_time_s", "targets_reached", "targets", "contacts", "avoid", "params_unanswered")


def collisions_after_complete(rep: dict) -> int:
    """The report's contacts that began after the mission was complete (the robot surfacing at
    its last point, thrusters off: what comes at it then is not an encounter it swam into)."""
    done_t = rep.get("mission_complete_t_s")
    return 0 if done_t is None else sum(1 for c in rep.get("collisions_at", []) if c["t_s"] > done_t)


def collided_in_mission(row: dict) -> bool:
    """A trial row (numbers, or trials.csv's strings) with a contact that began before the
    mission was complete; a row from before the column existed counts every contact."""
    def num(k):
        v = row.get(k)
        return float(v) if v not in (None, "") else 0.0
    return num("collisions") > num("collisions_after_complete")


class TrialTimeout(Exception):
    """The trial ran longer than the campaign's timeout_s of wall time."""


def run_trial(base: str, overrides: list, seed: int, timeout_s: float, out_dir: str | None = None) -> dict:
    """The row of one trial; never raises (a failure is result "error" with its message)."""
    t0 = time.perf_counter()
    c0 = time.process_time()
    row: dict = {"seed": seed, "error": ""}
    try:
        from hil.scenario import load
        from hil.sim.run import run_scenario
        scn = load(base, list(overrides) + [("sim.seed", seed)])

        def progress(t_s, total):          # called every simulated second
            if time.perf_counter() - t0 > timeout_s:
                raise TrialTimeout(f"over {timeout_s:g} s of wall time at t = {t_s:.0f} s simulated")

        rep = run_scenario(scn, out_dir, progress=progress, write_files=out_dir is not None)
        params = rep.get("host", {}).get("params", {})
        row.update({
            "result": rep["result"], "min_clearance_m": rep["min_clearance_m"], "collisions": rep["collisions"],
            "collisions_after_complete": collisions_after_complete(rep),
            "path_length_m": rep["path_length_m"], "mission_time_s": rep["mission_time_s"],
            "sim_time_s": rep["sim_time_s"],
            "targets_reached": sum(1 for t in rep["targets"] if t["reached"]), "targets": len(rep["targets"]),
            "contacts": rep.get("contacts"), "avoid": rep["avoid"],
            "params_unanswered": " ".join(sorted(k for k, v in params.items() if v.get("robot") is None)),
        })
    except Exception as e:  # noqa: BLE001 - a trial's failure is data, not the campaign's end
        row.update({k: None for k in FIGURES})
        row["result"] = "error"
        msg = f"{type(e).__name__}: {e}".replace("\n", " ")
        row["error"] = msg[:500]
    row["wall_time_s"] = round(time.perf_counter() - t0, 3)
    row["cpu_time_s"] = round(time.process_time() - c0, 3)    # the worker process's CPU: load-independent
    return row


def stalled_trial(base: str, overrides: list, seed: int, timeout_s: float, out_dir: str | None = None) -> dict:
    """A stand-in for a trial that hangs below Python for one seed (seed 0: it never returns),
    the others a quick fake row: for the test of the campaign's hard timeout."""
    if seed == 0:
        while True:
            time.sleep(1.0)
    return {"seed": seed, "error": "", "result": "complete", "wall_time_s": 0.0}
