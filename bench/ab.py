#!/usr/bin/env python3
"""Side-by-side speed of two fluctus binaries on the two reference runs.

    python3 bench/ab.py OLD_BINARY NEW_BINARY [--runs 5] [--threads 2] [--only dpd|sdpd]

The runs alternate (old, new, old, new, ...) so that slow drifts of a noisy
machine fall on both binaries alike.  Each run reads `particle_steps_per_second`
from its `summary.json`; the report gives every value, the medians and the ratio
new/old of the medians, and the ratio of the medians of the pairwise ratios
(each pair of consecutive runs measured within seconds of each other).

Reference runs (issue 12's acceptance): DPD, N = 24 000 (L = 20, rho = 3),
dt = 0.04, 600 steps; SDPD, N = 4096 (L = 16, rho = 1), 300 steps.  Neither
writes thermo or trajectory during the timed part.
"""

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

RUNS = {
    "dpd": [
        "cases/dpd-equilibrium.toml",
        "--set", "system.box=[20,20,20]",
        "--set", "integrator.dt=0.04",
        "--set", "integrator.steps=600",
        "--set", "integrator.equilibration=0",
        "--set", "output.thermo_every=0",
    ],
    "sdpd": [
        "cases/sdpd-equilibrium.toml",
        "--set", "system.box=[16,16,16]",
        "--set", "integrator.steps=300",
        "--set", "integrator.equilibration=0",
        "--set", "output.thermo_every=0",
    ],
}


def one_run(binary, args, threads, work):
    out = Path(tempfile.mkdtemp(dir=work))
    cmd = [binary, "run", *args, "--threads", str(threads), "--out", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({done.returncode}):\n{done.stderr}")
    summary = json.loads((out / "summary.json").read_text())
    return summary["particle_steps_per_second"], summary.get("particles")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old")
    parser.add_argument("new")
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--only", choices=sorted(RUNS))
    opts = parser.parse_args()
    names = [opts.only] if opts.only else sorted(RUNS)
    with tempfile.TemporaryDirectory() as work:
        for name in names:
            old, new = [], []
            n = None
            for _ in range(opts.runs):
                rate, n = one_run(opts.old, RUNS[name], opts.threads, work)
                old.append(rate)
                rate, _ = one_run(opts.new, RUNS[name], opts.threads, work)
                new.append(rate)
            pair = [b / a for a, b in zip(old, new)]
            mo, mn = statistics.median(old), statistics.median(new)
            print(f"{name}: N = {n}, {opts.threads} threads, {opts.runs} runs each")
            print("  old  " + " ".join(f"{x / 1e6:.3f}" for x in old) + f"  median {mo / 1e6:.3f} M/s")
            print("  new  " + " ".join(f"{x / 1e6:.3f}" for x in new) + f"  median {mn / 1e6:.3f} M/s")
            print(f"  new/old of medians {mn / mo:.4f}; median of pairwise ratios {statistics.median(pair):.4f}")
            sys.stdout.flush()


if __name__ == "__main__":
    main()
