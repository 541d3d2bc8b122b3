#!/usr/bin/env python3
"""Throughput of the ualfd package against `mdn-train predict`, and the wall
time of `mdn-train import`, measured in one run on this machine.

Rows: N rows of the shipped driving MDN's 7 inputs (models/mdn_k10.blob),
the same float32 values for both sides. Per round (interleaved, default 5):
ualfd's `Network.evaluate` on the numpy array (rows per second of the call),
and `mdn-train predict` on the same rows as CSV to /dev/null (rows per
second of the whole command, process start, CSV parsing and writing
included, and the rate it reports itself). Import: `mdn-train import` of
the committed PyTorch fixture, the command's wall time and its own figure.
Prints the rounds, the medians and the median of the per-round ratios.

    python/run.sh                      # builds the venv with ualfd
    cargo build --release -p mdn-train
    target/python-venv/bin/python python/benches/throughput.py [--rows 20000] [--rounds 5]
"""

import argparse
import re
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import ualfd

ROOT = Path(__file__).resolve().parents[2]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rows", type=int, default=20000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--mdn-train", default=str(ROOT / "target" / "release" / "mdn-train"))
    a = ap.parse_args()
    blob = ROOT / "models" / "mdn_k10.blob"
    net = ualfd.Network.load(blob)
    x = np.random.default_rng(1).normal(0.0, 3.0, size=(a.rows, net.inputs)).astype(np.float32)
    tmp = Path(tempfile.mkdtemp())
    data = tmp / "x.csv"
    with open(data, "w") as f:
        f.write(",".join(f"x{i}" for i in range(net.inputs)) + "\n")
        for r in x:
            f.write(",".join(np.format_float_positional(v, unique=True) for v in r) + "\n")
    fixture = ROOT / "trainer" / "tests" / "onnx" / "mdn_batch_opset17.onnx"
    py, cli, cli_own, ratios, imp, imp_own = [], [], [], [], [], []
    for r in range(a.rounds):
        t = time.perf_counter()
        net.evaluate(x)
        py.append(a.rows / (time.perf_counter() - t))
        t = time.perf_counter()
        done = subprocess.run([a.mdn_train, "predict", str(blob), "--data", str(data), "--out", "/dev/null"],
                              capture_output=True, text=True, check=True)
        cli.append(a.rows / (time.perf_counter() - t))
        cli_own.append(float(re.search(r"\((\d+) rows/s\)", done.stderr).group(1)))
        ratios.append(py[-1] / cli[-1])
        t = time.perf_counter()
        done = subprocess.run([a.mdn_train, "import", str(fixture), "--out", str(tmp / "m.blob")],
                              capture_output=True, text=True, check=True)
        imp.append(1e3 * (time.perf_counter() - t))
        imp_own.append(float(re.search(r"in ([\d.]+) ms", done.stdout).group(1)))
        print(f"round {r + 1}: ualfd {py[-1]:.0f} rows/s, mdn-train predict {cli[-1]:.0f} rows/s "
              f"({cli_own[-1]:.0f} by its own count), ratio {ratios[-1]:.2f}; import {imp[-1]:.1f} ms "
              f"({imp_own[-1]:.1f} ms by its own count)")
    med = statistics.median
    print(f"medians over {a.rounds} rounds, {a.rows} rows of {blob.name}: ualfd {med(py):.0f} rows/s, "
          f"mdn-train predict {med(cli):.0f} rows/s ({med(cli_own):.0f} by its own count); "
          f"ualfd / predict per round {med(ratios):.2f} (range {min(ratios):.2f}-{max(ratios):.2f}); "
          f"mdn-train import of {fixture.name}: {med(imp):.1f} ms wall, {med(imp_own):.2f} ms by its own count")


if __name__ == "__main__":
    main()
