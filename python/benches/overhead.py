"""The Python package's overhead over the CLI on the same work.

    python python/benches/overhead.py [--repeat N] [--backend NAME]

Times `trilimb.simulate("exp2", backend=…)` in this process and the CLI's
`trilimb simulate exp2 --backend … --json` (process start, the runs, the
JSON on stdout) alternately, N times each, and prints the medians and their
ratio. The runs are the same code on both sides; what differs is the
wrapping: numpy arrays and dicts here, printing JSON there.
"""

import argparse
import os
import statistics
import subprocess
import time
from pathlib import Path

import trilimb

REPO = Path(__file__).resolve().parents[2]
CLI = Path(os.environ.get("TRILIMB_CLI", REPO / "target" / "release" / "trilimb"))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=7)
    p.add_argument("--backend", default="all")
    p.add_argument("--scenario", default="exp2")
    a = p.parse_args()
    if not CLI.is_file():
        raise SystemExit(f"{CLI} is missing: run `cargo build --release` first")
    py, cli = [], []
    for _ in range(a.repeat):
        t = time.perf_counter()
        sim = trilimb.simulate(a.scenario, backend=a.backend)
        py.append(time.perf_counter() - t)
        t = time.perf_counter()
        subprocess.run(
            [str(CLI), "simulate", a.scenario, "--backend", a.backend, "--json"],
            check=True,
            stdout=subprocess.DEVNULL,
        )
        cli.append(time.perf_counter() - t)
    mp, mc = statistics.median(py), statistics.median(cli)
    print(f"{a.scenario} on {a.backend}: {len(sim)} runs, {a.repeat} repeats")
    print(f"  python simulate  median {mp:.4f} s  (min {min(py):.4f}, max {max(py):.4f})")
    print(f"  cli simulate     median {mc:.4f} s  (min {min(cli):.4f}, max {max(cli):.4f})")
    print(f"  python / cli     {mp / mc:.3f}")


if __name__ == "__main__":
    main()
