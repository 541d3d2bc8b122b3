#!/usr/bin/env bash
# Builds the Cortex-M4F firmware and runs it under QEMU (mps2-an386).
# Exits non-zero if any golden output differs or a check fails.
set -euo pipefail
cd "$(dirname "$0")"
unset RUSTFLAGS   # it would replace .cargo/config.toml's -Tlink.x
cargo run --release "$@"
