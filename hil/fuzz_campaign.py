"""Run every libFuzzer harness for a time budget and report (``make fuzz FUZZ_S=N``).

    python -m hil.fuzz_campaign --seconds 60 [--runs N] [--parallel 2] [--out build/fuzz]
                                [--harness host camera imu ms5837]

``--runs N`` ends each harness after N executions (``-runs``), ``--seconds`` is then its
cap; ``--parallel K`` runs K harnesses at once (one per core); a progress line per harness
every 60 s on long runs.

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
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

from hil import fuzz_build

ROOT = fuzz_build.ROOT
ARTIFACTS = ("crash-", "leak-", "timeout-", "oom-", "slow-unit-")


@dataclass
class HarnessResult:
    harness: str
    seconds: float          #: budget given
    wall_s: float           #: how long it ran
    runs: int               #: executions asked for (0: the time budget only)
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


PROGRESS_S = 60.0
#: the longest input (libFuzzer's -max_len): its default grows inputs to 4 KB, and an input's
#: cost is its bytes and its simulated time; 512 B hold a 10-item upload, a parameter session,
#: 10 camera frames or 45 IMU packets
MAX_LEN = 512


def run_harness(name: str, seconds: float, out: Path, extra: list[str] | None = None, runs: int = 0,
                progress=None) -> HarnessResult:
    exe = fuzz_build.build(name)
    corpus = out / "corpus" / name
    _seed(corpus, name)
    crashes = out / "crashes" / name
    crashes.mkdir(parents=True, exist_ok=True)
    before = {p.name for p in crashes.iterdir()}
    cmd = [str(exe), f"-max_total_time={int(seconds)}", "-print_final_stats=1", "-timeout=20", f"-max_len={MAX_LEN}",
           "-rss_limit_mb=2048", f"-artifact_prefix={crashes}/", *([f"-runs={runs}"] if runs else []),
           *(extra or []), str(corpus)]
    log = out / f"{name}.log"
    t0 = time.monotonic()
    with open(log, "w") as err:
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err, text=True)
        while True:
            try:
                proc.wait(timeout=PROGRESS_S)
                break
            except subprocess.TimeoutExpired:
                if time.monotonic() - t0 > seconds + 300:
                    proc.kill()
                    proc.wait()
                    break
                if progress:
                    progress(name, time.monotonic() - t0, _last_status(log))
    wall = time.monotonic() - t0
    text = log.read_text(errors="replace")
    stats = parse_log(text)
    new = sorted(p.name for p in crashes.iterdir() if p.name not in before and p.name.startswith(ARTIFACTS))
    return HarnessResult(harness=name, seconds=seconds, wall_s=round(wall, 1), runs=runs,
                         executions=stats["executions"], exec_per_s=stats["executions"] / wall if wall else 0.0,
                         cov=stats["cov"], ft=stats["ft"], corpus=stats["corpus"], crashes=new,
                         exit_code=proc.returncode)


def _last_status(log: Path) -> str:
    """libFuzzer's last status line (#N ... cov: ... exec/s: ...), for the progress."""
    try:
        with open(log, "rb") as f:
            f.seek(max(0, f.seek(0, 2) - 4096))
            tail = f.read().decode(errors="replace").splitlines()
    except OSError:
        return ""
    for line in reversed(tail):
        if line.startswith("#") and "cov:" in line:
            return line.strip()
    return ""


def _print_progress(name: str, elapsed: float, status: str) -> None:
    print(f"fuzz {name}: {elapsed / 60:.1f} min {status}", flush=True)


def run(seconds: float, out: Path, harnesses=None, runs: int = 0, parallel: int = 1,
        progress=_print_progress) -> list[HarnessResult]:
    out.mkdir(parents=True, exist_ok=True)
    names = list(harnesses or fuzz_build.HARNESSES)
    for h in names:  # build and seed first, one at a time (the seeds run the native build,
        fuzz_build.build(h)  # one robot per process)
        _seed(out / "corpus" / h, h)
    lock = threading.Lock()

    def one(h: str) -> HarnessResult:
        r = run_harness(h, seconds, out, runs=runs, progress=progress)
        with lock:
            print(summary([r]).splitlines()[1], flush=True)
        return r

    with ThreadPoolExecutor(max_workers=max(1, parallel)) as pool:
        results = list(pool.map(one, names))
    (out / "report.json").write_text(json.dumps([asdict(r) for r in results], indent=2))
    (out / "report.txt").write_text(summary(results) + "\n")
    return results


def summary(results: list[HarnessResult]) -> str:
    lines = [f"{'harness':8} {'wall s':>7} {'executions':>11} {'exec/s':>7} {'cov':>5} {'ft':>6} "
             f"{'corpus':>6} crashes"]
    for r in results:
        lines.append(f"{r.harness:8} {r.wall_s:7.0f} {r.executions:11d} {r.exec_per_s:7.0f} {r.cov:5d} "
                     f"{r.ft:6d} {r.corpus:6d} {len(r.crashes)}" + (f" {r.crashes}" if r.crashes else ""))
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "fuzz")
    ap.add_argument("--runs", type=int, default=0, help="end each harness after this many executions")
    ap.add_argument("--parallel", type=int, default=1, help="harnesses at once")
    ap.add_argument("--harness", nargs="*", choices=list(fuzz_build.HARNESSES))
    a = ap.parse_args(argv)
    if a.seconds <= 0 or a.runs < 0 or a.parallel < 1:
        ap.error("--seconds must be > 0, --runs >= 0, --parallel >= 1")
    try:
        results = run(a.seconds, a.out, a.harness, runs=a.runs, parallel=a.parallel)
    except fuzz_build.FuzzBuildError as e:
        print(f"fuzz: {e}", file=sys.stderr)
        return 1
    print(summary(results))
    print(f"(written to {a.out / 'report.txt'})")
    return 0 if all(r.ok for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
