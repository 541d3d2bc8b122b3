"""mdn-core's Mixture Density Network evaluator for Python.

Load a weight blob (made by ``mdn-train train`` or ``mdn-train import``) and
evaluate numpy rows: the mixture (weights, means, variances), its mean and
MAP prediction, and the paper's sampling-free split of the variance into
explained (epistemic) and unexplained (aleatoric), per output and summed.
The numbers are those of ``mdn-train predict``, bit for bit: the same
evaluator in f32, the same sums in f64.

>>> import numpy as np, ualfd
>>> net = ualfd.Network.load("models/mdn_k10.blob")          # doctest: +SKIP
>>> p = net.evaluate(np.zeros((3, net.inputs), np.float32))  # doctest: +SKIP
>>> p.ln_explained_sum > net.threshold                       # doctest: +SKIP
array([False, False, False])

Errors: ``ualfd.BlobError`` (a blob mdn-core refuses; ``.kind`` names
mdn-core's error, e.g. ``"ChecksumMismatch"``), ``ualfd.EvaluationError``
(a row that cannot be evaluated; ``.row``), both ``ualfd.UalfdError``;
``ValueError`` for an array of the wrong shape; ``OSError`` for a file that
cannot be read.
"""

from dataclasses import dataclass
from os import PathLike
from typing import Optional, Union

import numpy as np

from ._ualfd import BlobError, EvaluationError, UalfdError, __version__
from ._ualfd import Network as _Native

__all__ = ["Network", "Prediction", "Provenance", "BlobError", "EvaluationError", "UalfdError", "__version__"]


@dataclass(frozen=True)
class Provenance:
    """Where a blob came from: its header's metadata."""

    kind: str
    """``mdn``, ``density``, ``regnet``, ``mc-dropout`` or ``untrained``."""
    seed: int
    """Seed of the training run (0 for an import)."""
    data_hash: int
    """FNV-1a 64 of the training data (of the ONNX file for an import)."""
    note: str
    """Free text, at most 32 bytes."""


@dataclass(frozen=True)
class Prediction:
    """The outputs for N rows (without the N axis for a single row).

    K components, D outputs; float32 as mdn-core computes them, except the
    totals and sums, which are float64 sums of the float32 values.
    """

    weights: np.ndarray
    """π, [N, K]."""
    means: np.ndarray
    """μ, [N, K, D], output units."""
    variances: np.ndarray
    """Σ, [N, K, D], output units squared."""
    mean: np.ndarray
    """Mixture mean Σ π μ, [N, D]."""
    map: np.ndarray
    """Means of the heaviest component, [N, D]."""
    explained: np.ndarray
    """Explained variance V(E[y|x,k]) (epistemic), [N, D]."""
    unexplained: np.ndarray
    """Unexplained variance E[V(y|x,k)] (aleatoric), [N, D]."""
    total: np.ndarray
    """explained + unexplained, [N, D], float64."""
    explained_sum: np.ndarray
    """Explained variance summed over the outputs, [N], float64."""
    unexplained_sum: np.ndarray
    """Unexplained variance summed over the outputs, [N], float64."""
    total_sum: np.ndarray
    """Their sum, [N], float64."""
    ln_explained_sum: np.ndarray
    """ln of the explained sum, [N], float64: UALfD's gate signal."""


class Network:
    """A network from an f32 weight blob, validated as every loader of the
    project validates it (magic, version, sizes, CRC-32, finite weights)."""

    def __init__(self, native: _Native):
        self._native = native
        # Sizes: inputs -> hidden1 -> hidden2 (tanh) -> K mixtures of D outputs.
        self.inputs, self.hidden1, self.hidden2, self.mixtures, self.outputs = native.sizes

    @classmethod
    def load(cls, path: Union[str, PathLike]) -> "Network":
        """Reads the blob at ``path``; ``BlobError`` if mdn-core refuses it."""
        return cls(_Native.load(path))

    @classmethod
    def from_bytes(cls, data: bytes) -> "Network":
        """Validates a blob given as bytes; ``BlobError`` if mdn-core refuses it."""
        return cls(_Native.from_bytes(bytes(data)))

    @property
    def sigma_max(self) -> float:
        """σ_max of the variance head."""
        return self._native.sigma_max

    @property
    def threshold(self) -> Optional[float]:
        """The calibrated safe-mode threshold on ``ln_explained_sum`` (None if the blob has none)."""
        return self._native.threshold

    @property
    def provenance(self) -> Provenance:
        """The blob's metadata."""
        return Provenance(*self._native.provenance)

    def evaluate(self, x) -> Prediction:
        """Evaluates the rows of ``x`` ([N, inputs], or one row [inputs]); any
        real dtype, converted to float32 as the ECU sees it."""
        a = np.asarray(x)
        if a.dtype.kind not in "fiu":
            raise ValueError(f"x has dtype {a.dtype}; expected real numbers")
        single = a.ndim == 1
        a = np.ascontiguousarray(np.atleast_2d(a), dtype=np.float32)
        if a.ndim != 2 or a.shape[1] != self.inputs:
            raise ValueError(f"x has shape {np.shape(x)}; expected [N, {self.inputs}] or [{self.inputs}]")
        out = self._native.evaluate(a)
        if single:
            out = {k: v[0] for k, v in out.items()}
        return Prediction(**out)

    def __repr__(self) -> str:
        p = self.provenance
        return (
            f"Network({self.inputs} -> {self.hidden1} -> {self.hidden2} (tanh) -> K = {self.mixtures}, "
            f"D = {self.outputs}; {p.kind}, threshold {self.threshold})"
        )
