#!/usr/bin/env bash
# Link-time panic-freedom check of mdn-core, the controller tick and the C API (see src/main.rs): the normal
# build must link; the negative control (one reachable panic) must not.
set -euo pipefail
cd "$(dirname "$0")"
unset RUSTFLAGS   # it would replace .cargo/config.toml's -Tlink.x
cargo build --release --quiet
echo "panic-check: mdn-core's public load and evaluate functions, ensemble blob and novelty signals, Controller::tick (f32, fixed point, with a novelty signal), QController::tick and tick_input (integer) and every function of the C API but the two signed loaders (docs/signed-blobs.md) link without any reachable panic"
if cargo build --release --quiet --features negative-control 2>/tmp/panic-check-negative.log; then
  echo "panic-check: the negative control linked although it can panic: the check is broken" >&2
  exit 1
fi
grep -q "mdn_core_reached_a_panic" /tmp/panic-check-negative.log
echo "panic-check: (negative control) a reachable panic fails the link, as it must"
