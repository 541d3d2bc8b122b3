#!/usr/bin/env python3
"""The synthetic study (paper Sec. V) over several seeds.

Reads the metrics.json of one `mdn-train study --seed S --out DIR` run per
seed and prints, per scenario, model and measure, the AUROC for the special
quadrant as median [min-max] over the seeds, and the paired differences the
docs compare (per seed, then median [range]). Standard library only:

    for s in 1 2 3 4 5; do mdn-train study --seed $s --quiet --out study-$s; done
    python3 scripts/synthetic_seeds.py study-1 study-2 study-3 study-4 study-5

Each argument is a study's output folder or its metrics.json; the committed
five seeds: python3 scripts/synthetic_seeds.py docs/study/seeds/metrics_seed*.json
"""

import json
import pathlib
import statistics
import sys

# (scenario, (model, measure), (model, measure)): A minus B, per seed.
PAIRS = [
    ("absence", ("MDN K=10", "explained"), ("MDN K=10", "unexplained")),
    ("absence", ("MDN K=10", "explained"), ("MDN K=1", "unexplained")),
    ("absence", ("MDN K=10", "explained"), ("MC dropout", "aleatoric")),
    ("absence", ("MDN K=10", "explained"), ("MC dropout", "epistemic")),
    ("absence", ("MDN K=10", "explained"), ("ensemble (M=5)", "epistemic")),
    ("absence", ("MDN K=10 novelty", "feature density"), ("ensemble (M=5)", "epistemic")),
    ("absence", ("MDN K=10 novelty", "coreset distance"), ("ensemble (M=5)", "epistemic")),
    ("absence", ("MDN K=10 novelty", "feature density (SN)"), ("ensemble (M=5)", "epistemic")),
    ("absence", ("MDN K=10 novelty", "feature density (SN)"), ("MDN K=10 novelty", "feature density")),
]


def cell(values):
    return f"{statistics.median(values):.3f} [{min(values):.3f}–{max(values):.3f}]"


def main():
    paths = [pathlib.Path(a) for a in sys.argv[1:]]
    if not paths:
        sys.exit(__doc__)
    runs, seeds = [], []
    for p in paths:
        f = p / "metrics.json" if p.is_dir() else p
        try:
            m = json.loads(f.read_text(encoding="utf-8"))
            runs.append({(x["scenario"], x["model"], x["measure"]): x["auroc"] for x in m["measures"]})
            seeds.append(m["config"]["seed"])
        except (OSError, ValueError, KeyError, TypeError) as e:
            sys.exit(f"{f}: {e}")
    keys = [k for k in runs[0] if all(k in r for r in runs)]
    print(f"Seeds {seeds}: AUROC of each measure for the special quadrant, median [min–max].\n")
    print("| scenario | model | measure | AUROC |\n|---|---|---|---|")
    for k in keys:
        print(f"| {k[0]} | {k[1]} | {k[2]} | {cell([r[k] for r in runs])} |")
    print("\nPaired AUROC differences (A − B, per seed), median [min–max], and the seeds where A > B:\n")
    print("| scenario | A | B | A − B | A > B in |\n|---|---|---|---|---|")
    for scenario, a, b in PAIRS:
        ka, kb = (scenario, *a), (scenario, *b)
        if ka not in keys or kb not in keys:
            continue
        d = [r[ka] - r[kb] for r in runs]
        wins = sum(x > 0 for x in d)
        print(f"| {scenario} | {' '.join(a)} | {' '.join(b)} | {cell(d)} | {wins} of {len(d)} |")


if __name__ == "__main__":
    try:
        main()
    except BrokenPipeError:
        sys.exit(0)
