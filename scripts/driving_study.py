#!/usr/bin/env python3
"""Recompute the driving study's tables from its per-episode file.

Reads episodes.jsonl.gz (written by `driving-study study`), and prints per run
and policy the collision and ego-caused rates (mean over the training seeds)
with Wilson 95 % intervals, and the exact McNemar test of each pair the study compares (read from
study.json beside it) per seed. With --check it also compares the counts with
study.json and exits 1 on any difference. Standard library only:

    python3 scripts/driving_study.py docs/driving/study/episodes.jsonl.gz --check
"""

import argparse
import collections
import gzip
import json
import math
import pathlib
import sys

Z_95 = 1.959963984540054
def wilson(k, n):
    """95 % Wilson interval of k events in n trials."""
    if n == 0:
        return (0.0, 1.0)
    p, z2 = k / n, Z_95 * Z_95
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = Z_95 / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    return (0.0 if k == 0 else max(0.0, centre - half), 1.0 if k == n else min(1.0, centre + half))


def mcnemar(b, c):
    """Two-sided exact McNemar p-value."""
    n = b + c
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(min(b, c) + 1)) / 2 ** n
    return min(1.0, 2 * tail)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("episodes", type=pathlib.Path, help="episodes.jsonl.gz of a study")
    ap.add_argument("--check", action="store_true", help="compare the counts with study.json beside it")
    args = ap.parse_args()
    try:
        with gzip.open(args.episodes, "rt", encoding="utf-8") as f:
            lines = [json.loads(l) for l in f]
    except (OSError, ValueError) as e:
        sys.exit(f"{args.episodes}: {e}")
    summary = args.episodes.parent / "study.json"
    try:
        study = json.loads(summary.read_text(encoding="utf-8"))
        comparisons = [tuple(pair) for pair in study["comparisons"]]
    except (OSError, ValueError, KeyError, TypeError) as e:
        sys.exit(f"{summary}: {e!r}")
    # (run, policy, seed) -> {start key: episode}
    cells = collections.defaultdict(dict)
    for e in lines:
        key = (e["recording"], e["vehicle"], e["frame"])
        cell = cells[(e["run"], e["policy"], e["seed"])]
        if key in cell:
            sys.exit(f"{args.episodes}: start {key} twice for {e['run']}, {e['policy']}, seed {e['seed']}")
        cell[key] = e
    runs = list(dict.fromkeys(r for r, _, _ in cells))
    policies = list(dict.fromkeys(p for _, p, _ in cells))
    seeds = sorted({s for _, _, s in cells})
    counts = {}
    for run in runs:
        print(f"\n## {run}\n")
        print("| policy | collisions [%] (Wilson 95 %) | caused by the ego [%] (Wilson 95 %) |")
        print("|---|---|---|")
        for p in policies:
            per = [cells[(run, p, s)] for s in seeds]
            n = len(per[0])
            col = [sum(e["outcome"] == "collision" for e in c.values()) for c in per]
            ego = [sum(e["blame"] == "Ego" for e in c.values()) for c in per]
            done = [sum(e["outcome"] == "goal" for e in c.values()) for c in per]
            counts[(run, p)] = (col, ego, done)
            cells_txt = []
            for k in (col, ego):
                mean = sum(k) / len(k)
                lo, hi = wilson(round(mean), n)
                cells_txt.append(f"{100 * mean / n:.1f} ({100 * lo:.1f}–{100 * hi:.1f})")
            print(f"| {p} | {' | '.join(cells_txt)} |")
        print("\n| A vs B | per seed: only A collided / only B / McNemar p |\n|---|---|")
        for a, b in comparisons:
            if (run, a, seeds[0]) not in cells or (run, b, seeds[0]) not in cells:
                continue
            out = []
            for s in seeds:
                ca, cb = cells[(run, a, s)], cells[(run, b, s)]
                if ca.keys() != cb.keys():
                    sys.exit(f"{run}: {a} and {b} drove other starts in seed {s}")
                only_a = sum(ca[k]["outcome"] == "collision" and cb[k]["outcome"] != "collision" for k in ca)
                only_b = sum(ca[k]["outcome"] != "collision" and cb[k]["outcome"] == "collision" for k in ca)
                out.append(f"{only_a}/{only_b}/{mcnemar(only_a, only_b):.3f}")
            print(f"| {a} vs {b} | {', '.join(out)} |")
    if args.check:
        bad = 0
        for r in study["runs"]:
            for p in r["policies"]:
                want = (p["collisions"], p["ego_caused"], p["completed"])
                got = tuple(list(x) for x in counts.get((r["run"], p["policy"]), ([], [], [])))
                if list(map(list, want)) != list(got):
                    print(f"differs: {r['run']}, {p['policy']}: study.json {want}, episodes {got}", file=sys.stderr)
                    bad += 1
        if bad:
            sys.exit(1)
        print(f"\nchecked: {len(lines)} episodes agree with study.json", file=sys.stderr)


if __name__ == "__main__":
    try:
        main()
    except BrokenPipeError:
        sys.exit(0)
