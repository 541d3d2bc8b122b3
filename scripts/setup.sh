#!/usr/bin/env bash
# Installs what the build and tests need, when missing: the Cortex-M rustup
# targets and QEMU's Arm system emulator. Idempotent; safe to run every time.
set -euo pipefail

targets=(thumbv7em-none-eabihf thumbv7em-none-eabi thumbv6m-none-eabi)
installed=$(rustup target list --installed)
for t in "${targets[@]}"; do
  grep -qx "$t" <<<"$installed" || rustup target add "$t"
done
rustup component list --installed | grep -q '^rustfmt' || rustup component add rustfmt
rustup component list --installed | grep -q '^clippy' || rustup component add clippy

if ! command -v qemu-system-arm >/dev/null 2>&1; then
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq qemu-system-arm >/dev/null
fi
qemu-system-arm --version | head -n 1
