#!/usr/bin/env bash
# Builds the Cortex-M4 firmware twice — hard-float (thumbv7em-none-eabihf) and
# soft-float (thumbv7em-none-eabi) — and runs each under QEMU (mps2-an386,
# -icount shift=0 so instruction counts are exact), each with its MC-dropout
# firmware (src/bin/mc.rs), then the Cortex-M0 one
# (src/bin/m0.rs, thumbv6m-none-eabi) on QEMU's microbit; prints flash and RAM
# use and checks that the fixed-point inference and the integer controller
# tick call no floating-point routine. Exits non-zero if any golden output differs or a check fails.
set -euo pipefail
cd "$(dirname "$0")"
unset RUSTFLAGS   # it would replace .cargo/config.toml's -Tlink.x
sizes() {
  size -A "$1" | awk '
    $1 == ".vector_table" || $1 == ".text" || $1 == ".rodata" { flash += $2 }
    $1 == ".data" { flash += $2; ram += $2 }
    $1 == ".bss" || $1 == ".uninit" { ram += $2 }
    END { printf "binary: flash %d bytes, static RAM %d bytes (plus stack)\n", flash, ram }'
}
for target in thumbv7em-none-eabihf thumbv7em-none-eabi; do
  echo "== $target"
  # The log keeps this build's figures for capi/firmware/run.sh's comparison.
  mkdir -p "target/$target"
  cargo run --release --target "$target" "$@" | tee "target/$target/run.log"
  sizes "target/$target/release/m4"
  echo "== $target: MC dropout (src/bin/mc.rs)"
  cargo run --release --bin mc --target "$target" | tee "target/$target/mc.log"
  sizes "target/$target/release/mc"
done
echo "== thumbv6m-none-eabi (Cortex-M0): the fixed-point golden network alone"
mkdir -p target/thumbv6m-none-eabi
cargo run --release --bin m0 --target thumbv6m-none-eabi | tee target/thumbv6m-none-eabi/run.log
sizes target/thumbv6m-none-eabi/release/m0
./check-no-float.sh target/thumbv7em-none-eabi/release/m4 infer_fixed
# The whole integer controller tick, network included.
./check-no-float.sh target/thumbv7em-none-eabi/release/m4 integer_tick
# The integer novelty signals.
./check-no-float.sh target/thumbv7em-none-eabi/release/m4 qcoreset_distance
./check-no-float.sh target/thumbv7em-none-eabi/release/m4 qdensity_score
# The check must be able to fail: the f32 inference does call soft-float routines.
if ./check-no-float.sh target/thumbv7em-none-eabi/release/m4 infer >/dev/null 2>&1; then
  echo "check-no-float found no float routine in the f32 inference: the check is broken" >&2
  exit 1
fi
echo "check-no-float: (negative control) the f32 inference does call soft-float routines, as it must"
