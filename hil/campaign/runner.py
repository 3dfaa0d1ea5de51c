"""Running a campaign on dask.distributed: the trials as tasks, their rows into trials.csv.

    summary = run_campaign(load_campaign("c.toml"), "build/c", workers=2)          # LocalCluster
    summary = run_campaign(camp, "build/c", scheduler="tcp://127.0.0.1:8786")      # a cluster

Each task is :func:`hil.campaign.trial.run_trial` (a row, not files). The no-obstacle baseline
(the base with ``obstacle = []``) runs once per seed first, in the same pool of tasks, and is
reused by every cell. At most a few tasks per worker thread are in flight, so a campaign of
100 000 trials does not load the scheduler with 100 000 futures. Each finished row is appended
to ``trials.partial.csv`` (flushed: a killed campaign keeps its rows); at the end trials.csv,
baseline.csv, summary.csv, paired.csv and report.md are written atomically (a temporary file
renamed) and the partial file removed.

Timeouts: a trial checks its own wall time every simulated second (timeout_s, the campaign's
key) and ends as an error row. A task that does not come back at all (a hang below Python: no
simulated time passes) is given up after 2 x timeout_s + 60 s: its row is an error, its
future cancelled and the worker that held it restarted.
"""

from __future__ import annotations

import csv
import io
import json
import logging
import os
import sys
import time
import uuid
from pathlib import Path

from .spec import BASELINE_OVERRIDES, Campaign, set_args, trial_overrides
from .trial import FIGURES, run_trial

__all__ = ["run_campaign", "trial_columns", "format_value", "write_atomic", "connect"]

IN_FLIGHT_PER_THREAD = 2
POLL_S = 2.0


def format_value(v) -> str:
    """A CSV cell: empty for None, repr for floats (exact on a rerun), text otherwise."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def trial_columns(camp: Campaign) -> list[str]:
    return (["trial"] + camp.columns + ["seed", "result", "min_clearance_m", "collisions", "path_length_m",
                                        "mission_time_s", "extra_path_m", "extra_time_s"]
            + [f for f in FIGURES if f not in ("result", "min_clearance_m", "collisions", "path_length_m",
                                               "mission_time_s")]
            + ["cell", "error", "overrides", "wall_time_s", "cpu_time_s"])


BASELINE_COLUMNS = ["seed", "result", "path_length_m", "mission_time_s", "min_clearance_m", "sim_time_s",
                    "targets_reached", "targets", "error", "overrides", "wall_time_s", "cpu_time_s"]


def write_atomic(path: Path, text: str | bytes) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    if isinstance(text, bytes):
        tmp.write_bytes(text)
    else:
        tmp.write_text(text)
    os.replace(tmp, path)


def _csv_text(columns, rows) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([format_value(r.get(c)) for c in columns])
    return buf.getvalue()


def connect(workers: int | None = None, scheduler: str | None = None):
    """(client, cluster or None): a LocalCluster of ``workers`` processes with one thread each,
    or the cluster at ``scheduler``."""
    from distributed import Client, LocalCluster
    if scheduler is not None:
        return Client(scheduler, timeout="20s"), None
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR)
    return Client(cluster), cluster


def _extra(a, b):
    if a is None or b is None:
        return None
    return round(a - b, 6)


def run_campaign(camp: Campaign, out, workers: int | None = None, scheduler: str | None = None,
                 keep_runs: bool = False, show_progress: bool | None = None, client=None,
                 trial_fn=run_trial, hard_timeout_s: float | None = None) -> dict:
    """Runs every trial; writes the outputs into ``out``; returns the report's figures
    (hil.campaign.report.write_report). ``client``: an open dask client to use (not closed);
    ``trial_fn``: the task (tests); ``hard_timeout_s``: when a task that never returns is
    given up (default 2 x timeout_s + 60 s)."""
    from distributed import wait

    out = Path(out)
    runs = out.resolve() / "runs"          # workers may run elsewhere: absolute paths
    base = str(camp.base.resolve())
    # the tasks: (kind, cell, trial index, seed, overrides)
    tasks = []
    if camp.baseline:
        for i, s in enumerate(camp.seeds()):
            tasks.append(("baseline", None, i, s, list(BASELINE_OVERRIDES)))
    for cell in camp.cells:
        for i, s in enumerate(camp.seeds()):
            tasks.append(("trial", cell, i, s, trial_overrides(camp, cell, s)))

    own = client is None
    cluster = None
    if own:                      # before anything is written: no scheduler, no files
        client, cluster = connect(workers, scheduler)
    out.mkdir(parents=True, exist_ok=True)
    columns = trial_columns(camp)
    partial = out / "trials.partial.csv"
    pf = open(partial, "w", newline="")
    pw = csv.writer(pf, lineterminator="\n")
    pw.writerow(["kind"] + columns)
    pf.flush()
    bar = None
    if show_progress is None:
        show_progress = sys.stderr.isatty()
    if show_progress:
        from tqdm import tqdm
        bar = tqdm(total=len(tasks), unit="trial", desc=camp.path.name)
    wall0 = time.perf_counter()
    rows: list[dict] = []
    baseline: dict[int, dict] = {}
    tag = uuid.uuid4().hex[:8]
    try:
        nthreads = max(1, sum(client.nthreads().values()))
        window = IN_FLIGHT_PER_THREAD * nthreads
        hard_s = hard_timeout_s if hard_timeout_s is not None else 2 * camp.timeout_s + 60.0
        pending: dict = {}            # future -> (task, submitted at)
        next_task = 0

        def submit_more():
            nonlocal next_task
            while next_task < len(tasks) and len(pending) < window:
                kind, cell, i, s, ov = tasks[next_task]
                keep = None
                if keep_runs:
                    keep = str(runs / ("baseline" if kind == "baseline" else f"c{cell.index}") / f"t{i}")
                key = f"sur-{kind}-{'b' if cell is None else cell.index}-{i}-{tag}"
                fut = client.submit(trial_fn, base, ov, s, camp.timeout_s, keep, key=key, pure=False)
                pending[fut] = (tasks[next_task], time.monotonic())
                next_task += 1

        def record(task, row):
            kind, cell, i, s, ov = task
            row = dict(row)
            row["trial"] = i
            row["seed"] = s
            row["overrides"] = json.dumps(set_args(ov))
            if kind == "baseline":
                baseline[s] = row
            else:
                row["cell"] = cell.index
                for k, v in cell.coords.items():
                    row[k] = v
                rows.append(row)
            pw.writerow([kind] + [format_value(row.get(c)) for c in columns])
            pf.flush()
            if bar is not None:
                bar.update(1)

        submit_more()
        while pending:
            try:
                done, _ = wait(list(pending), timeout=POLL_S, return_when="FIRST_COMPLETED")
            except (TimeoutError, Exception) as e:  # distributed raises its own TimeoutError
                if "imeout" not in type(e).__name__:
                    raise
                done = set()
            now = time.monotonic()
            for fut in list(done):
                task, _t = pending.pop(fut)
                try:
                    row = fut.result()
                except Exception as e:  # noqa: BLE001 - a lost worker, a cancelled task
                    row = {"result": "error", "error": f"{type(e).__name__}: {e}"[:500]}
                record(task, row)
            for fut, (task, t_sub) in list(pending.items()):
                if now - t_sub > hard_s and not fut.done():
                    pending.pop(fut)
                    _give_up(client, fut)
                    record(task, {"result": "error",
                                  "error": f"hard timeout: the task did not return within {hard_s:g} s"})
            submit_more()
    finally:
        pf.close()
        if bar is not None:
            bar.close()
        if own:
            client.close()
            if cluster is not None:
                cluster.close()
    wall = time.perf_counter() - wall0
    # extra path and time against the same seed's no-obstacle baseline
    for row in rows:
        b = baseline.get(row["seed"])
        if b is not None:
            row["extra_path_m"] = _extra(row.get("path_length_m"), b.get("path_length_m"))
            row["extra_time_s"] = _extra(row.get("mission_time_s"), b.get("mission_time_s"))
    rows.sort(key=lambda r: (r["cell"], r["trial"]))
    write_atomic(out / "trials.csv", _csv_text(columns, rows))
    if camp.baseline:
        brows = [baseline[s] for s in sorted(baseline)]
        write_atomic(out / "baseline.csv", _csv_text(["trial"] + BASELINE_COLUMNS, brows))
    from .report import write_report
    figures = write_report(camp, rows, list(baseline.values()), out, wall_s=wall, nthreads=nthreads)
    partial.unlink(missing_ok=True)
    return figures


def _give_up(client, fut) -> None:
    """Cancel a task that never returned and restart the worker(s) running it."""
    try:
        stuck = [w for w, keys in client.processing().items() if fut.key in keys]
        fut.cancel()
        if stuck:
            client.restart_workers(stuck, timeout=60, raise_for_error=False)
    except Exception:  # noqa: BLE001 - best effort: the campaign goes on either way
        pass

