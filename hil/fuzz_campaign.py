"""Run every libFuzzer harness for a time budget and report (``make fuzz FUZZ_S=N``).

    python -m hil.fuzz_campaign --seconds 60 [--out build/fuzz] [--harness host camera imu]

Per harness: build it (hil.fuzz_build), seed its corpus from recorded traffic when the
corpus is empty (tools/fuzz_seeds.py), run ``-max_total_time=N`` on it, and count
executions, libFuzzer's coverage (``cov``: edges, ``ft``: features), corpus size and
crashes (artifacts ``crash-*``, ``leak-*``, ``timeout-*``, ``oom-*`` under
``<out>/crashes/<harness>/``). ``<out>/report.json`` and ``<out>/report.txt`` hold the
figures. A crash input belongs under tests/fuzz/regressions/<harness>/ once understood.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from hil import fuzz_build

ROOT = fuzz_build.ROOT
ARTIFACTS = ("crash-", "leak-", "timeout-", "oom-", "slow-unit-")


@dataclass
class HarnessResult:
    harness: str
    seconds: float          #: budget given
    executions: int         #: libFuzzer's number_of_executed_units
    exec_per_s: float
    cov: int                #: covered edges (libFuzzer's cov) at the end
    ft: int                 #: features (ft) at the end
    corpus: int             #: inputs in the corpus at the end
    crashes: list[str]      #: artifact files this run wrote
    exit_code: int

    @property
    def ok(self) -> bool:
        return not self.crashes and self.exit_code == 0


def _seed(corpus: Path, name: str) -> None:
    if corpus.is_dir() and any(corpus.iterdir()):
        return
    sys.path.insert(0, str(ROOT / "tools"))
    import fuzz_seeds  # noqa: WPS433 (a tool module, imported on demand)
    fuzz_seeds.write(corpus.parent)


def parse_log(text: str) -> dict:
    """Executions, cov, ft and corpus size from libFuzzer's output (-print_final_stats=1)."""
    out = {"executions": 0, "cov": 0, "ft": 0, "corpus": 0}
    m = re.findall(r"stat::number_of_executed_units:\s*(\d+)", text)
    if m:
        out["executions"] = int(m[-1])
    for line in text.splitlines():
        c = re.search(r"\bcov: (\d+) ft: (\d+) corp: (\d+)", line)
        if c:
            out["cov"], out["ft"], out["corpus"] = int(c[1]), int(c[2]), int(c[3])
    return out


def run_harness(name: str, seconds: float, out: Path, extra: list[str] | None = None) -> HarnessResult:
    exe = fuzz_build.build(name)
    corpus = out / "corpus" / name
    _seed(corpus, name)
    crashes = out / "crashes" / name
    crashes.mkdir(parents=True, exist_ok=True)
    before = {p.name for p in crashes.iterdir()}
    cmd = [str(exe), f"-max_total_time={int(seconds)}", "-print_final_stats=1", "-timeout=20",
           "-rss_limit_mb=2048", f"-artifact_prefix={crashes}/", *(extra or []), str(corpus)]
    t0 = time.monotonic()
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=seconds + 300)
    wall = time.monotonic() - t0
    (out / f"{name}.log").write_text(res.stderr)
    stats = parse_log(res.stderr)
    new = sorted(p.name for p in crashes.iterdir() if p.name not in before and p.name.startswith(ARTIFACTS))
    return HarnessResult(harness=name, seconds=seconds, executions=stats["executions"],
                         exec_per_s=stats["executions"] / wall if wall else 0.0, cov=stats["cov"],
                         ft=stats["ft"], corpus=stats["corpus"], crashes=new, exit_code=res.returncode)


def run(seconds: float, out: Path, harnesses=None) -> list[HarnessResult]:
    out.mkdir(parents=True, exist_ok=True)
    results = [run_harness(h, seconds, out) for h in (harnesses or fuzz_build.HARNESSES)]
    (out / "report.json").write_text(json.dumps([asdict(r) for r in results], indent=2))
    (out / "report.txt").write_text(summary(results) + "\n")
    return results


def summary(results: list[HarnessResult]) -> str:
    lines = [f"{'harness':8} {'seconds':>7} {'executions':>11} {'exec/s':>7} {'cov':>5} {'ft':>6} "
             f"{'corpus':>6} crashes"]
    for r in results:
        lines.append(f"{r.harness:8} {r.seconds:7.0f} {r.executions:11d} {r.exec_per_s:7.0f} {r.cov:5d} "
                     f"{r.ft:6d} {r.corpus:6d} {len(r.crashes)}" + (f" {r.crashes}" if r.crashes else ""))
    lines.append("(d) MS5837 answers over TWI: no harness yet, the TWI HAL is not on this branch")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "fuzz")
    ap.add_argument("--harness", nargs="*", choices=list(fuzz_build.HARNESSES))
    a = ap.parse_args(argv)
    try:
        results = run(a.seconds, a.out, a.harness)
    except fuzz_build.FuzzBuildError as e:
        print(f"fuzz: {e}", file=sys.stderr)
        return 1
    print(summary(results))
    print(f"(written to {a.out / 'report.txt'})")
    return 0 if all(r.ok for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
