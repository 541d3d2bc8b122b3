#!/usr/bin/env bash
# Installs what the build and tests need, when missing: the Cortex-M rustup
# targets, QEMU's Arm system emulator and the Arm GCC. The figures' font is bundled
# (trainer/assets), so no font package is needed. Idempotent; safe to run every time.
set -euo pipefail

targets=(thumbv7em-none-eabihf thumbv7em-none-eabi thumbv6m-none-eabi)
installed=$(rustup target list --installed)
for t in "${targets[@]}"; do
  grep -qx "$t" <<<"$installed" || rustup target add "$t"
done
rustup component list --installed | grep -q '^rustfmt' || rustup component add rustfmt
rustup component list --installed | grep -q '^clippy' || rustup component add clippy
# llvm-objdump, for qemu-cortex-m/check-no-float.sh (the fixed-point path's no-float check).
rustup component list --installed | grep -q '^llvm-tools' || rustup component add llvm-tools

# Debian packages: QEMU for the Cortex-M runs, the Arm GCC for the C API's
# firmware (capi/firmware).
missing=()
command -v qemu-system-arm >/dev/null 2>&1 || missing+=(qemu-system-arm)
command -v arm-none-eabi-gcc >/dev/null 2>&1 || missing+=(gcc-arm-none-eabi)
if [ "${#missing[@]}" -gt 0 ]; then
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
fi
qemu-system-arm --version | head -n 1
arm-none-eabi-gcc --version | head -n 1
