"""The package's overhead over the msenv CLI (a benchmark, not a test).

    MSENV_BIN=target/release/msenv python crates/msenv-py/bench/overhead.py [PANORAMA]

1. A default bake (both layouts, written to disk) from Python against
   `msenv bake` on the same panorama: medians of alternating runs. Target:
   Python within 5 % of the CLI.
2. `Map.sample` of 10^6 random queries (volume and cube), against
   `msenv probe MAP --queries` on the same rows (which parses and prints
   CSV, so it measures the CLI's whole path, not its sampler alone).
   Target: ≥ 20 M queries/s on 2 cores.
"""

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import msenv

REPO = Path(__file__).resolve().parents[3]


def timed(f, n):
    ts = []
    for _ in range(n):
        t = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t)
    return ts


def main():
    bin_ = os.environ.get("MSENV_BIN")
    if not bin_:
        sys.exit("set MSENV_BIN to the msenv CLI (cargo build --release -p msenv-cli)")
    pano = Path(sys.argv[1]) if len(sys.argv) > 1 else REPO.parent / "shared" / "data" / "env" / "sunset.hdr"
    runs = int(os.environ.get("RUNS", "3"))
    env = {**os.environ, "MSENV_NO_PROGRESS": "1"}
    print(f"msenv {msenv.__version__}, {os.cpu_count()} cores, panorama {pano}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cli_t, py_t = [], []
        for _ in range(runs):  # alternate, so drift hits both alike
            t = time.perf_counter()
            subprocess.run([bin_, "bake", str(pano), "-o", str(tmp / "cli")], check=True, env=env, capture_output=True)
            cli_t.append(time.perf_counter() - t)
            t = time.perf_counter()
            msenv.bake(pano, out=tmp / "py")
            py_t.append(time.perf_counter() - t)
        for layout in ("cube", "volume"):
            same = (tmp / f"cli.{layout}.ktx2").read_bytes() == (tmp / f"py.{layout}.ktx2").read_bytes()
            print(f"  {layout} file identical to the CLI's: {same}")
        c, p = statistics.median(cli_t), statistics.median(py_t)
        print(f"bake (both layouts, defaults, files written): CLI {c:.3f} s (runs {', '.join(f'{x:.3f}' for x in cli_t)}), "
              f"Python {p:.3f} s (runs {', '.join(f'{x:.3f}' for x in py_t)}): Python/CLI = {p / c:.3f}")

        n = 1_000_000
        rng = np.random.default_rng(1)
        d = rng.normal(size=(n, 3))
        s = np.exp(rng.uniform(0.0, np.log(2048.0), size=n))
        q = tmp / "q.csv"
        np.savetxt(q, np.column_stack([d, s]), delimiter=",", fmt="%.17g")
        for layout in ("volume", "cube"):
            m = msenv.open(tmp / f"py.{layout}.ktx2")
            m.sample(d[:1000], s[:1000])
            ts = timed(lambda: m.sample(d, s), 5)
            d32, s32 = d.astype(np.float32), s.astype(np.float32)
            ts32 = timed(lambda: m.sample(d32, s32), 5)
            t = time.perf_counter()
            subprocess.run([bin_, "probe", str(tmp / f"py.{layout}.ktx2"), "--queries", str(q), "--out", str(tmp / "o.csv")],
                           check=True, env=env, capture_output=True)
            tc = time.perf_counter() - t
            print(f"sample {layout} {m.size}: 10^6 queries in {min(ts) * 1e3:.1f} ms (median {statistics.median(ts) * 1e3:.1f}) = "
                  f"{n / min(ts) / 1e6:.1f} M/s from float64, {n / min(ts32) / 1e6:.1f} M/s from float32; "
                  f"`msenv probe --queries` (CSV in and out) {tc:.2f} s = {n / tc / 1e6:.2f} M/s")


if __name__ == "__main__":
    main()
