//! The network type: compile-time sizes, weights, and the forward pass.

use crate::blob::{self, Blob, Dims, Header, Metadata, SECTION_COUNT};
use crate::forward::{forward_masked, Buffers, Mask, Params};
use crate::mixture::{Mixture, Uncertainty};
use crate::parts::NetworkParts;
use crate::{BlobError, DynPrediction, Error};

/// An `Option<T>` whose all-zero bytes are `None`: a flag and a value (the
/// value is zero when the flag is clear), so that all-zero bytes are a
/// valid network.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Optional<T> {
    set: bool,
    value: T,
}

impl<T: Copy> Optional<T> {
    /// The option.
    pub(crate) const fn get(self) -> Option<T> {
        if self.set {
            Some(self.value)
        } else {
            None
        }
    }
}

impl Optional<f32> {
    /// None.
    pub(crate) const NONE: Self = Optional { set: false, value: 0.0 };
    /// `o`, stored.
    pub(crate) const fn of(o: Option<f32>) -> Self {
        match o {
            Some(value) => Optional { set: true, value },
            None => Self::NONE,
        }
    }
}

impl Optional<u64> {
    /// None.
    pub(crate) const NONE: Self = Optional { set: false, value: 0 };
    /// `o`, stored.
    pub(crate) const fn of(o: Option<u64>) -> Self {
        match o {
            Some(value) => Optional { set: true, value },
            None => Self::NONE,
        }
    }
}

/// A Mixture Density Network `IN → H1 → H2 → (K logits, K·D means, K·D raw
/// variances)` with tanh hidden layers, all sizes fixed at compile time.
///
/// The paper's network is `Network<7, 256, 256, 10, 2>`:
/// [`Network::PARAMETERS`] = 80 690 weights, 322 760 bytes as f32.
///
/// The storage is private, so every network made in safe code passed the
/// loader's checks. A
/// network is loaded at run time into caller-owned memory with
/// [`Network::load_into`], lives in a `static` in flash (see
/// [`crate::codegen`], whose expressions the compiler checks through
/// [`Network::from_parts`]), or is built from [`crate::NetworkParts`] (the
/// same checks). The weights are read back in their stored, tiled layout
/// ([`Network::section`], [`Network::to_parts`]; [`crate::layout`] says
/// where each weight is). The evaluator also guards its outputs, so no
/// weights make it return NaN.
///
/// All-zero bytes are a valid (empty) value of this type: zero weights,
/// zero normalisation, no threshold, untrained provenance. It fails the
/// loader's checks (no blob holds it) and evaluates without panicking, to
/// an error. Caller-owned storage can be
/// made valid in place so, before [`Network::load_into`] fills it (the C
/// API does); a test keeps this true.
#[derive(Clone, Debug, PartialEq)]
pub struct Network<const IN: usize, const H1: usize, const H2: usize, const K: usize, const D: usize> {
    /// Mean of each raw input feature (z-score).
    pub(crate) input_mean: [f32; IN],
    /// Standard deviation of each raw input feature (> 0).
    pub(crate) input_std: [f32; IN],
    /// Output de-normalisation mean (0 when outputs were not normalised).
    pub(crate) output_mean: [f32; D],
    /// Output de-normalisation std (1 when outputs were not normalised).
    pub(crate) output_std: [f32; D],
    /// First layer weights (`IN × H1`, tiled).
    pub(crate) w1: [[f32; H1]; IN],
    /// First layer biases.
    pub(crate) b1: [f32; H1],
    /// Second layer weights (`H1 × H2`, tiled).
    pub(crate) w2: [[f32; H2]; H1],
    /// Second layer biases.
    pub(crate) b2: [f32; H2],
    /// Mixture-logit head weights (`H2 × K`, tiled).
    pub(crate) logit_w: [[f32; K]; H2],
    /// Mixture-logit head biases.
    pub(crate) logit_b: [f32; K],
    /// Mean head weights (`H2 × K·D`, tiled; output `k·D + d` is μ_kd).
    pub(crate) mean_w: [[[f32; D]; K]; H2],
    /// Mean head biases.
    pub(crate) mean_b: [[f32; D]; K],
    /// Raw-variance head weights (`H2 × K·D`, tiled, like `mean_w`).
    pub(crate) var_w: [[[f32; D]; K]; H2],
    /// Raw-variance head biases.
    pub(crate) var_b: [[f32; D]; K],
    /// σ_max of paper eq. 3 (normalised units).
    pub(crate) sigma_max: f32,
    /// Calibrated safe-mode threshold on ln(explained variance), if any.
    pub(crate) safe_threshold: Optional<f32>,
    /// Provenance from the blob.
    pub(crate) meta: Metadata,
}

/// Caller-owned activation memory for one evaluation: `4 · (H1 + H2)` bytes
/// (2 KiB for the paper's network). Keep one per control task.
#[derive(Clone, Debug)]
pub struct Scratch<const H1: usize, const H2: usize> {
    h1: [f32; H1],
    h2: [f32; H2],
}

impl<const H1: usize, const H2: usize> Scratch<H1, H2> {
    /// Size of the scratch in bytes.
    pub const SIZE_BYTES: usize = core::mem::size_of::<Self>();

    /// Zeroed scratch (usable in `static` and `const`).
    pub const fn new() -> Self {
        Scratch { h1: [0.0; H1], h2: [0.0; H2] }
    }

    /// The last hidden layer's activations (`tanh`, each in `[−1, 1]`) of
    /// the last evaluation that used this scratch: the features a
    /// [`FeatureDensity`](crate::novelty::FeatureDensity) scores, with no
    /// second pass. Zero before the first; after an evaluation that
    /// returned an error they may be partial.
    pub const fn features(&self) -> &[f32; H2] {
        &self.h2
    }
}

impl<const H1: usize, const H2: usize> Default for Scratch<H1, H2> {
    fn default() -> Self {
        Self::new()
    }
}

/// One prediction: the mixture and its variance decomposition, both in raw
/// output units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction<const K: usize, const D: usize> {
    /// π, μ, Σ.
    pub mixture: Mixture<K, D>,
    /// Mean, explained, unexplained (and, by methods, total) variance.
    pub uncertainty: Uncertainty<D>,
}

impl<const IN: usize, const H1: usize, const H2: usize, const K: usize, const D: usize> Network<IN, H1, H2, K, D> {
    /// Trainable parameters (weights and biases).
    pub const PARAMETERS: usize = H1 * (IN + 1) + H2 * (H1 + 1) + (K + 2 * K * D) * (H2 + 1);
    /// Multiply-adds per forward pass.
    pub const MACS: usize = H1 * IN + H2 * H1 + (K + 2 * K * D) * H2;
    /// The sizes as a blob's [`Dims`].
    pub const DIMS: Dims = Dims::of(IN, H1, H2, K, D);

    /// All-zero weights, unit normalisation, σ_max = 5. Usable in `const`
    /// and `static` items (e.g. as the RAM destination of [`Self::load_into`]).
    pub const fn zeroed() -> Self {
        Self::assemble(NetworkParts::zeroed())
    }

    /// The network of `parts`, if they pass the loader's checks (σ_max
    /// finite and > 0, a finite threshold, every value finite, both
    /// standard deviations > 0). A `const fn`, so that a flash `static`
    /// built from parts ([`crate::codegen`]) is checked by the compiler.
    ///
    /// ```
    /// use mdn_core::{BlobError, Field, Network, NetworkParts};
    /// let parts = NetworkParts::<2, 4, 4, 2, 1> { mean_b: [[-1.0], [1.0]], ..NetworkParts::zeroed() };
    /// let net = Network::from_parts(parts.clone())?;
    /// assert_eq!(net.to_parts(), parts);
    /// let bad = NetworkParts::<2, 4, 4, 2, 1> { input_std: [1.0, 0.0], ..NetworkParts::zeroed() };
    /// assert!(matches!(Network::from_parts(bad), Err(BlobError::InvalidField(Field::NormStd { index: 1, .. }))));
    /// # Ok::<(), BlobError>(())
    /// ```
    ///
    /// # Errors
    /// The loader's error for the first failed check.
    pub const fn from_parts(parts: NetworkParts<IN, H1, H2, K, D>) -> Result<Self, BlobError> {
        match parts.check() {
            Ok(()) => Ok(Self::assemble(parts)),
            Err(e) => Err(e),
        }
    }

    /// The network of `parts`, unchecked: for [`Self::zeroed`] (whose parts
    /// pass) and [`Self::from_parts`] (after the checks).
    const fn assemble(parts: NetworkParts<IN, H1, H2, K, D>) -> Self {
        let NetworkParts {
            input_mean,
            input_std,
            output_mean,
            output_std,
            w1_tiled,
            b1,
            w2_tiled,
            b2,
            logit_w_tiled,
            logit_b,
            mean_w_tiled,
            mean_b,
            var_w_tiled,
            var_b,
            sigma_max,
            safe_threshold,
            meta,
        } = parts;
        Network {
            input_mean,
            input_std,
            output_mean,
            output_std,
            w1: w1_tiled,
            b1,
            w2: w2_tiled,
            b2,
            logit_w: logit_w_tiled,
            logit_b,
            mean_w: mean_w_tiled,
            mean_b,
            var_w: var_w_tiled,
            var_b,
            sigma_max,
            safe_threshold: Optional::<f32>::of(safe_threshold),
            meta,
        }
    }

    /// A copy of the storage ([`Network::from_parts`] gives the network back).
    pub fn to_parts(&self) -> NetworkParts<IN, H1, H2, K, D> {
        NetworkParts {
            input_mean: self.input_mean,
            input_std: self.input_std,
            output_mean: self.output_mean,
            output_std: self.output_std,
            w1_tiled: self.w1,
            b1: self.b1,
            w2_tiled: self.w2,
            b2: self.b2,
            logit_w_tiled: self.logit_w,
            logit_b: self.logit_b,
            mean_w_tiled: self.mean_w,
            mean_b: self.mean_b,
            var_w_tiled: self.var_w,
            var_b: self.var_b,
            sigma_max: self.sigma_max,
            safe_threshold: self.safe_threshold.get(),
            meta: self.meta,
        }
    }

    /// Mean of each raw input feature (the z-score's).
    pub const fn input_mean(&self) -> &[f32; IN] {
        &self.input_mean
    }

    /// Standard deviation of each raw input feature (> 0).
    pub const fn input_std(&self) -> &[f32; IN] {
        &self.input_std
    }

    /// Output de-normalisation mean.
    pub const fn output_mean(&self) -> &[f32; D] {
        &self.output_mean
    }

    /// Output de-normalisation std (> 0).
    pub const fn output_std(&self) -> &[f32; D] {
        &self.output_std
    }

    /// σ_max of paper eq. 3 (normalised units).
    pub const fn sigma_max(&self) -> f32 {
        self.sigma_max
    }

    /// The calibrated safe-mode threshold on ln(explained variance), if the
    /// blob has one.
    pub const fn safe_threshold(&self) -> Option<f32> {
        self.safe_threshold.get()
    }

    /// Provenance from the blob.
    pub const fn meta(&self) -> &Metadata {
        &self.meta
    }

    /// Header describing this network.
    pub fn header(&self) -> Header {
        Header {
            dims: Self::DIMS,
            activation: blob::Activation::Tanh,
            sigma_max: self.sigma_max,
            safe_threshold: self.safe_threshold.get(),
            meta: self.meta,
        }
    }

    /// Validates `bytes` and, only if every check passes, overwrites `self`
    /// with the blob's network. On error `self` is unchanged.
    ///
    /// `self` can be a `static`, a `Box` or a local: the evaluator needs no
    /// other memory for the weights.
    ///
    /// ```
    /// use mdn_core::{BlobError, Network};
    ///
    /// // A blob, as the trainer would write it (here: of a hand-set network).
    /// use mdn_core::NetworkParts;
    /// let parts = NetworkParts { mean_b: [[-1.0], [1.0]], ..NetworkParts::zeroed() };
    /// let source = Network::<2, 4, 4, 2, 1>::from_parts(parts)?;
    /// let mut bytes = vec![0u8; source.blob_len()?];
    /// source.write_blob(&mut bytes)?;
    ///
    /// let mut net = Network::<2, 4, 4, 2, 1>::zeroed();
    /// net.load_into(&bytes)?;
    /// assert_eq!(net, source);
    ///
    /// // A damaged blob is refused and leaves the network as it was.
    /// let last = bytes.len() - 5; // the last payload byte
    /// bytes[last] ^= 1;
    /// assert!(matches!(net.load_into(&bytes), Err(BlobError::ChecksumMismatch { .. })));
    /// assert_eq!(net, source);
    /// # Ok::<(), BlobError>(())
    /// ```
    ///
    /// # Errors
    /// Any [`BlobError`] of [`Blob::parse`], or [`BlobError::ShapeMismatch`]
    /// if the blob's sizes differ from this type's.
    pub fn load_into(&mut self, bytes: &[u8]) -> Result<(), BlobError> {
        let blob = Blob::parse(bytes)?;
        let h = blob.header();
        h.dims.expect(&Self::DIMS)?;
        let mut values = blob.values();
        for section in self.sections_mut() {
            for (d, v) in section.iter_mut().zip(&mut values) {
                *d = v;
            }
        }
        self.sigma_max = h.sigma_max;
        self.safe_threshold = Optional::<f32>::of(h.safe_threshold);
        self.meta = h.meta;
        Ok(())
    }

    /// Bytes [`Self::write_blob`] needs.
    pub fn blob_len(&self) -> Result<usize, BlobError> {
        blob::encoded_len(&self.header())
    }

    /// Encodes the network as a blob into `out`; returns the bytes written.
    ///
    /// # Errors
    /// See [`blob::write`].
    pub fn write_blob(&self, out: &mut [u8]) -> Result<usize, BlobError> {
        blob::write(&self.header(), self.sections().into_iter().flatten().copied(), out)
    }

    /// The values of one payload section: the field holding it, flattened in
    /// storage order (as [`Blob::section`] reads it from a blob).
    pub fn section(&self, section: blob::Section) -> &[f32] {
        self.sections().get(section as usize).copied().unwrap_or(&[])
    }

    /// The payload sections, in [`blob::Section::ALL`] order.
    pub(crate) fn sections(&self) -> [&[f32]; SECTION_COUNT] {
        [
            &self.input_mean,
            &self.input_std,
            &self.output_mean,
            &self.output_std,
            self.w1.as_flattened(),
            &self.b1,
            self.w2.as_flattened(),
            &self.b2,
            self.logit_w.as_flattened(),
            &self.logit_b,
            self.mean_w.as_flattened().as_flattened(),
            self.mean_b.as_flattened(),
            self.var_w.as_flattened().as_flattened(),
            self.var_b.as_flattened(),
        ]
    }

    fn sections_mut(&mut self) -> [&mut [f32]; SECTION_COUNT] {
        [
            &mut self.input_mean,
            &mut self.input_std,
            &mut self.output_mean,
            &mut self.output_std,
            self.w1.as_flattened_mut(),
            &mut self.b1,
            self.w2.as_flattened_mut(),
            &mut self.b2,
            self.logit_w.as_flattened_mut(),
            &mut self.logit_b,
            self.mean_w.as_flattened_mut().as_flattened_mut(),
            self.mean_b.as_flattened_mut(),
            self.var_w.as_flattened_mut().as_flattened_mut(),
            self.var_b.as_flattened_mut(),
        ]
    }

    /// One forward pass and the variance decomposition.
    ///
    /// `x` holds raw features (the blob's z-score is applied here; normalised
    /// values are clamped to `±`[`NORM_CLAMP`](crate::NORM_CLAMP)). Means and variances come
    /// back in raw output units.
    ///
    /// # Errors
    /// [`Error::NonFiniteInput`] if any feature is NaN or ±∞ (checked before
    /// any arithmetic); [`Error::NonFiniteOutput`] if the result would hold a
    /// NaN or ±∞ (only possible with extreme weights). Never panics.
    pub fn evaluate(&self, x: &[f32; IN], scratch: &mut Scratch<H1, H2>) -> Result<Prediction<K, D>, Error> {
        self.evaluate_with(crate::kernel::Isa::detect(), x, scratch)
    }

    /// [`Self::evaluate`] into caller-owned buffers (`out`: K, K·D, K·D, D,
    /// D and D values), so that the prediction is written where the caller
    /// keeps it, with no copy through the stack (the C API evaluates so).
    ///
    /// # Errors
    /// [`Error::BufferLength`] for a buffer of another length, otherwise as
    /// [`Self::evaluate`]. After an error the buffers hold partial values.
    pub fn evaluate_into(
        &self,
        x: &[f32; IN],
        scratch: &mut Scratch<H1, H2>,
        out: &mut DynPrediction<'_>,
    ) -> Result<(), Error> {
        self.evaluate_into_with(crate::kernel::Isa::detect(), x, scratch, out)
    }

    /// [`Self::evaluate`] by the dense kernels `isa` (the same bits whichever
    /// runs): for tests and benchmarks that compare them, through
    /// `__kernels::evaluate_with`.
    pub(crate) fn evaluate_with(
        &self,
        isa: crate::kernel::Isa,
        x: &[f32; IN],
        scratch: &mut Scratch<H1, H2>,
    ) -> Result<Prediction<K, D>, Error> {
        let mut mixture = Mixture { weights: [0.0; K], means: [[0.0; D]; K], variances: [[0.0; D]; K] };
        let mut u = Uncertainty { mean: [0.0; D], explained: [0.0; D], unexplained: [0.0; D] };
        let mut out = DynPrediction {
            weights: &mut mixture.weights,
            means: mixture.means.as_flattened_mut(),
            variances: mixture.variances.as_flattened_mut(),
            mean: &mut u.mean,
            explained: &mut u.explained,
            unexplained: &mut u.unexplained,
        };
        self.evaluate_into_with(isa, x, scratch, &mut out)?;
        Ok(Prediction { mixture, uncertainty: u })
    }

    fn evaluate_into_with(
        &self,
        isa: crate::kernel::Isa,
        x: &[f32; IN],
        scratch: &mut Scratch<H1, H2>,
        out: &mut DynPrediction<'_>,
    ) -> Result<(), Error> {
        self.evaluate_masked(isa, x, scratch, out, None)
    }

    /// [`Self::evaluate_into`] by the kernels `isa`, with `mask`, if any,
    /// applied to each hidden layer after its `tanh` (a dropout pass).
    pub(crate) fn evaluate_masked(
        &self,
        isa: crate::kernel::Isa,
        x: &[f32; IN],
        scratch: &mut Scratch<H1, H2>,
        out: &mut DynPrediction<'_>,
        mask: Option<Mask<'_>>,
    ) -> Result<(), Error> {
        out.check_lengths(K, D)?;
        let mut z = [0.0f32; IN];
        let params = Params { sections: self.sections(), sigma_max: self.sigma_max };
        forward_masked(&params, x, Buffers::new(&mut z, &mut scratch.h1, &mut scratch.h2, out), isa, mask)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::tiled_index;

    type Tiny = Network<2, 3, 4, 2, 1>;

    #[test]
    fn the_safe_threshold_is_the_parts_one() {
        let net = Tiny::from_parts(NetworkParts { safe_threshold: Some(-2.5), ..NetworkParts::zeroed() }).unwrap();
        assert_eq!(net.safe_threshold(), Some(-2.5));
    }

    #[test]
    #[allow(unsafe_code)]
    fn all_zero_bytes_are_an_empty_network() {
        // SAFETY: this is the guarantee the type documents; the test keeps it
        // true (a field whose zero bytes are no value would read as another).
        let net: Tiny = unsafe { core::mem::zeroed() };
        let zero = NetworkParts { input_std: [0.0; 2], output_std: [0.0; 1], sigma_max: 0.0, ..NetworkParts::zeroed() };
        assert_eq!(net.to_parts(), zero);
        assert_eq!((net.safe_threshold(), *net.meta()), (None, Metadata::UNTRAINED));
        type Q = crate::fixed::QNetwork<2, 3, 4, 2, 1>;
        // SAFETY: as above, for the fixed-point network.
        let q: Q = unsafe { core::mem::zeroed() };
        let parts = q.to_parts();
        assert_eq!((parts.safe_threshold_q32, parts.meta, parts.sigma_max_q16), (None, Metadata::UNTRAINED, 0));
        assert!(parts.input_scale.iter().chain(parts.b1.iter()).all(|&v| v == 0));
    }

    #[test]
    fn from_parts_agrees_with_the_loader() {
        // Each change breaks one check; from_parts and the loader (through a
        // blob written without the writer's checks) name the same error.
        let breaks: [fn(&mut NetworkParts<2, 3, 4, 2, 1>); 5] = [
            |p| p.b2[1] = f32::NAN,
            |p| p.w2_tiled[0][2] = f32::INFINITY,
            |p| p.input_std[1] = 0.0,
            |p| p.output_std[0] = -2.0,
            |p| p.sigma_max = -1.0,
        ];
        for (i, change) in breaks.iter().enumerate() {
            let mut p = NetworkParts::zeroed();
            p.mean_b = [[0.5], [-0.5]];
            change(&mut p);
            let from_parts = Tiny::from_parts(p.clone()).unwrap_err();
            let header = Header {
                dims: Tiny::DIMS,
                activation: blob::Activation::Tanh,
                sigma_max: p.sigma_max.max(1.0),
                safe_threshold: None,
                meta: p.meta,
            };
            let values: Vec<f32> = p.sections().concat();
            let mut bytes = vec![0u8; blob::encoded_len(&header).unwrap()];
            if p.sigma_max > 0.0 {
                // The writer would refuse the values; write them unchecked.
                let payload = values.len() * 4;
                blob::write_frame(&header, blob::FORMAT_VERSION, payload, &mut bytes, |out| {
                    for (c, v) in out.chunks_exact_mut(4).zip(&values) {
                        c.copy_from_slice(&v.to_le_bytes());
                    }
                    Ok(())
                })
                .unwrap();
                let loaded = Tiny::zeroed().load_into(&bytes).unwrap_err();
                assert_eq!(from_parts, loaded, "change {i}");
            } else {
                assert_eq!(from_parts, BlobError::InvalidField(crate::Field::SigmaMax { value: -1.0 }), "change {i}");
            }
        }
    }

    #[test]
    fn sizes_of_the_paper_network() {
        assert_eq!(crate::PaperNetwork::PARAMETERS, 80_690);
        assert_eq!(crate::PaperNetwork::MACS, 80_128);
        assert_eq!(Scratch::<256, 256>::SIZE_BYTES, 2048);
        assert_eq!(crate::PaperNetwork::DIMS.parameters(), Some(80_690));
    }

    /// Each of the six caller-owned buffers is checked, and named when short.
    #[test]
    fn evaluate_into_names_a_buffer_of_the_wrong_length() {
        use crate::error::Buffer;
        let net = Tiny::zeroed();
        let buffers =
            [Buffer::Weights, Buffer::Means, Buffer::Variances, Buffer::Mean, Buffer::Explained, Buffer::Unexplained];
        let lens = [2, 2, 2, 1, 1, 1]; // K, K·D, K·D, D, D, D
        for (short, buffer) in buffers.into_iter().enumerate() {
            let mut v: [Vec<f32>; 6] = core::array::from_fn(|i| vec![0.0; lens[i] - usize::from(i == short)]);
            let [w, m, var, mean, e, u] = &mut v;
            let mut out = DynPrediction { weights: w, means: m, variances: var, mean, explained: e, unexplained: u };
            let expected = lens[short];
            let want = Err(Error::BufferLength { buffer, expected, found: expected - 1 });
            assert_eq!(net.evaluate_into(&[0.0; 2], &mut Scratch::new(), &mut out), want);
        }
    }

    #[test]
    fn hand_computed_forward_pass() {
        let mut net = Tiny::zeroed();
        net.input_mean = [1.0, 0.0];
        net.input_std = [2.0, 1.0];
        // hidden1 unit 0 = tanh(z0), unit 1 = tanh(z1), unit 2 = 0.
        net.w1.as_flattened_mut()[tiled_index(2, 3, 0, 0).unwrap()] = 1.0;
        net.w1.as_flattened_mut()[tiled_index(2, 3, 1, 1).unwrap()] = 1.0;
        // hidden2 unit 0 = tanh(h1_0)
        net.w2.as_flattened_mut()[tiled_index(3, 4, 0, 0).unwrap()] = 1.0;
        // logits: (h2_0, −h2_0); means μ0 = h2_0 + 1, μ1 = −1.
        net.logit_w.as_flattened_mut()[tiled_index(4, 2, 0, 0).unwrap()] = 1.0;
        net.logit_w.as_flattened_mut()[tiled_index(4, 2, 0, 1).unwrap()] = -1.0;
        net.mean_w.as_flattened_mut().as_flattened_mut()[tiled_index(4, 2, 0, 0).unwrap()] = 1.0;
        net.mean_b = [[1.0], [-1.0]];
        net.var_b = [[0.0], [f32::MAX]]; // Σ0 = 5·sigmoid(0) = 2.5, Σ1 = 5·sigmoid(80)
        assert_eq!(net.sigma_max(), 5.0, "the zeroed network's σ_max");
        net.output_mean = [10.0];
        net.output_std = [2.0];

        let x = [3.0, 0.5]; // z = (1, 0.5)
        let p = net.evaluate(&x, &mut Scratch::new()).unwrap();
        let h2 = (1.0f64).tanh().tanh();
        let e = (2.0 * h2).exp();
        let (p0, p1) = (e / (1.0 + e), 1.0 / (1.0 + e));
        let (m0, m1) = ((h2 + 1.0) * 2.0 + 10.0, -2.0 + 10.0); // μ·std + mean
        let (v0, v1) = (2.5 * 4.0, 5.0 / (1.0 + (-80.0f64).exp()) * 4.0);
        let close = |a: f32, b: f64| assert!((a as f64 - b).abs() < 1e-5 * b.abs().max(1.0), "{a} vs {b}");
        close(p.mixture.weights[0], p0);
        close(p.mixture.weights[1], p1);
        close(p.mixture.means[0][0], m0);
        close(p.mixture.means[1][0], m1);
        close(p.mixture.variances[0][0], v0);
        close(p.mixture.variances[1][0], v1);
        let mean = p0 * m0 + p1 * m1;
        close(p.uncertainty.mean[0], mean);
        close(p.uncertainty.explained[0], p0 * (m0 - mean).powi(2) + p1 * (m1 - mean).powi(2));
        close(p.uncertainty.unexplained[0], p0 * v0 + p1 * v1);
    }

    #[test]
    fn non_finite_inputs_are_typed_errors() {
        let net = Tiny::zeroed();
        let mut s = Scratch::new();
        assert_eq!(net.evaluate(&[0.0, f32::NAN], &mut s), Err(Error::NonFiniteInput { index: 1 }));
        assert_eq!(net.evaluate(&[f32::INFINITY, 0.0], &mut s), Err(Error::NonFiniteInput { index: 0 }));
        assert_eq!(net.evaluate(&[f32::NEG_INFINITY, 0.0], &mut s), Err(Error::NonFiniteInput { index: 0 }));
    }

    #[test]
    fn huge_finite_inputs_saturate_instead_of_overflowing() {
        let mut net = Tiny::zeroed();
        net.w1.as_flattened_mut().iter_mut().for_each(|w| *w = 3.0e38);
        net.input_std = [1e-30, 1e-30];
        let p = net.evaluate(&[f32::MAX, -f32::MAX], &mut Scratch::new());
        // w·z overflows to ±∞ and ∞ − ∞ = NaN inside: reported, not returned.
        match p {
            Ok(p) => assert!(p.mixture.is_finite() && p.uncertainty.is_finite()),
            Err(e) => assert_eq!(e, Error::NonFiniteOutput),
        }
        let mut net = Tiny::zeroed();
        net.input_std = [1e-30, 1e-30];
        net.w1.as_flattened_mut().iter_mut().for_each(|w| *w = 1.0);
        let p = net.evaluate(&[f32::MAX, 1.0], &mut Scratch::new()).unwrap();
        assert!(p.uncertainty.is_finite());
    }

    #[test]
    fn extreme_head_weights_give_non_finite_output_error() {
        let mut net = Tiny::zeroed();
        net.b2 = [0.5; 4];
        net.b1 = [0.5; 3];
        net.w2.as_flattened_mut().iter_mut().for_each(|w| *w = 1.0);
        net.mean_w.as_flattened_mut().as_flattened_mut().iter_mut().for_each(|w| *w = f32::MAX);
        assert_eq!(net.evaluate(&[0.0, 0.0], &mut Scratch::new()), Err(Error::NonFiniteOutput));
    }
}
