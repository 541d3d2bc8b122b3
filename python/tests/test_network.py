"""The ualfd package against mdn-train on the shipped blobs and the ONNX fixture.

`mdn-train` is the binary $MDN_TRAIN names (python/run.sh builds it), or the
repository's own, built with `cargo build -p mdn-train` at the start.
"""

import csv
import io
import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import ualfd

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ["mdn_k10.blob", "mdn_k1.blob", "regnet.blob"]


@pytest.fixture(scope="session")
def mdn_train():
    named = os.environ.get("MDN_TRAIN")
    if named:
        return named
    # Built here (quick when up to date), so a stale binary is never tested.
    subprocess.run(["cargo", "build", "-q", "-p", "mdn-train"], cwd=ROOT, check=True, stdin=subprocess.DEVNULL)
    return str(ROOT / "target" / "debug" / "mdn-train")


def rows(n, inputs, seed):
    """Rows around the demonstrations' scale, float32, with a few far ones."""
    g = np.random.default_rng(seed)
    x = g.normal(0.0, 5.0, size=(n, inputs)).astype(np.float32)
    x[::17] *= 40.0
    return x


def predict_csv(mdn_train, blob, x, tmp_path):
    """`mdn-train predict` on x, written so that both sides read the same float32s."""
    data = tmp_path / "x.csv"
    with open(data, "w") as f:
        f.write(",".join(f"x{i}" for i in range(x.shape[1])) + "\n")
        for r in x:
            f.write(",".join(np.format_float_positional(v, unique=True) for v in r) + "\n")
    out = subprocess.run([mdn_train, "predict", str(blob), "--data", str(data)], capture_output=True, text=True, check=True, stdin=subprocess.DEVNULL)
    table = list(csv.reader(io.StringIO(out.stdout)))
    return table[0], np.array([[float(v) for v in r] for r in table[1:]])


@pytest.mark.parametrize("name", SHIPPED)
def test_bit_identical_to_mdn_train_predict(mdn_train, name, tmp_path):
    blob = ROOT / "models" / name
    net = ualfd.Network.load(blob)
    x = rows(500, net.inputs, 1)
    header, want = predict_csv(mdn_train, blob, x, tmp_path)
    p = net.evaluate(x)
    columns = {}
    for d in range(net.outputs):
        for key in ["mean", "map", "explained", "unexplained", "total"]:
            columns[f"{key}_{d}"] = getattr(p, key)[:, d].astype(np.float64)
    for key in ["explained_sum", "unexplained_sum", "total_sum", "ln_explained_sum"]:
        columns[key] = getattr(p, key)
    assert header == list(columns), header
    for i, key in enumerate(header):
        np.testing.assert_array_equal(columns[key], want[:, i], err_msg=f"{name} {key}")


def test_shipped_blob_metadata_matches_inspect(mdn_train):
    blob = ROOT / "models" / "mdn_k10.blob"
    net = ualfd.Network.load(blob)
    text = subprocess.run([mdn_train, "inspect", str(blob)], capture_output=True, text=True, check=True, stdin=subprocess.DEVNULL).stdout
    fields = dict(line.split(":", 1) for line in text.splitlines() if ":" in line)
    assert np.float32(fields["threshold"].split()[-1]) == np.float32(net.threshold)
    assert fields["kind"].strip() == net.provenance.kind == "mdn"
    assert int(fields["seed"]) == net.provenance.seed
    assert int(fields["data hash"], 16) == net.provenance.data_hash
    assert (net.inputs, net.mixtures, net.outputs) == (7, 10, 2)
    assert "7 -> 256 -> 256" in repr(net)


def test_the_decomposition_holds_and_a_single_row_has_no_batch_axis():
    net = ualfd.Network.load(ROOT / "models" / "mdn_k10.blob")
    x = rows(64, net.inputs, 2)
    p = net.evaluate(x)
    assert p.weights.shape == (64, 10) and p.means.shape == (64, 10, 2) and p.explained.shape == (64, 2)
    np.testing.assert_allclose(p.weights.sum(axis=1), 1.0, rtol=1e-5)
    np.testing.assert_allclose(p.mean, (p.weights[..., None] * p.means).sum(axis=1), rtol=1e-4, atol=1e-5)
    spread = (p.weights[..., None] * (p.means - p.mean[:, None, :]) ** 2).sum(axis=1)
    np.testing.assert_allclose(p.explained, spread, rtol=1e-3, atol=1e-7)
    np.testing.assert_array_equal(p.total, p.explained.astype(np.float64) + p.unexplained)
    one = net.evaluate(x[5])
    assert one.weights.shape == (10,) and one.ln_explained_sum.shape == ()
    np.testing.assert_array_equal(one.means, p.means[5])
    # float64 and integer rows are converted to float32 first.
    np.testing.assert_array_equal(net.evaluate(x.astype(np.float64)).mean, p.mean)


def test_blob_errors_carry_mdn_cores_error(tmp_path):
    good = (ROOT / "models" / "mdn_k10.blob").read_bytes()
    flipped = bytearray(good)
    flipped[len(good) // 2] ^= 0x01
    with pytest.raises(ualfd.BlobError) as e:
        ualfd.Network.from_bytes(bytes(flipped))
    assert e.value.kind == "ChecksumMismatch" and isinstance(e.value, ualfd.UalfdError)
    with pytest.raises(ualfd.BlobError) as e:
        ualfd.Network.from_bytes(good[:100])
    assert e.value.kind == "Truncated", e.value
    with pytest.raises(ualfd.BlobError) as e:
        ualfd.Network.from_bytes(b"NOPE" + good[4:])
    assert e.value.kind == "BadMagic"
    with pytest.raises(ualfd.BlobError) as e:
        ualfd.Network.load(ROOT / "models" / "mdn_k10_fixed.blob")
    assert e.value.kind == "FixedPointBlob" and "mdn_k10_fixed.blob" in str(e.value)
    with pytest.raises(FileNotFoundError):
        ualfd.Network.load(tmp_path / "missing.blob")


def test_rows_that_cannot_be_evaluated_and_wrong_shapes():
    net = ualfd.Network.load(ROOT / "models" / "mdn_k10.blob")
    x = rows(10, net.inputs, 3)
    x[7, 2] = np.nan
    with pytest.raises(ualfd.EvaluationError) as e:
        net.evaluate(x)
    assert e.value.row == 7 and e.value.kind == "NonFiniteInput"
    with pytest.raises(ValueError, match=r"expected \[N, 7\]"):
        net.evaluate(np.zeros((3, 6)))
    with pytest.raises(ValueError, match="dtype"):
        net.evaluate(np.array([["a"] * 7]))


def test_an_imported_pytorch_model_evaluates_as_pytorch(mdn_train, tmp_path):
    fixtures = ROOT / "trainer" / "tests" / "onnx"
    blob = tmp_path / "imported.blob"
    subprocess.run([mdn_train, "import", str(fixtures / "mdn_batch_opset17.onnx"), "--out", str(blob)], check=True)
    expected = json.loads((fixtures / "expected.json").read_text())
    p = ualfd.Network.load(blob).evaluate(np.array(expected["inputs"], np.float32))
    assert ualfd.Network.load(blob).provenance.note.startswith("onnx opset 17")
    for key in ["weights", "means", "variances", "mean", "explained", "unexplained"]:
        torch_key = {"weights": "pi", "means": "mu", "variances": "var"}.get(key, key)
        want = np.array(expected[torch_key], np.float32)
        got = getattr(p, key).reshape(want.shape)
        np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-5, err_msg=key)
