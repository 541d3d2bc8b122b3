//! A network whose sizes are known only at run time (host tools: the
//! trainer's `predict`, exporters). Same forward pass as [`crate::Network`],
//! bit for bit; the parameters are borrowed, the buffers caller-owned.

use crate::blob::{Dims, Header, SECTION_COUNT};
use crate::forward::{forward, Buffers, Params};
use crate::mixture::{log_density, map_component};
use crate::{BlobError, Buffer, Error};

/// A borrowed, validated set of parameters with run-time sizes.
///
/// ```
/// use mdn_core::{Blob, DynNetwork, DynPrediction, Network};
/// let net = Network::<2, 4, 4, 2, 1>::zeroed();
/// let mut bytes = vec![0u8; net.blob_len().unwrap()];
/// net.write_blob(&mut bytes).unwrap();
/// let blob = Blob::parse(&bytes).unwrap();
/// let values: Vec<f32> = blob.values().collect();
/// let dynet = DynNetwork::new(blob.header(), &values).unwrap();
/// let mut outputs = vec![0.0; dynet.output_len()];
/// let mut out = DynPrediction::new(&dynet, &mut outputs).unwrap();
/// let mut scratch = vec![0.0; dynet.scratch_len()];
/// dynet.evaluate(&[0.5, -1.0], &mut scratch, &mut out).unwrap();
/// assert_eq!(out.weights, [0.5, 0.5]);
/// assert_eq!(out.unexplained, [2.5]);
/// ```
#[derive(Clone, Copy, Debug)]
pub struct DynNetwork<'a> {
    header: Header,
    sections: [&'a [f32]; SECTION_COUNT],
}

/// Caller-owned output buffers of a [`DynNetwork`] evaluation: one slice
/// split by [`DynPrediction::new`], or six set by hand.
#[derive(Debug)]
pub struct DynPrediction<'o> {
    /// π, K values.
    pub weights: &'o mut [f32],
    /// μ, K·D values (`k·D + d`), output units.
    pub means: &'o mut [f32],
    /// Σ, K·D values, output units squared.
    pub variances: &'o mut [f32],
    /// Mixture mean, D values.
    pub mean: &'o mut [f32],
    /// Explained variance, D values.
    pub explained: &'o mut [f32],
    /// Unexplained variance, D values.
    pub unexplained: &'o mut [f32],
}

/// `(K, K·D, D)` of `d`, saturating.
fn output_sizes(d: &Dims) -> (usize, usize, usize) {
    let (k, o) = (d.mixtures as usize, d.outputs as usize);
    (k, k.saturating_mul(o), o)
}

impl<'a> DynNetwork<'a> {
    /// Wraps `values` (a blob's payload, the [`crate::blob::Section`]s in order)
    /// described by `header`.
    ///
    /// # Errors
    /// [`BlobError::InvalidField`] for impossible sizes, [`BlobError::Truncated`]
    /// / [`BlobError::TrailingBytes`] (counted in bytes) if `values` has the
    /// wrong length.
    pub fn new(header: &Header, values: &'a [f32]) -> Result<Self, BlobError> {
        let lens = header.dims.section_lens().ok_or(header.dims.invalid())?;
        let total: usize = lens.iter().sum();
        if values.len() != total {
            let (needed, found) = (total.saturating_mul(4), values.len().saturating_mul(4));
            return Err(if found < needed {
                BlobError::Truncated { needed, found }
            } else {
                BlobError::TrailingBytes { extra: found.saturating_sub(needed) }
            });
        }
        let mut sections: [&[f32]; SECTION_COUNT] = [&[]; SECTION_COUNT];
        let mut rest = values;
        for (s, &len) in sections.iter_mut().zip(&lens) {
            let (head, tail) = rest.split_at_checked(len).ok_or(header.dims.invalid())?;
            *s = head;
            rest = tail;
        }
        Ok(DynNetwork { header: *header, sections })
    }

    /// The network's sizes.
    pub fn dims(&self) -> Dims {
        self.header.dims
    }

    /// The blob header it came with.
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// Length of the scratch slice [`Self::evaluate`] needs: input + hidden1 + hidden2.
    pub fn scratch_len(&self) -> usize {
        let d = self.header.dims;
        (d.input as usize).saturating_add(d.hidden1 as usize).saturating_add(d.hidden2 as usize)
    }

    /// Length of the single output slice [`DynPrediction::new`] splits:
    /// `K + 2·K·D + 3·D`.
    pub fn output_len(&self) -> usize {
        let (k, kd, d) = output_sizes(&self.header.dims);
        k.saturating_add(kd.saturating_mul(2)).saturating_add(d.saturating_mul(3))
    }

    /// The last hidden layer's activations the last [`Self::evaluate`] left
    /// in `scratch` (its last `hidden2` values; the features a
    /// [`FeatureDensity`](crate::novelty::FeatureDensity) scores); empty if
    /// `scratch` is shorter than [`Self::scratch_len`].
    pub fn features<'s>(&self, scratch: &'s [f32]) -> &'s [f32] {
        let d = self.header.dims;
        let start = (d.input as usize).saturating_add(d.hidden1 as usize);
        scratch.get(start..self.scratch_len()).unwrap_or(&[])
    }

    /// One forward pass and decomposition into `out`.
    ///
    /// # Errors
    /// [`Error::BufferLength`] if `x`, `scratch` or a buffer of `out` has the
    /// wrong length; otherwise as [`crate::Network::evaluate`].
    pub fn evaluate(&self, x: &[f32], scratch: &mut [f32], out: &mut DynPrediction<'_>) -> Result<(), Error> {
        let d = self.header.dims;
        let (i, h1) = (d.input as usize, d.hidden1 as usize);
        let (k, _, o) = output_sizes(&d);
        for (buffer, found, expected) in
            [(Buffer::Input, x.len(), i), (Buffer::Scratch, scratch.len(), self.scratch_len())]
        {
            if found != expected {
                return Err(Error::BufferLength { buffer, expected, found });
            }
        }
        out.check_lengths(k, o)?;
        // `scratch.len()` is `i + h1 + h2` by the checks above; the checked
        // splits keep even that reasoning out of the panic paths.
        let scratch_error =
            Error::BufferLength { buffer: Buffer::Scratch, expected: self.scratch_len(), found: scratch.len() };
        let (z, rest) = scratch.split_at_mut_checked(i).ok_or(scratch_error)?;
        let (hidden1, hidden2) = rest.split_at_mut_checked(h1).ok_or(scratch_error)?;
        let params = Params { sections: self.sections, sigma_max: self.header.sigma_max };
        forward(&params, x, Buffers::new(z, hidden1, hidden2, out), crate::kernel::Isa::detect())
    }
}

impl<'o> DynPrediction<'o> {
    /// `Ok` if the buffers hold `k`, `k·d`, `k·d`, `d`, `d` and `d` values.
    pub(crate) fn check_lengths(&self, k: usize, d: usize) -> Result<(), Error> {
        let kd = k.saturating_mul(d);
        let checks = [
            (Buffer::Weights, self.weights.len(), k),
            (Buffer::Means, self.means.len(), kd),
            (Buffer::Variances, self.variances.len(), kd),
            (Buffer::Mean, self.mean.len(), d),
            (Buffer::Explained, self.explained.len(), d),
            (Buffer::Unexplained, self.unexplained.len(), d),
        ];
        for (buffer, found, expected) in checks {
            if found != expected {
                return Err(Error::BufferLength { buffer, expected, found });
            }
        }
        Ok(())
    }

    /// Splits `outputs`, [`DynNetwork::output_len`] values long, into the six
    /// buffers of an evaluation of `net` (in field order). Allocate the slice
    /// once and evaluate any number of inputs into it.
    ///
    /// # Errors
    /// [`Error::BufferLength`] ([`Buffer::Outputs`]) if `outputs` has another length.
    pub fn new(net: &DynNetwork<'_>, outputs: &'o mut [f32]) -> Result<Self, Error> {
        let (k, kd, d) = output_sizes(&net.header.dims);
        let wrong = Error::BufferLength { buffer: Buffer::Outputs, expected: net.output_len(), found: outputs.len() };
        if outputs.len() != net.output_len() {
            return Err(wrong);
        }
        let (weights, rest) = outputs.split_at_mut_checked(k).ok_or(wrong)?;
        let (means, rest) = rest.split_at_mut_checked(kd).ok_or(wrong)?;
        let (variances, rest) = rest.split_at_mut_checked(kd).ok_or(wrong)?;
        let (mean, rest) = rest.split_at_mut_checked(d).ok_or(wrong)?;
        let (explained, unexplained) = rest.split_at_mut_checked(d).ok_or(wrong)?;
        Ok(DynPrediction { weights, means, variances, mean, explained, unexplained })
    }

    /// Index of the largest weight (the lowest of tied ones), as
    /// [`crate::Mixture::map_component`].
    ///
    /// ```
    /// let (mut weights, mut means, mut variances) = ([0.2, 0.5, 0.5], [0.0; 3], [1.0; 3]);
    /// let (mut mean, mut explained, mut unexplained) = ([0.0], [0.0], [0.0]);
    /// let mut p = mdn_core::DynPrediction {
    ///     weights: &mut weights,
    ///     means: &mut means,
    ///     variances: &mut variances,
    ///     mean: &mut mean,
    ///     explained: &mut explained,
    ///     unexplained: &mut unexplained,
    /// };
    /// assert_eq!(p.map_component(), 1);
    /// p.weights[2] = 0.6;
    /// assert_eq!(p.map_component(), 2);
    /// ```
    pub fn map_component(&self) -> usize {
        map_component(self.weights)
    }

    /// `ln p(y)` of the mixture, as [`crate::Mixture::log_density`].
    ///
    /// ```
    /// // One component N(0, 1): ln p(0) = −ln √(2π).
    /// let (mut weights, mut means, mut variances) = ([1.0], [0.0], [1.0]);
    /// let (mut mean, mut explained, mut unexplained) = ([0.0], [0.0], [1.0]);
    /// let p = mdn_core::DynPrediction {
    ///     weights: &mut weights,
    ///     means: &mut means,
    ///     variances: &mut variances,
    ///     mean: &mut mean,
    ///     explained: &mut explained,
    ///     unexplained: &mut unexplained,
    /// };
    /// assert!((p.log_density(&[0.0])? + 0.918_938_5).abs() < 1e-6);
    /// assert!(p.log_density(&[f32::NAN]).is_err());
    /// # Ok::<(), mdn_core::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::NonFiniteInput`] for a NaN/∞ element of `y`.
    pub fn log_density(&self, y: &[f32]) -> Result<f32, Error> {
        log_density(self.weights, self.means, self.variances, y)
    }
}
