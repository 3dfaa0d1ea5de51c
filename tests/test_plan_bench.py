"""``sur bench planners --quick``: the smoke run writes every table and figure with sane numbers."""

import csv

from sur.cli import main


def test_quick_bench_writes_csv_and_png_and_prints_the_summary(tmp_path, capsys):
    out = tmp_path / "bench"
    assert main(["bench", "planners", "--out", str(out), "--quick"]) == 0
    printed, progress = capsys.readouterr()
    assert "Headline" in printed and "Ablation" in printed
    assert "bench planners:" in progress  # progress goes to stderr
    for name in ("sizes.csv", "convergence.csv", "headline.csv", "ablation.csv", "summary.txt",
                 "fig13_length.png", "fig14_time.png", "fig15_convergence.png"):
        assert (out / name).stat().st_size > 0, name
    rows = list(csv.DictReader(open(out / "sizes.csv")))
    # quick: n = 5 and 10, one run, LKH + 6 algorithms x (with, without local search)
    assert len(rows) == 2 * (1 + 12)
    for r in rows:
        assert float(r["gap_pct"]) > -1e-3  # nobody beats the optimum on 5-10 targets
        assert float(r["length_m"]) > 0 and float(r["time_s"]) >= 0
    head = {(r["algo"], r["local_search"]): r for r in csv.DictReader(open(out / "headline.csv"))}
    assert float(head[("improved-aco", "True")]["mean_gap_pct"]) <= 0.5
    conv = list(csv.DictReader(open(out / "convergence.csv")))
    ia = [float(r["best_length_m"]) for r in conv if r["algo"] == "improved-aco" and r["local_search"] == "False"]
    assert len(ia) == 100 and all(b <= a for a, b in zip(ia, ia[1:]))


def test_lkh_reference_equals_held_karp_on_ten_targets():
    import numpy as np
    import pytest

    from sur.plan.bench import lkh
    from sur.plan.exact import held_karp
    from sur.plan.problem import Problem, random_targets

    for seed in range(3):
        problem = Problem.from_targets(random_targets(10, np.random.default_rng(40 + seed)))
        assert lkh(problem)[0] == pytest.approx(held_karp(problem)[1], rel=1e-9)


def test_ablation_variants_run_what_their_labels_say():
    from sur.plan.bench import ablation_variants

    v = dict(ablation_variants())
    fixed5 = v["fixed alpha 1, beta 5"]
    assert (fixed5.alpha0, fixed5.alpha1, fixed5.beta0, fixed5.beta1) == (1.0, 1.0, 5.0, 5.0)
    fixed2 = v["fixed alpha 1, beta 2"]
    assert (fixed2.alpha0, fixed2.alpha1, fixed2.beta0, fixed2.beta1) == (1.0, 1.0, 2.0, 2.0)
    full = v["improved-aco (all five)"]
    assert (full.alpha0, full.alpha1, full.beta0, full.beta1) == (1.0, 2.0, 6.0, 4.0)
