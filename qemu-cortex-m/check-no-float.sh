#!/usr/bin/env bash
# Usage: check-no-float.sh ELF FUNCTION
# Fails if FUNCTION, or anything it calls (followed transitively through
# bl/b.w/blx targets in the disassembly), is a soft-float routine
# (__aeabi_f*, __aeabi_d*, __aeabi_[ifu]2[fd] conversions, __*sf*/__*df*).
# Run it on a thumbv7em-none-eabi (soft-float) build: there every float
# operation is such a call.
set -euo pipefail
elf=$1; root=$2
# The rustup llvm-tools component (scripts/setup.sh installs it), else the system's.
objdump=$(ls "$(rustc --print sysroot)"/lib/rustlib/*/bin/llvm-objdump 2>/dev/null | head -n 1 || true)
[[ -x $objdump ]] || objdump=$(command -v llvm-objdump || command -v arm-none-eabi-objdump)
dis=$(mktemp); trap 'rm -f "$dis"' EXIT
"$objdump" -d --no-show-raw-insn "$elf" > "$dis"
declare -A seen=(); queue=("$root"); count=0
while ((${#queue[@]})); do
  f=${queue[0]}; queue=("${queue[@]:1}")
  [[ -n ${seen[$f]:-} ]] && continue
  seen[$f]=1; count=$((count + 1))
  body=$(awk -v f="<$f>:" '$2 == f { on = 1; next } on && /^$/ { exit } on' "$dis")
  [[ -z $body ]] && { echo "check-no-float: function $f not found in $elf" >&2; exit 1; }
  for callee in $(grep -oE '\b(bl|blx|b\.w|b)\s+0x[0-9a-f]+ <[^+>]+>' <<<"$body" | sed -E 's/.*<([^>]+)>/\1/' | sort -u); do
    [[ $callee == "$f" || $callee == \$* ]] && continue
    queue+=("$callee")
  done
done
bad=$(printf '%s\n' "${!seen[@]}" | grep -E '^__aeabi_(f|d|[iul]2[fd]|[fd]2)|^__(add|sub|mul|div|neg|cmp|eq|ne|lt|le|gt|ge|unord|fix|float|extend|trunc)[a-z]*[sd]f[0-9]' || true)
if [[ -n $bad ]]; then
  echo "check-no-float: $root reaches floating-point routines:" >&2
  echo "$bad" >&2
  exit 1
fi
echo "check-no-float: $root and the $((count - 1)) functions it calls use no floating-point routine"
