#!/usr/bin/env bash
# The static worst-case stack bound (docs/stack-bound.md): for every entry
# point of the C API (the controller ticks, f32 and integer, among them) on
# the Cortex-M4 with and without FPU and the Cortex-M0, the deepest path of
# the compiled code's call graph, by `cargo xtask stack-bound`.
#
# 1. The C API's static library is built as shipped (profile `firmware`, the
#    one capi/firmware/run.sh links) and again with the compiler's frame
#    records (-Z emit-stack-sizes, on the same stable compiler through
#    RUSTC_BOOTSTRAP). Both are linked alone (entries.ld, every ualfd_*
#    export kept). Their code must be byte for byte the same, and in the
#    second every frame the compiler records must equal the one read from the
#    code: then the bound holds for the shipped code. Fails if a bound exceeds
#    the budget in docs/stack-bound.md.
# 2. The painted measurements must lie at or below the bound of the same
#    function in the same binary: the C firmware's (capi/firmware/run.sh) and
#    the Rust firmware's (qemu-cortex-m/run.sh; run both first).
set -euo pipefail
cd "$(dirname "$0")/.."
unset RUSTFLAGS
out=target/stack-bound
mkdir -p "$out"
cargo build -q -p xtask
xtask=target/debug/xtask

# The budget docs/stack-bound.md states for a target ("| budget, TARGET | N B |").
budget() {
  local b
  b=$(sed -n "s/^| budget, $1 | \([0-9]*\) B |.*/\1/p" docs/stack-bound.md)
  [[ -n $b ]] || { echo "stack-bound: docs/stack-bound.md states no budget for $1" >&2; exit 1; }
  echo "$b"
}
# Links a C API static library alone, every exported ualfd_* function kept.
link() {
  local lib=$1 elf=$2 members obj syms
  members=$(arm-none-eabi-ar t "$lib")
  obj=$(grep -m1 '^ualfd_capi-' <<<"$members")
  arm-none-eabi-ar p "$lib" "$obj" > "$out/capi.o"
  syms=$(arm-none-eabi-nm --defined-only "$out/capi.o" | awk '$2 == "T" && $3 ~ /^ualfd_/ { print "-u", $3 }')
  [[ -n $syms ]] || { echo "stack-bound: no ualfd_* function in $lib" >&2; exit 1; }
  # salty's assembly objects carry no .note.GNU-stack: the note is irrelevant here.
  arm-none-eabi-ld -T stack-bound/entries.ld --gc-sections -z noexecstack --no-warn-rwx-segments \
    $syms "$lib" -o "$elf" 2> >(grep -v 'GNU-stack\|deprecated' >&2)
}
# The stack figure a log line reports: pick LOG 'PREFIX' 'AFTER' prints the
# number right after AFTER on the first line starting with PREFIX.
pick() {
  local v
  v=$(grep -m1 "^$2" "$1" | sed -n "s/.*$3\([0-9][0-9]*\).*/\1/p")
  [[ -n $v ]] || { echo "stack-bound: no '$2' stack figure in $1" >&2; exit 1; }
  echo "$v"
}

for target in thumbv7em-none-eabihf thumbv7em-none-eabi thumbv6m-none-eabi; do
  case $target in thumbv6m*) mcpu=cortex-m0 ;; *) mcpu=cortex-m4 ;; esac
  echo "== the C API on $target"
  cargo rustc -q -p ualfd-capi --profile firmware --target "$target" --crate-type staticlib
  RUSTC_BOOTSTRAP=1 RUSTFLAGS="-Z emit-stack-sizes -Z unstable-options -C symbol-mangling-version=legacy" \
    CARGO_TARGET_DIR=target/stack-sizes cargo rustc -q -p ualfd-capi --profile firmware --target "$target" --crate-type staticlib
  link "target/$target/firmware/libualfd_capi.a" "$out/$target-shipped.elf"
  link "target/stack-sizes/$target/firmware/libualfd_capi.a" "$out/$target-recorded.elf"
  for e in shipped recorded; do
    arm-none-eabi-objcopy -O binary -j .text "$out/$target-$e.elf" "$out/$target-$e.text"
  done
  if ! cmp -s "$out/$target-shipped.text" "$out/$target-recorded.text"; then
    echo "stack-bound: $target: the build with frame records is not the shipped code" >&2
    exit 1
  fi
  echo "stack-bound: $target: the code with the compiler's frame records is the shipped code, byte for byte ($(stat -c %s "$out/$target-shipped.text") bytes)"
  "$xtask" stack-bound "$out/$target-recorded.elf" --mcpu "$mcpu" --prefix ualfd_ --require-compiler \
    --budget "$(budget "$target")" --label "$target, C API" | tee "$out/$target-capi.md"
done

for target in thumbv7em-none-eabihf thumbv7em-none-eabi; do
  echo "== painted against bound: the C firmware on $target"
  log=target/c-firmware/$target/run.log
  [[ -f $log ]] || { echo "stack-bound: no $log: run capi/firmware/run.sh first" >&2; exit 1; }
  "$xtask" stack-bound "target/c-firmware/$target/c-firmware.elf" --mcpu cortex-m4 --budget "$(budget "$target")" \
    --painted "evaluate_f32=$(pick "$log" 'c evaluate stack: ' 'stack: ')" \
    --painted "evaluate_fixed=$(pick "$log" 'c qevaluate stack: ' 'stack: ')" \
    --painted "load_signed_f32=$(pick "$log" 'c net_load_signed' 'stack ')" \
    --painted "load_signed_fixed=$(pick "$log" 'c qnet_load_signed' 'stack ')" \
    --painted "tick_f32=$(pick "$log" 'c controller tick:' 'stack ')" \
    --painted "tick_f32=$(pick "$log" 'c controller tick with' 'stack ')" \
    --painted "tick_integer=$(pick "$log" 'c integer tick:' 'stack ')" \
    --painted "tick_integer=$(pick "$log" 'c integer tick with' 'stack ')" \
    --label "$target, C firmware" | tee "$out/$target-c-firmware.md"

  echo "== painted against bound: the Rust firmware on $target"
  log=qemu-cortex-m/target/$target/run.log
  [[ -f $log ]] || { echo "stack-bound: no $log: run qemu-cortex-m/run.sh first" >&2; exit 1; }
  "$xtask" stack-bound "qemu-cortex-m/target/$target/release/m4" --mcpu cortex-m4 --budget "$(budget "$target")" \
    --painted "infer=$(pick "$log" 'stack: ' 'stack: ')" \
    --painted "m4::infer_fixed_own_scratch=$(pick "$log" 'fixed stack: ' 'stack: ')" \
    --painted "m4::infer_by_ref=$(pick "$log" 'by reference: inference' 'stack ')" \
    --painted "m4::infer_fixed_by_ref=$(pick "$log" 'by reference: fixed' 'stack ')" \
    --painted "ensemble_infer=$(pick "$log" 'ensemble (M' 'stack ')" \
    --painted "m4::qensemble_own_scratch=$(pick "$log" 'integer ensemble (M' 'stack ')" \
    --root integer_tick \
    --label "$target, Rust firmware" | tee "$out/$target-rust-firmware.md"
done

echo "== painted against bound: the Rust firmware on thumbv6m-none-eabi"
log=qemu-cortex-m/target/thumbv6m-none-eabi/run.log
[[ -f $log ]] || { echo "stack-bound: no $log: run qemu-cortex-m/run.sh first" >&2; exit 1; }
"$xtask" stack-bound qemu-cortex-m/target/thumbv6m-none-eabi/release/m0 --mcpu cortex-m0 \
  --budget "$(budget thumbv6m-none-eabi)" \
  --painted "m0::infer_fixed_own_scratch=$(pick "$log" 'fixed stack: ' 'stack: ')" \
  --label "thumbv6m-none-eabi, Rust firmware" | tee "$out/thumbv6m-none-eabi-rust-firmware.md"
echo "stack-bound: every bound within its budget and at or above every painted figure"
