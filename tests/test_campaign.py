"""`sur-sim campaign`: the campaign file, the statistics, a small campaign on a real dask cluster
(`dask scheduler` and two `dask worker` processes) with one trial rerun alone with `sur-sim run`,
error rows, and the encounter files.

The runs use the native build, but these tests are about the campaign's machinery: they are
not marked `native`, so the ASan + UBSan pass of `make test` does not run them again (it took
100 s there against 50 s plain; the native core's sanitizer coverage is the other tests')."""

from __future__ import annotations

import csv
import json
import math
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hil import cli
from hil.campaign import encounters
from hil.campaign.runner import format_value
from hil.campaign.spec import jitter_for, load_campaign, loads_campaign, trial_overrides
from hil.campaign.stats import paired_test, percentiles, wilson
from hil.scenario import ScenarioError

REPO = Path(__file__).resolve().parents[1]
CAMPAIGNS = REPO / "hil" / "scenarios" / "campaigns"
BIN = Path(sys.executable).parent
ROW_FIGURES = ("result", "min_clearance_m", "collisions", "path_length_m", "mission_time_s", "sim_time_s")


def read_rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


# ---------------------------------------------------------------------- statistics
def test_wilson_against_published_values():
    # Newcombe (1998) / Brown, Cai, DasGupta (2001): 1/10 -> 0.0179 .. 0.4042, 5/100 -> 0.0215 .. 0.1118
    lo, hi = wilson(1, 10)
    assert (round(lo, 4), round(hi, 4)) == (0.0179, 0.4042)
    lo, hi = wilson(5, 100)
    assert (round(lo, 4), round(hi, 4)) == (0.0215, 0.1118)
    # no event in 300 trials: the upper bound is z^2 / (n + z^2)
    lo, hi = wilson(0, 300)
    assert lo == 0.0 and hi == pytest.approx(1.959963984540054 ** 2 / (300 + 1.959963984540054 ** 2), rel=1e-12)
    assert round(hi, 5) == 0.01264
    assert wilson(10, 10)[1] == 1.0 and math.isnan(wilson(0, 0)[0])


def test_percentiles_and_paired_test_numbers():
    assert percentiles([0.0, 1.0, 2.0, 3.0, 4.0, None]) == [0.2, 2.0, 3.8]
    # six pairs, every difference negative: Wilcoxon's exact two-sided p = 2 / 2^6
    a = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    b = [1.5, 3.0, 4.5, 6.0, 7.5, 9.0]
    r = paired_test(a, b)
    assert r["n"] == 6 and r["p"] == pytest.approx(0.03125)
    assert r["rel_reduction"] == pytest.approx(1 - 3.5 / 5.25)
    assert r["mean_diff"] == pytest.approx(-1.75)
    z = paired_test([1.0, 2.0], [1.0, 2.0])
    assert math.isnan(z["p"]) and z["note"] == "every difference is zero"
    assert paired_test([1.0, None], [2.0, 3.0])["n"] == 1


# ---------------------------------------------------------------------- the campaign file
def _write(tmp_path, text, name="c.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


BASE = f'base = "{CAMPAIGNS / "head_on.toml"}"\n'


def test_variants_are_an_axis_not_a_product(tmp_path):
    camp = load_campaign(CAMPAIGNS / "cross90_left.campaign.toml")
    # 3 sigmas x 6 methods x 3 speeds, not 3 x (4 x 3) x 3
    assert len(camp.cells) == 54 and camp.trials == 300 and camp.method_axis == "variant"
    names = sorted({c.coords["variant"] for c in camp.cells})
    assert names == ["immediate", "none", "timing k=1.2", "timing k=1.5", "timing k=2.0", "timing k=2.5"]
    assert sorted({c.avoid for c in camp.cells}) == ["immediate", "none", "timing"]
    c0 = camp.cells[0]
    assert c0.coords == {"sensors.camera.velocity_sigma_mps": "0.0", "variant": "timing k=1.2", "speed": "0.05"}
    # jitter: from the seed only, the same in every cell (common random numbers), within 5 cm
    j7 = jitter_for(camp, camp.cells[0], 7)
    assert j7 == jitter_for(camp, camp.cells[0], 7) != jitter_for(camp, camp.cells[0], 8)
    other = next(c for c in camp.cells if c.coords["speed"] == "0.05" and c.coords["variant"] == "none")
    assert jitter_for(camp, other, 7) == j7
    path0 = dict(c0.overrides)["obstacle.0.path"]
    (key, jp), = j7
    assert key == "obstacle.0.path" and len(jp) == len(path0)
    dx, dy = jp[0][1] - path0[0][1], jp[0][2] - path0[0][2]
    assert 0 < abs(dx) <= 0.05 and 0 < abs(dy) <= 0.05
    assert all(abs((q[1] - p[1]) - dx) < 1e-9 and q[0] == p[0] and q[3] == p[3] for p, q in zip(path0, jp))
    ov = trial_overrides(camp, c0, 7)
    assert [k for k, _ in ov] == ["sensors.camera.velocity_sigma_mps", "sim.avoid", "robot.params.AVOID_K",
                                  "obstacle.0.path"]
    assert ov[-1][1] == jp


@pytest.mark.parametrize("text, key", [
    (BASE + "trials = 3\nbogus = 1\n", "bogus"),
    ("trials = 3\n", "base"),
    (BASE + "trials = 0\n", "trials"),
    (BASE + 'trials = 2\n[grid]\n"sim.avoid" = ["sideways"]\n', 'grid."sim.avoid"'),
    (BASE + 'trials = 2\n[grid]\n"sim.avod" = ["none"]\n', 'grid."sim.avod"'),
    (BASE + 'trials = 2\n[grid]\n"obstacle.0.radius_m" = []\n', 'grid."obstacle.0.radius_m"'),
    (BASE + 'trials = 2\n[[variant]]\nname = "a"\n"robot.params.AVOID_K" = "big"\n',
     "variant.0.robot.params.AVOID_K"),
    (BASE + 'trials = 2\n[[variant]]\n"sim.avoid" = "none"\n', "variant.0.name"),
    (BASE + 'trials = 2\n[[axis.speed]]\nname = "x"\n"obstacle.3.radius_m" = 0.1\n', "axis.speed.0.obstacle.3.radius_m"),
    (BASE + 'trials = 2\n[jitter]\n"obstacle.0.path" = [0.0, 0.1]\n', 'jitter."obstacle.0.path"'),
])
def test_bad_campaign_file_names_key_and_file_exit_2(tmp_path, capsys, text, key):
    p = _write(tmp_path, text)
    with pytest.raises(ScenarioError) as e:
        loads_campaign(text, p)
    assert e.value.key == key and e.value.file == str(p)
    out = tmp_path / "out"
    assert cli.main(["campaign", str(p), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(p) in err and key in err
    assert not out.exists()                     # nothing written


def test_encounter_files_are_what_the_generator_writes():
    leg = json.loads((CAMPAIGNS / "leg.json").read_text())
    assert encounters.write_all(CAMPAIGNS, leg=leg, check=True) == []
    assert len(encounters.GEOMETRIES) == 13
    # a collision course: without avoidance the obstacle's centre is at the meeting point at t_meet
    for s in encounters.SPEEDS:
        path = encounters.straight_path(leg, [-s, 0.0, 0.0])
        (t1, *p1), (t2, *p2) = path[1], path[2]
        u = (leg["t_meet"] - t1) / (t2 - t1)
        at = [a + u * (b - a) for a, b in zip(p1, p2)]
        assert at == pytest.approx([encounters.MEET_X, leg["y"], leg["z"]], abs=2e-4)
        tp = encounters.turning_path(leg, s)
        assert tp[-1][2] == leg["y"] and [p[0] for p in tp] == sorted(p[0] for p in tp)


# ---------------------------------------------------------------------- on a dask cluster
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory):
    """`dask scheduler` and two `dask worker` processes (one thread each) on free ports."""
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    logs = tmp_path_factory.mktemp("dask")
    env = dict(os.environ)
    procs = []
    try:
        procs.append(subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                       "--no-dashboard"], stdout=open(logs / "s.log", "w"),
                                      stderr=subprocess.STDOUT, env=env))
        for i in range(2):
            procs.append(subprocess.Popen([str(BIN / "dask"), "worker", addr, "--nthreads", "1", "--nworkers", "1",
                                           "--no-dashboard", "--host", "127.0.0.1", "--name", f"w{i}",
                                           "--death-timeout", "60"],
                                          stdout=open(logs / f"w{i}.log", "w"), stderr=subprocess.STDOUT, env=env))
        from distributed import Client
        with Client(addr, timeout="30s") as c:
            c.wait_for_workers(2, timeout=60)
        yield addr
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=10)


SMALL = """base = "{base}"
trials = 2
seed = 11
[grid]
"sensors.camera.velocity_sigma_mps" = [0.05]
"sim.duration_s" = [18.0]
[jitter]
"obstacle.0.path" = [0.0, 0.05, 0.05, 0.0]
[[variant]]
name = "timing k=2.0"
"sim.avoid" = "timing"
"robot.params.AVOID_K" = 2.0
[[variant]]
name = "immediate"
"sim.avoid" = "immediate"
"robot.params.AVOID_K" = 1.5
"""


@pytest.mark.slow
def test_campaign_on_a_scheduler_and_one_trial_rerun_alone(tmp_path, dask_cluster):
    camp = _write(tmp_path, SMALL.format(base=CAMPAIGNS / "head_on.toml"))
    out = tmp_path / "out"
    t0 = time.monotonic()
    assert cli.main(["campaign", str(camp), "--out", str(out), "--scheduler", dask_cluster]) == 0
    assert time.monotonic() - t0 < 60
    rows = read_rows(out / "trials.csv")
    head = list(rows[0])
    assert head[:4] == ["trial", "sensors.camera.velocity_sigma_mps", "sim.duration_s", "variant"]
    assert head[4:10] == ["seed", "result", "min_clearance_m", "collisions", "path_length_m", "mission_time_s"]
    assert [(r["trial"], r["variant"], r["seed"]) for r in rows] == [
        ("0", "timing k=2.0", "11"), ("1", "timing k=2.0", "12"), ("0", "immediate", "11"), ("1", "immediate", "12")]
    # 18 s: past the meeting point (11.2 s), short of the end: the mission not done
    assert all(r["result"] == "timeout" and r["error"] == "" and r["collisions"] in ("0", "1") for r in rows)
    assert all(float(r["sim_time_s"]) == 18.0 and -0.28 <= float(r["min_clearance_m"]) < 1.0 for r in rows)
    base = read_rows(out / "baseline.csv")
    assert [b["seed"] for b in base] == ["11", "12"] and all(b["result"] == "complete" for b in base)
    for r in rows:     # extra path and time against the same seed's baseline, exactly
        b = next(b for b in base if b["seed"] == r["seed"])
        assert float(r["extra_path_m"]) == round(float(r["path_length_m"]) - float(b["path_length_m"]), 6)
    assert not (out / "trials.partial.csv").exists()
    summ = read_rows(out / "summary.csv")
    assert [s["trials"] for s in summ] == ["2", "2"]
    for s in summ:
        n, k = int(s["n"]), int(s["collided"])
        assert float(s["collision_rate"]) == k / n
        assert (float(s["collision_ci_low"]), float(s["collision_ci_high"])) == pytest.approx(wilson(k, n))
    paired = read_rows(out / "paired.csv")
    assert {(p["timing"], p["immediate"], p["context"], p["metric"], p["n"]) for p in paired} >= {
        ("timing k=2.0", "immediate", "all", "extra_path_m", "2"), ("timing k=2.0", "immediate", "all", "extra_time_s", "2")}
    rep = (out / "report.md").read_text()
    assert "collision_rate.png" in rep and (out / "collision_rate.png").stat().st_size > 1000
    assert (out / "clearance.png").is_file() and (out / "timing_vs_immediate.png").is_file()

    # one trial alone, in a fresh process, with `sur-sim run BASE --seed S --set K=V ...`
    r = rows[3]
    cmd = [str(BIN / "sur-sim"), "run", str(CAMPAIGNS / "head_on.toml"), "--seed", r["seed"], "--out",
           str(tmp_path / "alone")]
    for s in json.loads(r["overrides"]):
        cmd += ["--set", s]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    alone = json.loads((tmp_path / "alone" / "report.json").read_text())
    for k in ROW_FIGURES:
        assert format_value(alone[k]) == r[k], k
    assert format_value(sum(t["reached"] for t in alone["targets"])) == r["targets_reached"]


@pytest.mark.slow
def test_failed_trials_are_rows_and_the_campaign_goes_on(tmp_path, dask_cluster):
    """A trial over its timeout_s is an error row with its message; the campaign finishes."""
    text = f'base = "{CAMPAIGNS / "static.toml"}"\ntrials = 2\nseed = 3\ntimeout_s = 0.001\nbaseline = false\n'
    camp = _write(tmp_path, text)
    out = tmp_path / "out"
    assert cli.main(["campaign", str(camp), "--out", str(out), "--scheduler", dask_cluster]) == 0
    rows = read_rows(out / "trials.csv")
    assert [r["result"] for r in rows] == ["error", "error"]
    assert all(r["error"].startswith("TrialTimeout: over 0.001 s of wall time") for r in rows)
    s, = read_rows(out / "summary.csv")
    assert (s["trials"], s["errors"], s["n"], s["n_error"]) == ("2", "2", "0", "2")
    assert "errors: 2" in (out / "report.md").read_text()


@pytest.mark.slow
def test_bench_campaign_smoke_on_a_local_cluster(tmp_path):
    """bench.campaign's smoke: one geometry, one method, one trial on a LocalCluster of one
    worker (the default cluster of `sur-sim campaign`); the full grid's size."""
    from bench import campaign as bc
    res = bc.run(tmp_path, trials=1, geometries=["static"], sigmas=["0.0"], methods=["none"], workers=(1,),
                 duration_s=18.0, baseline=False)
    r = res["by_workers"]["1"]
    assert r["runs"] == 1 and r["results"] == {"timeout": 1}        # 18 s: it hits the sphere, not done
    assert 0 < r["runs_per_s_per_worker"] == r["runs_per_s"]
    assert r["sim_s_per_trial"] == 18.0 and 0 < r["cpu_s_per_run"] < 60
    # 11 moving geometries x 3 speeds x 3 sigmas x 6 methods + 2 static x 3 sigmas x 6 methods
    assert res["full_grid"]["cells"] == 11 * 54 + 2 * 18 == 630
    assert res["full_grid"]["runs"] == 630 * 300 + 13 * 300
    rows = read_rows(tmp_path / "w1" / "static.campaign" / "trials.csv")
    assert len(rows) == 1 and float(rows[0]["min_clearance_m"]) < 0 and rows[0]["collisions"] == "1"
    assert rows[0]["collisions_after_complete"] == "0"                 # it never completed
    assert rows[0]["sim.duration_s"] == "18.0"


@pytest.mark.slow
def test_a_task_that_never_returns_is_given_up(tmp_path, dask_cluster):
    """A trial that hangs where its own timeout cannot act (stalled_trial, seed 0) is given up
    after hard_timeout_s: an error row, its worker restarted, the other trials done; while it
    hangs, the finished rows are already in trials.partial.csv (a killed campaign keeps them)."""
    from distributed import Client

    from hil.campaign.runner import run_campaign
    from hil.campaign.trial import stalled_trial
    camp = load_campaign(_write(tmp_path, f'base = "{CAMPAIGNS / "static.toml"}"\ntrials = 3\nseed = 0\n'
                                          f'baseline = false\n'))
    import threading
    t0 = time.monotonic()
    partial = tmp_path / "out" / "trials.partial.csv"
    seen = []
    with Client(dask_cluster, timeout="20s") as c:
        th = threading.Thread(target=run_campaign, args=(camp, tmp_path / "out"),
                              kwargs=dict(client=c, show_progress=False, trial_fn=stalled_trial, hard_timeout_s=3.0))
        th.start()
        while th.is_alive() and len(seen) < 2:     # the finished rows are on disk while it waits
            seen = read_rows(partial) if partial.is_file() else []
            time.sleep(0.05)
        th.join(timeout=60)
        c.wait_for_workers(2, timeout=60)          # the restarted worker is back for the next tests
    assert sorted((r["seed"], r["result"]) for r in seen) == [("1", "complete"), ("2", "complete")]
    assert time.monotonic() - t0 < 45 and not partial.exists()
    rows = read_rows(tmp_path / "out" / "trials.csv")
    assert [(r["seed"], r["result"]) for r in rows] == [("0", "error"), ("1", "complete"), ("2", "complete")]
    assert rows[0]["error"] == "hard timeout: the task did not return within 3 s"


def test_combine_pools_methods_and_pairs_over_campaigns(tmp_path):
    from hil.campaign.combine import combine
    head = ["trial", "speed", "variant", "seed", "result", "collisions", "extra_path_m", "extra_time_s", "avoid",
            "cell", "error"]

    def write(d, rows, cols=head):
        d.mkdir()
        with open(d / "trials.csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(cols)
            w.writerows(rows)
    a = [[i, "0.10", "timing k=1.5", i + 1, "complete", 0, float(i + 1), 1.0, "timing", 0, ""] for i in range(6)]
    a += [[i, "0.10", "immediate", i + 1, "collision" if i == 0 else "complete", int(i == 0), 1.5 * (i + 1), 2.0,
           "immediate", 1, ""] for i in range(6)]
    a += [[0, "0.05", "immediate", 1, "error", "", "", "", "immediate", 2, "boom"]]   # no timing partner
    write(tmp_path / "a", a)
    # b's rows say when the contacts began: trials 1 and 3 only after the mission was complete
    write(tmp_path / "b", [[i, "0.10", "none", i + 1, "collision", 1, i % 2, 0.0, 0.0, "none", 0, ""] for i in range(4)],
          head[:6] + ["collisions_after_complete"] + head[6:])
    res = combine([tmp_path / "a", tmp_path / "b"])
    m = {x["method"]: x for x in res["methods"]}
    assert (m["immediate"]["n"], m["immediate"]["collided"], m["immediate"]["errors"]) == (6, 1, 1)
    assert (m["immediate"]["ci_low"], m["immediate"]["ci_high"]) == wilson(1, 6)
    assert (m["none"]["n"], m["none"]["rate"]) == (4, 1.0) and m["timing k=1.5"]["collided"] == 0
    assert m["none"]["collided_in_mission"] == 2 and m["immediate"]["collided_in_mission"] == 1  # a: no column
    assert (m["none"]["in_mission_ci_low"], m["none"]["in_mission_ci_high"]) == wilson(2, 4)
    p = {x["metric"]: x for x in res["paired"]}
    assert p["extra_path_m"]["n"] == 6 and p["extra_path_m"]["p"] == pytest.approx(0.03125)
    assert p["extra_path_m"]["rel_reduction"] == pytest.approx(1 - 3.5 / 5.25)
    assert p["extra_time_s"]["rel_reduction"] == pytest.approx(0.5)
    # a method alone (b: `none`) has no pair: the report says so instead of an empty table
    from hil.campaign.combine import _md
    text = _md(combine([tmp_path / "b"]))
    assert "| none | 4 | 4 | 1 |" in text and "relative reduction" not in text and "no paired test" in text
    assert "relative reduction" in _md(res)


def test_bench_avoidance_refuses_an_unknown_geometry(tmp_path, capsys):
    """`python -m bench.avoidance --geometries` runs a subset; a name that is no geometry of
    hil/scenarios/campaigns stops it before any cluster starts or file is written."""
    from bench import avoidance
    with pytest.raises(SystemExit) as e:
        avoidance.main(["--geometries", "head_on,nope", "--no-paper", "--out", str(tmp_path / "o")])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "unknown geometries ['nope']" in err and "head_on" in err
    assert not (tmp_path / "o").exists()
