"""`sur-sim campaign`: many `sur-sim run`s of a base scenario on dask.distributed (SCENARIO.md).

- spec: the campaign file (base, trials, seed, [grid], and our [[variant]], [[axis.NAME]],
  [jitter]) into cells, every cell validated before anything runs;
- trial: one trial, a `run_scenario` without files, as a row (errors and timeouts are rows);
- runner: the cluster (LocalCluster or --scheduler), the rows, trials.csv / summary.csv;
- stats: Wilson intervals, percentiles, the paired Wilcoxon test;
- report: summary.csv, paired.csv, report.md and its plots;
- encounters: writes the encounter campaigns of hil/scenarios/campaigns/;
- combine: the collision rate per method and the paired test pooled over several campaigns.
"""
