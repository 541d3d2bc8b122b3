#!/usr/bin/env bash
# Runs every fuzz target for SECONDS (default 30) on a working copy of its
# committed seed corpus; fails on the first crash (libFuzzer writes the input
# to fuzz/artifacts/<target>/). Needs cargo-fuzz and a nightly toolchain
# (.ci/run installs them). Usage: fuzz/run.sh [SECONDS] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")"
seconds=${1:-30}; shift || true
targets=("$@")
((${#targets[@]})) || targets=(blob_f32 blob_fixed ensemble novelty evaluate controller ngsim csv onnx signed)
unset RUSTFLAGS
cargo +nightly fuzz build -O
for t in "${targets[@]}"; do
  work=target/corpus-work/$t
  mkdir -p "$work"
  log=target/fuzz-$t.log
  if ! cargo +nightly fuzz run -O "$t" "$work" "corpus/$t" -- -max_total_time="$seconds" -rss_limit_mb=2048 >"$log" 2>&1; then
    tail -n 40 "$log" >&2
    echo "fuzz: $t crashed (input in fuzz/artifacts/$t/)" >&2
    exit 1
  fi
  runs=$(grep -oE "Done [0-9]+ runs in [0-9]+ second" "$log" | tail -n 1)
  echo "fuzz: $t: $runs(s), no crash"
done
