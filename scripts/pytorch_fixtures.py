#!/usr/bin/env python3
"""Trains a small MDN in PyTorch and exports the ONNX fixtures that
`mdn-train import` is tested on (trainer/tests/onnx/).

What it writes, into trainer/tests/onnx/ (or --out):
  mdn_batch_opset17.onnx   the MDN with its input and output normalisation in
                           the graph, input [batch, 4] with a dynamic batch
                           axis, TorchScript exporter (dynamo=False), opset 17;
  mdn_single_opset18.onnx  the same weights without the normalisation (given
                           to the importer on its command line), input [4]
                           without a batch axis, dynamo exporter, opset 18;
  refused_relu.onnx        an MDN whose hidden layers are ReLU: the blob
                           format holds tanh layers, so the importer must
                           refuse it and name the node;
  refused_exp.onnx         an MDN whose variances are exp(raw): the blob
                           format holds sigma_max * sigmoid(raw);
  expected.json            fixed inputs, PyTorch's own outputs on them (the
                           mixture weights, means, variances and the
                           decomposition, all float32 from the module) and the
                           normalisation the second graph leaves out.

The layout the importer reads (docs/onnx-import.md): x -> [(x - mean) / std]
-> Linear -> tanh -> Linear -> tanh -> three Linear heads from the second
hidden layer: logits -> softmax; means (K*D, optionally reshaped to [K, D])
[* out_std + out_mean]; variances sigma_max * sigmoid(raw) [* out_std^2].

Install (not needed by the Rust build, the tests or CI):

    python3 -m venv /work/venv-torch
    /work/venv-torch/bin/pip install torch onnx onnxscript numpy

Run from the repository root (about 10 s on the CPU; deterministic for a given
PyTorch version):

    /work/venv-torch/bin/python scripts/pytorch_fixtures.py
"""

import argparse
import json
import os

import torch
from torch import nn

INPUTS, HIDDEN, K, D, SIGMA_MAX = 4, 16, 3, 2, 5.0


class Mdn(nn.Module):
    """The documented MDN layout; `normalise` puts the statistics in the graph."""

    def __init__(self, stats, normalise=True, trunk=torch.tanh, variance="sigmoid"):
        super().__init__()
        self.l1 = nn.Linear(INPUTS, HIDDEN)
        self.l2 = nn.Linear(HIDDEN, HIDDEN)
        self.logits = nn.Linear(HIDDEN, K)
        self.means = nn.Linear(HIDDEN, K * D)
        self.variances = nn.Linear(HIDDEN, K * D)
        for name, value in stats.items():
            self.register_buffer(name, value)
        self.normalise, self.trunk, self.variance = normalise, trunk, variance

    def forward(self, x):
        if self.normalise:
            x = (x - self.in_mean) / self.in_std
        h = self.trunk(self.l2(self.trunk(self.l1(x))))
        pi = torch.softmax(self.logits(h), dim=-1)
        shape = x.shape[:-1] + (K, D)
        mu = self.means(h).reshape(shape)
        raw = self.variances(h).reshape(shape)
        var = SIGMA_MAX * torch.sigmoid(raw) if self.variance == "sigmoid" else torch.exp(raw)
        if self.normalise:
            mu = mu * self.out_std + self.out_mean
            var = var * self.out_std**2
        return pi, mu, var


def data(n, g):
    """Two-branch targets over four inputs with means and scales far from 0 and 1."""
    x = torch.randn(n, INPUTS, generator=g) * torch.tensor([2.0, 0.5, 10.0, 1.0]) + torch.tensor([5.0, -1.0, 30.0, 0.0])
    branch = (torch.rand(n, generator=g) < 0.5).float() * 2 - 1
    s = torch.sin(x[:, 0]) + 0.1 * x[:, 2]
    y = torch.stack([3.0 * branch * x[:, 1] + s, 0.5 * s - x[:, 3]], dim=1)
    return x, y + 0.2 * torch.randn(n, D, generator=g)


def train(model, x, y, steps=600):
    opt = torch.optim.Adam(model.parameters(), lr=1e-2)
    for _ in range(steps):
        pi, mu, var = model(x)
        z = (y[:, None, :] - mu) ** 2 / var
        log_k = torch.log(pi) - 0.5 * (z + torch.log(2 * torch.pi * var)).sum(-1)
        loss = -torch.logsumexp(log_k, dim=-1).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    return float(loss.detach())


def decomposition(pi, mu, var):
    mean = (pi[..., None] * mu).sum(-2)
    explained = (pi[..., None] * (mu - mean[..., None, :]) ** 2).sum(-2)
    unexplained = (pi[..., None] * var).sum(-2)
    return mean, explained, unexplained


def export(model, example, path, opset, dynamo, batch):
    kwargs = {"input_names": ["x"], "output_names": ["pi", "mu", "var"], "opset_version": opset, "dynamo": dynamo}
    if dynamo:
        kwargs["external_data"] = False  # the weights inside the one file
    if batch and not dynamo:
        kwargs["dynamic_axes"] = {"x": {0: "batch"}, "pi": {0: "batch"}, "mu": {0: "batch"}, "var": {0: "batch"}}
    torch.onnx.export(model, (example,), path, **kwargs)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="trainer/tests/onnx")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    torch.manual_seed(0)
    g = torch.Generator().manual_seed(1)
    x, y = data(2000, g)
    stats = {
        "in_mean": x.mean(0),
        "in_std": x.std(0),
        "out_mean": y.mean(0),
        "out_std": y.std(0),
    }
    model = Mdn(stats)
    loss = train(model, x, y)
    model.eval()
    bare = Mdn(stats, normalise=False)
    bare.load_state_dict(model.state_dict())
    bare.eval()

    inputs, _ = data(32, torch.Generator().manual_seed(2))
    with torch.no_grad():
        pi, mu, var = model(inputs)
        mean, explained, unexplained = decomposition(pi, mu, var)
        export(model, inputs[:2], f"{a.out}/mdn_batch_opset17.onnx", 17, dynamo=False, batch=True)
        export(bare, inputs[0], f"{a.out}/mdn_single_opset18.onnx", 18, dynamo=True, batch=False)
        relu = Mdn(stats, trunk=torch.relu)
        export(relu.eval(), inputs[:2], f"{a.out}/refused_relu.onnx", 17, dynamo=False, batch=True)
        exp = Mdn(stats, variance="exp")
        export(exp.eval(), inputs[:2], f"{a.out}/refused_exp.onnx", 17, dynamo=False, batch=True)

    rows = lambda t: t.reshape(t.shape[0], -1).tolist()
    expected = {
        "torch": torch.__version__,
        "training_nll": loss,
        "sizes": {"inputs": INPUTS, "hidden": [HIDDEN, HIDDEN], "mixtures": K, "outputs": D, "sigma_max": SIGMA_MAX},
        "normalisation": {k: v.tolist() for k, v in stats.items()},
        "inputs": inputs.tolist(),
        "pi": rows(pi),
        "mu": rows(mu),
        "var": rows(var),
        "mean": rows(mean),
        "explained": rows(explained),
        "unexplained": rows(unexplained),
    }
    with open(f"{a.out}/expected.json", "w") as f:
        json.dump(expected, f, indent=1)
        f.write("\n")
    print(f"trained (NLL {loss:.3f}); fixtures in {a.out}")


if __name__ == "__main__":
    main()
