#!/usr/bin/env bash
# The C firmware under QEMU: builds libualfd_capi.a (cargo rustc, profile `firmware`)
# and the C firmware (arm-none-eabi-gcc) for the hard- and the soft-float
# Cortex-M4 ABI, runs each on mps2-an386 (-icount shift=0: exact instruction
# counts) and fails if a golden vector, a replay tick or an error path
# differs, or if a C call's instructions or stack exceed the Rust
# firmware's for the same network, called through a reference as a library
# is, by more than 5 % (qemu-cortex-m/run.sh writes those figures: run it first;
# docs/c-api.md has them).
set -euo pipefail
cd "$(dirname "$0")/../.."
unset RUSTFLAGS
out=target/c-firmware
cargo run -q -p ualfd-test-vectors --features std --bin c-tables -- "$out/gen"
status=0
for target in thumbv7em-none-eabihf thumbv7em-none-eabi; do
  echo "== C firmware, $target"
  case $target in
    *eabihf) abi=(-mfloat-abi=hard -mfpu=fpv4-sp-d16) ;;
    *) abi=(-mfloat-abi=soft) ;;
  esac
  cargo rustc -q -p ualfd-capi --profile firmware --target "$target" --crate-type staticlib
  mkdir -p "$out/$target"
  elf="$out/$target/c-firmware.elf"
  arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb "${abi[@]}" -std=c99 -O2 -g \
    -Wall -Wextra -Werror -ffreestanding -ffunction-sections -fdata-sections -nostdlib \
    -I capi/include -I capi/c -I "$out/gen" -T capi/firmware/an386.ld -Wl,--gc-sections -Wl,-z,noexecstack \
    capi/firmware/startup.c capi/firmware/main.c capi/c/ualfd_checks.c capi/firmware/blobs.S \
    "target/$target/firmware/libualfd_capi.a" -lgcc -o "$elf"
  arm-none-eabi-size -A "$elf" | awk '
    $1 == ".vectors" || $1 == ".text" || $1 == ".rodata" || $1 == ".ARM.exidx" { flash += $2 }
    $1 == ".text" { text = $2 }
    $1 == ".data" { flash += $2; ram += $2 }
    $1 == ".bss" { ram += $2 }
    END { printf "c firmware: flash %d bytes (code %d), static RAM %d bytes (plus stack)\n", flash, text, ram }'
  timeout 300 qemu-system-arm -cpu cortex-m4 -machine mps2-an386 -nographic \
    -semihosting-config enable=on,target=native -icount shift=0 -kernel "$elf" 2>&1 | tee "$out/$target/run.log"

  # The C calls against the Rust firmware's own figures for the same networks.
  rust="qemu-cortex-m/target/$target/run.log"
  if [ ! -f "$rust" ]; then
    echo "no Rust firmware figures in $rust: run qemu-cortex-m/run.sh first" >&2
    exit 1
  fi
  pick() { sed -n "s/^$2\([0-9]*\).*/\1/p" "$1" | head -n 1; }
  compare() {
    local what=$1 c=$2 r=$3
    if [ -z "$c" ] || [ -z "$r" ]; then
      echo "c vs rust: $what: a figure is missing (C '$c', Rust '$r')" >&2
      status=1
      return
    fi
    awk -v w="$what" -v c="$c" -v r="$r" 'BEGIN {
      ratio = c / r
      printf "c vs rust: %s: C API %d, Rust %d (%+.2f %%)%s\n", w, c, r, (ratio - 1) * 100, (ratio > 1.05 ? "  ABOVE THE 5 % BOUND" : "")
      exit (ratio > 1.05) }' || status=1
  }
  log="$out/$target/run.log"
  # The Rust firmware's calls through a reference to the network, as a
  # library sees a network loaded at run time (qemu-cortex-m's "by reference").
  compare "f32 evaluate, instructions" "$(pick "$log" 'c evaluate: median ')" \
    "$(pick "$rust" 'by reference: inference median ')"
  compare "f32 evaluate, stack bytes" "$(pick "$log" 'c evaluate stack: ')" \
    "$(sed -n 's/^by reference: inference median [0-9]* instructions, stack \([0-9]*\).*/\1/p' "$rust")"
  compare "fixed evaluate, instructions" "$(pick "$log" 'c qevaluate: median ')" \
    "$(pick "$rust" 'by reference: fixed inference median ')"
  compare "fixed evaluate, stack bytes" "$(pick "$log" 'c qevaluate stack: ')" \
    "$(sed -n 's/^by reference: fixed inference median [0-9]* instructions, stack \([0-9]*\).*/\1/p' "$rust")"
  grep -q '^c firmware: PASS' "$log" || status=1
done
exit $status
