#!/usr/bin/env python3
"""Which ego-caused collisions the shift adds at all, from the shift study's
committed per-seed files: for each training seed and regime, the ungated
MDN (K = 10)'s ego-caused collision rate with its 95 % Wilson interval, and
its difference from the same seed's training-regime rate with a 95 %
Newcombe interval (the regimes have different starts, so the difference is
unpaired). Standard library only:

    python3 scripts/shift_caused.py docs/driving/shift/shift_seed*.json
"""

import json
import math
import statistics
import sys

POLICY = "MDN (K=10)"


def wilson(k, n, z=1.96):
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return c - h, c + h


def newcombe(k1, n1, k0, n0):
    """Difference p1 - p0 and its 95 % interval (Newcombe's hybrid score)."""
    p1, p0 = k1 / n1, k0 / n0
    (l1, u1), (l0, u0) = wilson(k1, n1), wilson(k0, n0)
    d = p1 - p0
    return d, d - math.sqrt((p1 - l1) ** 2 + (u0 - p0) ** 2), d + math.sqrt((u1 - p1) ** 2 + (p0 - l0) ** 2)


def ego(regime):
    p = next(x for x in regime["policies"] if x["policy"] == POLICY)
    return round(p["ego_caused_pct"] * p["episodes"] / 100), p["episodes"]


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    rows = {}
    for path in sys.argv[1:]:
        try:
            d = json.load(open(path, encoding="utf-8"))
            regimes = {r["name"]: r for r in d["regimes"]}
            k0, n0 = ego(regimes["train"])
        except (OSError, ValueError, KeyError, StopIteration) as e:
            sys.exit(f"{path}: {e}")
        for name, r in regimes.items():
            k, n = ego(r)
            rows.setdefault(name, []).append((d["seed"], k, n, newcombe(k, n, k0, n0)))
    print(f"{POLICY}, ungated: ego-caused collisions [%] per seed (95 % Wilson), and minus the training regime's")
    print("(95 % Newcombe, unpaired); the last column counts the seeds whose interval excludes 0.\n")
    print("| regime | per seed: rate (interval) | median difference | above / below 0 |\n|---|---|---|---|")
    for name, v in rows.items():
        cells = ", ".join(f"{100 * k / n:.1f} ({100 * wilson(k, n)[0]:.1f}–{100 * wilson(k, n)[1]:.1f})" for _, k, n, _ in v)
        if name == "train":
            print(f"| {name} | {cells} | – | – |")
            continue
        diffs = [dd for *_, dd in v]
        above = sum(lo > 0 for _, lo, _ in diffs)
        below = sum(hi < 0 for _, _, hi in diffs)
        med = statistics.median(100 * d for d, _, _ in diffs)
        print(f"| {name} | {cells} | {med:+.1f} | {above} / {below} of {len(v)} |")


if __name__ == "__main__":
    try:
        main()
    except BrokenPipeError:
        sys.exit(0)
