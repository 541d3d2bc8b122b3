#!/usr/bin/env bash
# The measurement behind the Ed25519 crate of the signed blobs: builds this
# firmware once per candidate crate (and once without, the flash baseline)
# for the Cortex-M4F and runs each under QEMU. Prints each build's figures
# and its flash (text + rodata + data, bytes). Not part of CI: the choice is
# made once and written down in docs/signed-blobs.md.
set -euo pipefail
cd "$(dirname "$0")"
unset RUSTFLAGS
for crate in none compact compact-opt-size dalek salty; do
  echo "== $crate"
  cargo run --release --quiet --features "$crate"
  size -A target/thumbv7em-none-eabihf/release/ed25519-choice | awk '
    $1 == ".vector_table" || $1 == ".text" || $1 == ".rodata" || $1 == ".data" { flash += $2 }
    END { printf "flash %d bytes\n", flash }'
done
