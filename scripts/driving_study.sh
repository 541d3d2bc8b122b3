#!/usr/bin/env bash
# Regenerates every committed result of the driving study, in order, with the
# progress bars of each step: the headline study of both policy families on
# their frozen test seeds, the development-set reports of the shipped blobs,
# the variance gate's operating curve and the distribution-shift study over
# the paper family's five test training seeds; then checks the study's
# tables against its per-episode files. About three hours on a 2-core
# machine (times per step in docs/driving/README.md).
#
#   scripts/driving_study.sh          # writes into docs/driving/
set -euo pipefail
cd "$(dirname "$0")/.."
run() { echo "== $*" >&2; cargo run --release -q -p ualfd-studies -- "$@"; }
run study --out docs/driving/study
run study --family speed --out docs/driving/speed/study
run eval --traffic all --replay both --out docs/driving
run eval --models models/speed --traffic all --replay both --out docs/driving/speed
run sweep --training-seeds 101,102,103,104,105 --seed 2026121801 --out docs/driving/sweep
run shift --training-seeds 101,102,103,104,105 --seed 2026121801 --out docs/driving/shift
for d in docs/driving/study docs/driving/speed/study; do
  python3 scripts/driving_study.py "$d/episodes.jsonl.gz" --check > /dev/null
done
echo "driving study regenerated" >&2
