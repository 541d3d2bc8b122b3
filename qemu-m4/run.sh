#!/usr/bin/env bash
# Builds the Cortex-M4F firmware and runs it under QEMU (mps2-an386, with
# -icount shift=0 so instruction counts are exact), then prints its flash and
# RAM use. Exits non-zero if any golden output differs or a check fails.
set -euo pipefail
cd "$(dirname "$0")"
unset RUSTFLAGS   # it would replace .cargo/config.toml's -Tlink.x
cargo run --release "$@"
elf=target/thumbv7em-none-eabihf/release/qemu-m4
size -A "$elf" | awk '
  $1 == ".vector_table" || $1 == ".text" || $1 == ".rodata" { flash += $2 }
  $1 == ".data" { flash += $2; ram += $2 }
  $1 == ".bss" || $1 == ".uninit" { ram += $2 }
  END { printf "binary: flash %d bytes, static RAM %d bytes (plus stack)\n", flash, ram }'
