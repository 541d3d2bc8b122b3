#!/usr/bin/env python3
"""mdn-core against onnxruntime on the same network, measured in one run.

What it does:
  1. exports the blob's weights to JSON with the trainer (`mdn-train export`);
  2. builds the same graph in ONNX from that JSON (MatMul/Add/Tanh, the three
     heads as one MatMul split in three, softmax, sigma_max * sigmoid, the
     de-normalisation, and the decomposition: mixture mean, explained
     variance sum_k pi_k (mu_k - mean)^2, unexplained sum_k pi_k var_k) and
     checks that its outputs agree with mdn-core's on every grid point;
  3. times, in interleaved rounds (default 3): mdn-core batch 1 with the
     scalar and the AVX2 kernels (mdn-core/examples/host_timing.rs), numpy
     batch 1, onnxruntime batch 1 on one thread (intra_op_num_threads =
     inter_op_num_threads = 1, session.run from Python, as an application would
     call it), and the grid of 121 x 121 = 14 641 points: onnxruntime as one
     batch on 2 threads, mdn-core as a loop of batch-1 inferences on 1 and on 2
     threads (std threads, half the rows each);
  4. prints every round, the medians, and the median of the per-round ratios.

Install (not needed by the Rust build, the tests or CI):

    python3 -m venv /work/venv-onnx
    /work/venv-onnx/bin/pip install onnxruntime onnx numpy

Run from the repository root (builds what it needs in release):

    /work/venv-onnx/bin/python scripts/compare_onnxruntime.py [--blob models/mdn_k10.blob]

The machine should be otherwise idle: the ratios are per round, so a slow
moment that hits both sides of a round cancels, but not one that hits one side.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import onnx
import onnxruntime as ort
from onnx import TensorProto, helper, numpy_helper

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GRID = 121


def cargo_target_dir():
    meta = subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--no-deps"],
        cwd=ROOT, check=True, capture_output=True, text=True,
    )
    return json.loads(meta.stdout)["target_directory"]


def build():
    """Builds the timing example and the trainer's CLI in release."""
    for args in (["-p", "mdn-core", "--example", "host_timing"], ["-p", "mdn-train", "--bin", "mdn-train"]):
        subprocess.run(["cargo", "build", "--release", "--quiet", *args], cwd=ROOT, check=True)
    target = os.path.join(cargo_target_dir(), "release")
    return os.path.join(target, "examples", "host_timing"), os.path.join(target, "mdn-train")


def export_json(mdn_train, blob, path):
    subprocess.run([mdn_train, "export", blob, "--out", path], cwd=ROOT, check=True)
    with open(path) as f:
        return json.load(f)


def onnx_model(net, sigmoid_op=False):
    """The forward pass of net (the trainer's JSON export) as an ONNX graph.

    The variance head's sigmoid is 1 / (1 + Exp(-v)) by default: onnxruntime's
    Sigmoid kernel is an approximation whose relative error grows to ~10 %
    near sigmoid(-14) (measured on this network's variances), which would hide
    any real disagreement. sigmoid_op=True uses the Sigmoid op instead (one node
    instead of four; timed too, so onnxruntime is not slowed by our choice)."""
    d = net["dims"]
    k, o = d["mixtures"], d["outputs"]
    n = net["normalisation"]
    L = net["layers"]
    f32 = lambda v: np.asarray(v, dtype=np.float32)
    heads_w = np.concatenate([f32(L["logit_w"]), f32(L["mean_w"]), f32(L["var_w"])], axis=1)
    heads_b = np.concatenate([f32(L["logit_b"]), f32(L["mean_b"]), f32(L["var_b"])])
    out_std = f32(n["output_std"])
    consts = {
        "in_mean": f32(n["input_mean"]), "in_std": f32(n["input_std"]),
        "norm_lo": np.float32(-1.0e4), "norm_hi": np.float32(1.0e4),
        "w1": f32(L["w1"]), "b1": f32(L["b1"]), "w2": f32(L["w2"]), "b2": f32(L["b2"]),
        "wh": heads_w, "bh": heads_b,
        "split": np.array([k, k * o, k * o], dtype=np.int64),
        "kd": np.array([-1, k, o], dtype=np.int64),
        "out_mean": f32(n["output_mean"]), "out_std": out_std,
        "var_scale": (np.float32(net["sigma_max"]) * out_std * out_std).astype(np.float32),
        "sig_lo": np.float32(-80.0), "sig_hi": np.float32(80.0),
        "axis1": np.array([1], dtype=np.int64), "axis2": np.array([2], dtype=np.int64),
    }
    if not sigmoid_op:
        consts["one"] = np.float32(1.0)
    node = helper.make_node
    nodes = [
        node("Sub", ["x", "in_mean"], ["xc"]), node("Div", ["xc", "in_std"], ["zs"]),
        node("Clip", ["zs", "norm_lo", "norm_hi"], ["z"]),
        node("MatMul", ["z", "w1"], ["a1"]), node("Add", ["a1", "b1"], ["c1"]), node("Tanh", ["c1"], ["h1"]),
        node("MatMul", ["h1", "w2"], ["a2"]), node("Add", ["a2", "b2"], ["c2"]), node("Tanh", ["c2"], ["h2"]),
        node("MatMul", ["h2", "wh"], ["a3"]), node("Add", ["a3", "bh"], ["heads"]),
        node("Split", ["heads", "split"], ["logits", "mu_raw", "var_raw"], axis=1),
        node("Softmax", ["logits"], ["pi"], axis=1),
        node("Reshape", ["mu_raw", "kd"], ["mu_n"]), node("Mul", ["mu_n", "out_std"], ["mu_s"]),
        node("Add", ["mu_s", "out_mean"], ["mu"]),
        node("Reshape", ["var_raw", "kd"], ["var_n"]), node("Clip", ["var_n", "sig_lo", "sig_hi"], ["var_c"]),
        *([node("Sigmoid", ["var_c"], ["var_sig"])] if sigmoid_op else [
            node("Neg", ["var_c"], ["var_neg"]), node("Exp", ["var_neg"], ["var_exp"]),
            node("Add", ["var_exp", "one"], ["var_den"]), node("Reciprocal", ["var_den"], ["var_sig"])]),
        node("Mul", ["var_sig", "var_scale"], ["var"]),
        node("Unsqueeze", ["pi", "axis2"], ["pi3"]),
        node("Mul", ["pi3", "mu"], ["pmu"]), node("ReduceSum", ["pmu", "axis1"], ["mean"], keepdims=0),
        node("Unsqueeze", ["mean", "axis1"], ["mean3"]), node("Sub", ["mu", "mean3"], ["dev"]),
        node("Mul", ["dev", "dev"], ["dev2"]), node("Mul", ["pi3", "dev2"], ["pdev2"]),
        node("ReduceSum", ["pdev2", "axis1"], ["explained"], keepdims=0),
        node("Mul", ["pi3", "var"], ["pvar"]), node("ReduceSum", ["pvar", "axis1"], ["unexplained"], keepdims=0),
    ]
    outs = {"pi": [k], "mu": [k, o], "var": [k, o], "mean": [o], "explained": [o], "unexplained": [o]}
    graph = helper.make_graph(
        nodes, "mdn",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["N", d["input"]])],
        [helper.make_tensor_value_info(name, TensorProto.FLOAT, ["N", *shape]) for name, shape in outs.items()],
        [numpy_helper.from_array(np.asarray(v), name) for name, v in consts.items()],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.checker.check_model(model)
    return model


def numpy_forward(net, dtype=np.float32):
    """The same forward pass in numpy (float32, or float64 as the reference), batch of rows."""
    d, n, L = net["dims"], net["normalisation"], net["layers"]
    f32 = lambda v: np.asarray(v, dtype=dtype)
    k, o = d["mixtures"], d["outputs"]
    im, isd, om, osd = (f32(n[key]) for key in ("input_mean", "input_std", "output_mean", "output_std"))
    w1, b1, w2, b2 = f32(L["w1"]), f32(L["b1"]), f32(L["w2"]), f32(L["b2"])
    wh = np.concatenate([f32(L["logit_w"]), f32(L["mean_w"]), f32(L["var_w"])], axis=1)
    bh = np.concatenate([f32(L["logit_b"]), f32(L["mean_b"]), f32(L["var_b"])])
    scale = dtype(net["sigma_max"]) * osd * osd

    def forward(x):
        x = x.astype(dtype)
        z = np.clip((x - im) / isd, -1e4, 1e4)
        h = np.tanh(np.tanh(z @ w1 + b1) @ w2 + b2) @ wh + bh
        logits = h[:, :k]
        e = np.exp(logits - logits.max(axis=1, keepdims=True))
        pi = e / e.sum(axis=1, keepdims=True)
        mu = h[:, k:k + k * o].reshape(-1, k, o) * osd + om
        var = scale / (1 + np.exp(-np.clip(h[:, k + k * o:].reshape(-1, k, o), -80, 80)))
        p3 = pi[:, :, None]
        mean = (p3 * mu).sum(axis=1)
        return pi, mu, var, mean, (p3 * (mu - mean[:, None, :]) ** 2).sum(axis=1), (p3 * var).sum(axis=1)

    return forward


def grid_inputs(net):
    """121 x 121 points: features 0 and 1 over mean +- 3 std, the rest at their mean."""
    n = net["normalisation"]
    mean, std = np.asarray(n["input_mean"], np.float32), np.asarray(n["input_std"], np.float32)
    a = np.linspace(mean[0] - 3 * std[0], mean[0] + 3 * std[0], GRID, dtype=np.float32)
    b = np.linspace(mean[1] - 3 * std[1], mean[1] + 3 * std[1], GRID, dtype=np.float32)
    x = np.tile(mean, (GRID * GRID, 1))
    x[:, 0] = np.repeat(a, GRID)
    x[:, 1] = np.tile(b, GRID)
    return np.ascontiguousarray(x, dtype="<f4")


def check_agreement(host_timing, blob, inputs_path, x, sess, reference, tmp):
    """mdn-core and onnxruntime against each other and against a float64 numpy reference."""
    out_path = os.path.join(tmp, "mdn_core_outputs.f32")
    subprocess.run([host_timing, "eval", blob, inputs_path, out_path], check=True)
    ours = np.fromfile(out_path, dtype="<f4").reshape(len(x), -1).astype(np.float64)
    assert np.isfinite(ours).all(), "mdn-core returned an error on a grid point"
    flat = lambda outs: np.concatenate([np.asarray(v).reshape(len(x), -1) for v in outs], axis=1).astype(np.float64)
    theirs, ref = flat(sess.run(None, {"x": x})), flat(reference(x))
    names = [("pi", 10), ("mu", 20), ("var", 20), ("mean", 2), ("explained", 2), ("unexplained", 2)]

    def rel(a, b, col, width):
        # Relative to each output column's scale (max |b| over the grid): the sin
        # components of mu and mean cross 0, where an element's own relative error
        # measures only float32 cancellation (it is as large against float64).
        a, b = a[:, col:col + width], b[:, col:col + width]
        return float((np.abs(a - b) / np.abs(b).max(axis=0)).max())

    print(f"agreement on the {len(x)} grid points, max over elements of |a - b| / max |column|:")
    print(f"  {'output':12s} {'mdn-core/ort':>13s} {'mdn-core/f64':>13s} {'ort/f64':>13s}")
    col, worst = 0, 0.0
    for name, width in names:
        r = (rel(ours, theirs, col, width), rel(ours, ref, col, width), rel(theirs, ref, col, width))
        worst = max(worst, r[0])
        print(f"  {name:12s} {r[0]:13.2e} {r[1]:13.2e} {r[2]:13.2e}")
        col += width
    # Both float32 evaluations are ~5e-5 from float64 on mu's sin columns (a
    # 256-term sum times output_std), so they cannot agree more closely than that.
    verdict = "agree" if worst <= 1e-4 else "DISAGREE"
    print(f"  mdn-core and onnxruntime {verdict} (worst {worst:.1e}, bound 1e-4; float32 sums in other "
          "orders, another tanh)")
    assert worst <= 1e-4, "the ONNX graph does not compute what mdn-core computes"
    return worst


def cpu_name():
    try:
        with open("/proc/cpuinfo") as f:
            return next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        return "unknown"


def kv(out):
    return dict(line.split(" ", 1) for line in out.strip().splitlines())


def rust(host_timing, *args):
    res = subprocess.run([host_timing, *args], check=True, capture_output=True, text=True)
    return kv(res.stdout)


def time_batch1(fn, millis=1000, inner=200):
    for _ in range(2000):
        fn()
    samples, start = [], time.perf_counter()
    while time.perf_counter() - start < millis / 1e3 or len(samples) < 20:
        t = time.perf_counter()
        for _ in range(inner):
            fn()
        samples.append((time.perf_counter() - t) / inner)
    return statistics.median(samples) * 1e6


def session(model, threads):
    so = ort.SessionOptions()
    so.intra_op_num_threads = threads
    so.inter_op_num_threads = 1
    so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    return ort.InferenceSession(model.SerializeToString(), so, providers=["CPUExecutionProvider"])


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--blob", default="models/mdn_k10.blob")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--millis", type=int, default=1000, help="measuring time of each batch-1 figure")
    p.add_argument("--grid-reps", type=int, default=5)
    p.add_argument("--json", help="write the figures there too")
    a = p.parse_args()
    if a.rounds < 1:
        p.error("--rounds must be at least 1")
    blob = os.path.abspath(os.path.join(ROOT, a.blob) if not os.path.isabs(a.blob) else a.blob)

    host_timing, mdn_train = build()
    with tempfile.TemporaryDirectory() as tmp:
        net = export_json(mdn_train, blob, os.path.join(tmp, "net.json"))
        assert [net["dims"][k] for k in ("input", "hidden1", "hidden2", "mixtures", "outputs")] == [7, 256, 256, 10, 2]
        model = onnx_model(net)
        x = grid_inputs(net)
        inputs_path = os.path.join(tmp, "grid.f32")
        x.tofile(inputs_path)
        one = os.path.join(tmp, "one.f32")
        x[len(x) // 2:len(x) // 2 + 1].tofile(one)
        x1 = np.ascontiguousarray(x[len(x) // 2:len(x) // 2 + 1])

        s1, s2 = session(model, 1), session(model, 2)
        s1_op = session(onnx_model(net, sigmoid_op=True), 1)
        print(f"onnxruntime {ort.__version__}, onnx {onnx.__version__}, numpy {np.__version__}; blob {a.blob}")
        print(f"processor: {cpu_name()}; {os.cpu_count()} logical CPUs; load average {os.getloadavg()[0]:.2f}")
        worst = check_agreement(host_timing, blob, inputs_path, x, s1, numpy_forward(net, np.float64), tmp)
        forward = numpy_forward(net)

        rounds = []
        for r in range(a.rounds):
            f = {}
            f["mdn_scalar_us"] = float(rust(host_timing, "batch1", blob, one, "scalar", str(a.millis))["median_us"])
            avx = rust(host_timing, "batch1", blob, one, "avx2", str(a.millis))
            f["mdn_avx2_us"] = float(avx["median_us"])
            f["ort_1t_us"] = time_batch1(lambda: s1.run(None, {"x": x1}), a.millis)
            f["ort_1t_sigmoid_op_us"] = time_batch1(lambda: s1_op.run(None, {"x": x1}), a.millis)
            ort_best = min(f["ort_1t_us"], f["ort_1t_sigmoid_op_us"])
            f["numpy_us"] = time_batch1(lambda: forward(x1), a.millis)
            f["grid_mdn_1t_ms"] = float(rust(host_timing, "grid", blob, inputs_path, "avx2", "1", str(a.grid_reps))["median_ms"])
            f["grid_mdn_2t_ms"] = float(rust(host_timing, "grid", blob, inputs_path, "avx2", "2", str(a.grid_reps))["median_ms"])
            s2.run(None, {"x": x})
            grid = []
            for _ in range(a.grid_reps):
                t = time.perf_counter()
                s2.run(None, {"x": x})
                grid.append(time.perf_counter() - t)
            f["grid_ort_2t_ms"] = statistics.median(grid) * 1e3
            # Against the faster of the two onnxruntime graphs.
            f["ratio_ort_over_avx2"] = ort_best / f["mdn_avx2_us"]
            f["ratio_ort_over_scalar"] = ort_best / f["mdn_scalar_us"]
            f["ratio_grid_ort2t_over_mdn1t"] = f["grid_ort_2t_ms"] / f["grid_mdn_1t_ms"]
            f["ratio_grid_ort2t_over_mdn2t"] = f["grid_ort_2t_ms"] / f["grid_mdn_2t_ms"]
            rounds.append(f)
            print(f"round {r + 1}: " + ", ".join(f"{k} {v:.3f}" for k, v in f.items()), flush=True)

        med = {k: statistics.median(f[k] for f in rounds) for k in rounds[0]}
        print(f"\nmedians of {a.rounds} interleaved rounds (avx2 ran: {avx['isa']}):")
        print(f"  batch 1: mdn-core scalar {med['mdn_scalar_us']:.2f} us, mdn-core AVX2 {med['mdn_avx2_us']:.2f} us, "
              f"onnxruntime 1 thread {med['ort_1t_us']:.2f} us (Sigmoid op: {med['ort_1t_sigmoid_op_us']:.2f} us), "
              f"numpy {med['numpy_us']:.2f} us")
        print(f"  onnxruntime (faster graph) / mdn-core, median of the per-round ratios: AVX2 {med['ratio_ort_over_avx2']:.2f}x (goal >= 5x: "
              f"{'met' if med['ratio_ort_over_avx2'] >= 5 else 'NOT met'}), scalar {med['ratio_ort_over_scalar']:.2f}x")
        print(f"  grid {len(x)} points: onnxruntime 2 threads {med['grid_ort_2t_ms']:.2f} ms, mdn-core 1 thread "
              f"{med['grid_mdn_1t_ms']:.2f} ms ({med['ratio_grid_ort2t_over_mdn1t']:.2f}x), 2 threads "
              f"{med['grid_mdn_2t_ms']:.2f} ms ({med['ratio_grid_ort2t_over_mdn2t']:.2f}x) "
              f"(goal mdn-core <= onnxruntime: {'met' if med['ratio_grid_ort2t_over_mdn2t'] >= 1 else 'NOT met'} "
              f"on 2 threads, {'met' if med['ratio_grid_ort2t_over_mdn1t'] >= 1 else 'not met'} on 1)")
        speedup = med["grid_mdn_1t_ms"] / med["grid_mdn_2t_ms"]
        print(f"  mdn-core's own 2-thread speed-up on the grid: {speedup:.2f}x")
        if speedup < 1.5:
            print("  WARNING: the second core was busy (mdn-core's two threads ran no faster than one): "
                  "the 2-thread grid figures of this run compare nothing; rerun on an idle machine")
        if a.json:
            with open(a.json, "w") as fh:
                json.dump({"rounds": rounds, "medians": med, "agreement_worst_rel": worst,
                           "onnxruntime": ort.__version__, "blob": a.blob}, fh, indent=1)


if __name__ == "__main__":
    sys.exit(main())
