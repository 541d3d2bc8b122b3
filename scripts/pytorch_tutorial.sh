#!/usr/bin/env bash
# The tutorial of docs/pytorch-tutorial.md as one script: an MDN trained in
# PyTorch -> mdn-train import -> mdn-train quantise -> the golden check: the
# same program evaluates both blobs on the host and on a Cortex-M4 under QEMU
# (hard- and soft-float), and the outputs must agree word for word.
#
#   scripts/pytorch_tutorial.sh           the committed fixture (CI runs this)
#   scripts/pytorch_tutorial.sh --train   first retrain and re-export it with
#                                         PyTorch (needs a venv with torch, onnx,
#                                         onnxscript, numpy: $PYTHON, default python3)
set -euo pipefail
cd "$(dirname "$0")/.."
unset RUSTFLAGS   # it would replace the firmware's -Tlink.x
out=target/tutorial
mkdir -p "$out"
if [ "${1:-}" = "--train" ]; then
  echo "== 1. train in PyTorch and export ONNX (scripts/pytorch_fixtures.py)"
  "${PYTHON:-python3}" scripts/pytorch_fixtures.py
fi
onnx=trainer/tests/onnx/mdn_batch_opset17.onnx
echo "== 2. import $onnx"
cargo run -q --release -p mdn-train -- import "$onnx" --out "$out/mdn.blob"
echo "== 3. quantise for the integer-only evaluator"
cargo run -q --release -p mdn-train -- quantise "$out/mdn.blob" --out "$out/mdn_fixed.blob"
echo "== 4. the golden check: host, then Cortex-M4 under QEMU (hard- and soft-float)"
export GOLDEN_BLOB="$PWD/$out/mdn.blob" GOLDEN_QBLOB="$PWD/$out/mdn_fixed.blob"
(cd examples/golden-check && cargo run -q --release) > "$out/host.txt"
for t in thumbv7em-none-eabihf thumbv7em-none-eabi; do
  (cd examples/golden-check && cargo run -q --release --target "$t") > "$out/$t.txt"
  if ! cmp -s "$out/host.txt" "$out/$t.txt"; then
    diff "$out/host.txt" "$out/$t.txt" | head -5 >&2
    echo "golden check: $t differs from the host" >&2
    exit 1
  fi
  rows=$(grep -c '^f32 ' "$out/$t.txt"); qrows=$(grep -c '^q16 ' "$out/$t.txt")
  echo "$t: $rows f32 rows and $qrows fixed-point rows, every output word as on the host ($(tail -n 1 "$out/$t.txt"))"
done
if grep -q 'error' "$out/host.txt"; then
  echo "golden check: a row could not be evaluated" >&2
  exit 1
fi
echo "== tutorial passed"
