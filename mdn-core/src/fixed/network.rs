//! The integer network type and its forward pass with the variance
//! decomposition (formats in the [module docs](super)).

use crate::blob::{Activation, Dims, Header, Metadata};
use crate::fixed::activation::{
    requantise_i32, round_shift, round_shift_i32, saturate_i16, saturate_i32, sigmoid_q30, softmax_q15, tanh_q15, Q_IN,
};
use crate::fixed::blob::{self as qblob, QBlob, QSection, LAYERS};
use crate::fixed::kernel::dense_q;
use crate::fixed::parts::QNetworkParts;
use crate::network::Optional;
use crate::BlobError;

/// One layer of a [`QNetwork`] as stored ([`QNetwork::layers`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct QLayer<'a> {
    /// `inputs × outputs` weights, output-major ([`crate::layout::qweight_index`]).
    pub weights_output_major: &'a [i16],
    /// One bias per output, Q(e + 12) in the first layer, Q(e + 15) after.
    pub biases: &'a [i32],
    /// One weight exponent per output.
    pub exponents: &'a [i32],
}

/// Fraction bits of raw inputs and output means (Q16.16).
pub const Q_RAW: u32 = 16;
/// Fraction bits of the normalised network input (Q3.12, |z| ≤ 8).
pub const Q_Z: u32 = 12;
/// Fraction bits of hidden activations (Q15).
pub const Q_HIDDEN: u32 = 15;
/// Fraction bits of mixture weights (Q15: 1.0 = 32768).
pub const Q_WEIGHT: u32 = 15;
/// Fraction bits of variances (Q32, `u64`).
pub const Q_VAR: u32 = 32;

/// An integer-only MDN `IN → H1 → H2 → heads`, sizes fixed at compile time;
/// the fixed-point twin of [`crate::Network`]. Load it with
/// [`QNetwork::load_into`] from a fixed-point blob ([`crate::fixed::blob`]),
/// or build it with [`QNetwork::from_parts`] (the loader's checks, in a
/// `const fn`: what [`crate::codegen::write_qexpr`] writes). The storage is
/// private, so no network skips the check that its accumulators cannot
/// overflow. As for [`crate::Network`], all-zero bytes are a valid (empty)
/// value.
///
/// `repr(C)`, so that every `i16` weight array follows an `i32` array and
/// starts on a 4-byte boundary: the `SMLAD` kernel of Armv7E-M cores needs
/// word-aligned weights.
#[derive(Clone, Debug, PartialEq)]
#[repr(C)]
pub struct QNetwork<const IN: usize, const H1: usize, const H2: usize, const K: usize, const D: usize> {
    /// Raw feature means, Q16.16.
    pub(crate) input_offset: [i32; IN],
    /// Normalisation multipliers (> 0).
    pub(crate) input_scale: [i32; IN],
    /// Normalisation shifts (0..=62).
    pub(crate) input_shift: [i32; IN],
    /// Output means, Q16.16.
    pub(crate) output_offset: [i32; D],
    /// Output stds, Q16.16 (> 0).
    pub(crate) output_scale: [i32; D],
    /// First layer weights, output-major ([`crate::layout`]).
    pub(crate) w1: [[i16; H1]; IN],
    /// First layer biases, Q(e + 12).
    pub(crate) b1: [i32; H1],
    /// First layer weight exponents.
    pub(crate) e1: [i32; H1],
    /// Second layer weights.
    pub(crate) w2: [[i16; H2]; H1],
    /// Second layer biases, Q(e + 15).
    pub(crate) b2: [i32; H2],
    /// Second layer exponents.
    pub(crate) e2: [i32; H2],
    /// Logit head weights.
    pub(crate) logit_w: [[i16; K]; H2],
    /// Logit head biases.
    pub(crate) logit_b: [i32; K],
    /// Logit head exponents.
    pub(crate) logit_e: [i32; K],
    /// Mean head weights (output k·D + d).
    pub(crate) mean_w: [[[i16; D]; K]; H2],
    /// Mean head biases.
    pub(crate) mean_b: [[i32; D]; K],
    /// Mean head exponents.
    pub(crate) mean_e: [[i32; D]; K],
    /// Raw-variance head weights.
    pub(crate) var_w: [[[i16; D]; K]; H2],
    /// Raw-variance head biases.
    pub(crate) var_b: [[i32; D]; K],
    /// Raw-variance head exponents.
    pub(crate) var_e: [[i32; D]; K],
    /// σ_max, Q16 (> 0).
    pub(crate) sigma_max_q16: i32,
    /// Calibrated safe-mode threshold on the summed explained variance,
    /// Q32 raw units².
    pub(crate) safe_threshold_q32: Optional<u64>,
    /// Provenance.
    pub(crate) meta: Metadata,
}

/// Caller-owned memory of one evaluation: `6 · (H1 + H2)` bytes (plus 2 of
/// padding for an odd `H1`). `repr(C)` keeps both activation arrays
/// word-aligned for the `SMLAD` kernel.
#[derive(Clone, Debug)]
#[repr(C)]
pub struct QScratch<const H1: usize, const H2: usize> {
    acc1: [i32; H1],
    h1: [i16; H1],
    acc2: [i32; H2],
    h2: [i16; H2],
}

impl<const H1: usize, const H2: usize> QScratch<H1, H2> {
    /// Size in bytes.
    pub const SIZE_BYTES: usize = core::mem::size_of::<Self>();
    /// Zeroed scratch.
    pub const fn new() -> Self {
        QScratch { acc1: [0; H1], h1: [0; H1], acc2: [0; H2], h2: [0; H2] }
    }

    /// The last hidden layer's activations (Q15, tanh) of the last
    /// evaluation that used this scratch: the features a
    /// [`QFeatureDensity`](crate::novelty::QFeatureDensity) scores, with no
    /// second pass. Zero before the first.
    pub const fn features(&self) -> &[i16; H2] {
        &self.h2
    }
}

impl<const H1: usize, const H2: usize> Default for QScratch<H1, H2> {
    fn default() -> Self {
        Self::new()
    }
}

/// One integer prediction, raw output units. `repr(C)`: its layout is that
/// of C's struct of these arrays in this order (the C API's
/// `ualfd_qprediction_t` begins with it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(C)]
pub struct QPrediction<const K: usize, const D: usize> {
    /// π_k, Q15 (sum within ±K/2 + 1 of 32768).
    pub weights: [u32; K],
    /// μ_kd, Q16.16.
    pub means: [[i32; D]; K],
    /// Σ_kd, Q32 (`u64`).
    pub variances: [[u64; D]; K],
    /// Mixture mean, Q16.16.
    pub mean: [i32; D],
    /// Explained variance per dimension, Q32.
    pub explained: [u64; D],
    /// Unexplained variance per dimension, Q32.
    pub unexplained: [u64; D],
}

impl<const K: usize, const D: usize> QPrediction<K, D> {
    /// Explained variance summed over the outputs, Q32 (saturating).
    pub fn explained_sum(&self) -> u64 {
        self.explained.iter().fold(0u64, |a, &v| a.saturating_add(v))
    }
    /// Unexplained variance summed over the outputs, Q32.
    pub fn unexplained_sum(&self) -> u64 {
        self.unexplained.iter().fold(0u64, |a, &v| a.saturating_add(v))
    }
    /// Total variance summed, Q32.
    pub fn total_sum(&self) -> u64 {
        self.explained_sum().saturating_add(self.unexplained_sum())
    }
    /// The component with the largest weight (the first on ties).
    pub fn map_component(&self) -> usize {
        let mut best = 0usize;
        let mut w = 0u32;
        for (k, &p) in self.weights.iter().enumerate() {
            if p > w {
                best = k;
                w = p;
            }
        }
        best
    }
    /// μ of the MAP component, Q16.16.
    pub fn map_prediction(&self) -> [i32; D] {
        self.means.get(self.map_component()).copied().unwrap_or([0; D])
    }
}

/// `floor(v · p / 2^15)` for `p ≤ 2^15`, without overflow for any `v`.
#[inline(always)]
fn mul_q15(v: u64, p: u32) -> u64 {
    let p = u64::from(p.min(1 << 15));
    (v >> 15).wrapping_mul(p).wrapping_add(((v & 0x7FFF).wrapping_mul(p)) >> 15)
}

/// An array on a 4-byte boundary (the `SMLAD` kernel's loads need it).
#[repr(C, align(4))]
struct WordAligned<T>(T);

fn widen(s: &[i16]) -> impl Iterator<Item = i32> + '_ {
    s.iter().map(|&v| i32::from(v))
}

/// `tanh` of each accumulator, Q(e + q_in) → Q12 → Q15. The same as
/// The z-score in Q12 of the raw Q16.16 feature `x`: `(x − offset) · scale /
/// 2^shift`, rounded half up and saturated to `i16` (±8). Every integer
/// input of a network or a novelty signal is normalised by this.
#[inline(always)]
pub(crate) fn z_q12(x: i32, offset: i32, scale: i32, shift: i32) -> i16 {
    let centred = i64::from(x).wrapping_sub(i64::from(offset)); // |·| < 2^32
    saturate_i16(round_shift(centred.saturating_mul(i64::from(scale)), shift as u32))
}

/// `requantise(a, e + q_in, Q_IN)` (saturating) for every exponent: with
/// `q_in ≥ Q_IN` the shift is `e + q_in − Q_IN`, and any exponent above 62
/// (or negative, read as `u32`) shifts by ≥ 62, which gives 0 either way.
fn hidden(acc: &[i32], exps: &[i32], q_in: u32, out: &mut [i16]) {
    let extra = q_in.saturating_sub(Q_IN);
    for ((o, &a), &e) in out.iter_mut().zip(acc).zip(exps) {
        let x = round_shift_i32(a, (e as u32).min(62).wrapping_add(extra));
        *o = tanh_q15(x) as i16;
    }
}

impl<const IN: usize, const H1: usize, const H2: usize, const K: usize, const D: usize> QNetwork<IN, H1, H2, K, D> {
    /// Multiply-adds per pass (as [`crate::Network::MACS`]).
    pub const MACS: usize = H1 * IN + H2 * H1 + (K + 2 * K * D) * H2;
    /// The sizes as blob dimensions.
    pub const DIMS: Dims = Dims::of(IN, H1, H2, K, D);

    /// All-zero weights, identity normalisation (scale 1, shift 4 maps Q16 to
    /// Q12), unit output std, σ_max = 5.
    pub const fn zeroed() -> Self {
        Self::assemble(QNetworkParts::zeroed())
    }

    /// The network of `parts`, if they pass the fixed-point loader's checks
    /// (σ_max > 0, scales > 0, shifts and exponents in range, and every
    /// output's `Σ|w|·2^15 + |b| ≤ i32::MAX`, so no accumulator overflows).
    /// A `const fn`, so that a flash `static` built from parts is checked by
    /// the compiler.
    ///
    /// ```
    /// use mdn_core::fixed::blob::QSection;
    /// use mdn_core::fixed::{QNetwork, QNetworkParts};
    /// use mdn_core::{BlobError, Field};
    /// let ok = QNetworkParts::<2, 4, 4, 2, 1> { mean_b: [[-65536], [65536]], ..QNetworkParts::zeroed() };
    /// assert!(QNetwork::from_parts(ok).is_ok());
    /// // A first-layer output whose weights could overflow its accumulator.
    /// let mut big = QNetworkParts::<2, 4, 4, 2, 1>::zeroed();
    /// big.w1_output_major = [[i16::MIN; 4]; 2];
    /// let e = QNetwork::from_parts(big).unwrap_err();
    /// assert_eq!(e, BlobError::InvalidField(Field::Overflow { section: QSection::W1, output: 0 }));
    /// ```
    ///
    /// # Errors
    /// The loader's error for the first failed check.
    pub const fn from_parts(parts: QNetworkParts<IN, H1, H2, K, D>) -> Result<Self, BlobError> {
        match parts.check() {
            Ok(()) => Ok(Self::assemble(parts)),
            Err(e) => Err(e),
        }
    }

    /// The network of `parts`, unchecked: for [`Self::zeroed`] (whose parts
    /// pass) and [`Self::from_parts`] (after the checks).
    const fn assemble(parts: QNetworkParts<IN, H1, H2, K, D>) -> Self {
        let QNetworkParts {
            input_offset,
            input_scale,
            input_shift,
            output_offset,
            output_scale,
            w1_output_major,
            b1,
            e1,
            w2_output_major,
            b2,
            e2,
            logit_w_output_major,
            logit_b,
            logit_e,
            mean_w_output_major,
            mean_b,
            mean_e,
            var_w_output_major,
            var_b,
            var_e,
            sigma_max_q16,
            safe_threshold_q32,
            meta,
        } = parts;
        QNetwork {
            input_offset,
            input_scale,
            input_shift,
            output_offset,
            output_scale,
            w1: w1_output_major,
            b1,
            e1,
            w2: w2_output_major,
            b2,
            e2,
            logit_w: logit_w_output_major,
            logit_b,
            logit_e,
            mean_w: mean_w_output_major,
            mean_b,
            mean_e,
            var_w: var_w_output_major,
            var_b,
            var_e,
            sigma_max_q16,
            safe_threshold_q32: Optional::<u64>::of(safe_threshold_q32),
            meta,
        }
    }

    /// A copy of the storage ([`QNetwork::from_parts`] gives the network back).
    pub fn to_parts(&self) -> QNetworkParts<IN, H1, H2, K, D> {
        QNetworkParts {
            input_offset: self.input_offset,
            input_scale: self.input_scale,
            input_shift: self.input_shift,
            output_offset: self.output_offset,
            output_scale: self.output_scale,
            w1_output_major: self.w1,
            b1: self.b1,
            e1: self.e1,
            w2_output_major: self.w2,
            b2: self.b2,
            e2: self.e2,
            logit_w_output_major: self.logit_w,
            logit_b: self.logit_b,
            logit_e: self.logit_e,
            mean_w_output_major: self.mean_w,
            mean_b: self.mean_b,
            mean_e: self.mean_e,
            var_w_output_major: self.var_w,
            var_b: self.var_b,
            var_e: self.var_e,
            sigma_max_q16: self.sigma_max_q16,
            safe_threshold_q32: self.safe_threshold_q32.get(),
            meta: self.meta,
        }
    }

    /// The five layers, input to output (first, second, logit, mean and
    /// variance head): each one's weights output-major, biases and exponents.
    pub fn layers(&self) -> [QLayer<'_>; 5] {
        [
            QLayer { weights_output_major: self.w1.as_flattened(), biases: &self.b1, exponents: &self.e1 },
            QLayer { weights_output_major: self.w2.as_flattened(), biases: &self.b2, exponents: &self.e2 },
            QLayer {
                weights_output_major: self.logit_w.as_flattened(),
                biases: &self.logit_b,
                exponents: &self.logit_e,
            },
            QLayer {
                weights_output_major: self.mean_w.as_flattened().as_flattened(),
                biases: self.mean_b.as_flattened(),
                exponents: self.mean_e.as_flattened(),
            },
            QLayer {
                weights_output_major: self.var_w.as_flattened().as_flattened(),
                biases: self.var_b.as_flattened(),
                exponents: self.var_e.as_flattened(),
            },
        ]
    }

    /// Raw feature means, Q16.16.
    pub const fn input_offset(&self) -> &[i32; IN] {
        &self.input_offset
    }

    /// Output means, Q16.16.
    pub const fn output_offset(&self) -> &[i32; D] {
        &self.output_offset
    }

    /// Output stds, Q16.16.
    pub const fn output_scale(&self) -> &[i32; D] {
        &self.output_scale
    }

    /// σ_max, Q16.
    pub const fn sigma_max_q16(&self) -> i32 {
        self.sigma_max_q16
    }

    /// The calibrated safe-mode threshold on the summed explained variance,
    /// Q32 raw units², if the blob has one.
    pub const fn safe_threshold_q32(&self) -> Option<u64> {
        self.safe_threshold_q32.get()
    }

    /// Provenance from the blob.
    pub const fn meta(&self) -> &Metadata {
        &self.meta
    }

    fn sections_mut(&mut self) -> [&mut [i32]; 15] {
        [
            &mut self.input_offset,
            &mut self.input_scale,
            &mut self.input_shift,
            &mut self.output_offset,
            &mut self.output_scale,
            &mut self.b1,
            &mut self.e1,
            &mut self.b2,
            &mut self.e2,
            &mut self.logit_b,
            &mut self.logit_e,
            self.mean_b.as_flattened_mut(),
            self.mean_e.as_flattened_mut(),
            self.var_b.as_flattened_mut(),
            self.var_e.as_flattened_mut(),
        ]
    }

    /// The payload, the [`QSection`]s in order, widened to `i32` (what
    /// [`qblob::write`] takes).
    pub(crate) fn payload(&self) -> impl Iterator<Item = i32> + '_ {
        let (flag, lo, hi) = match self.safe_threshold_q32.get() {
            Some(t) => (1, t as u32 as i32, (t >> 32) as u32 as i32),
            None => (0, 0, 0),
        };
        [self.sigma_max_q16, flag, lo, hi]
            .into_iter()
            .chain(self.input_offset.iter().copied())
            .chain(self.input_scale.iter().copied())
            .chain(self.input_shift.iter().copied())
            .chain(self.output_offset.iter().copied())
            .chain(self.output_scale.iter().copied())
            .chain(widen(self.w1.as_flattened()))
            .chain(self.b1.iter().copied())
            .chain(self.e1.iter().copied())
            .chain(widen(self.w2.as_flattened()))
            .chain(self.b2.iter().copied())
            .chain(self.e2.iter().copied())
            .chain(widen(self.logit_w.as_flattened()))
            .chain(self.logit_b.iter().copied())
            .chain(self.logit_e.iter().copied())
            .chain(widen(self.mean_w.as_flattened().as_flattened()))
            .chain(self.mean_b.as_flattened().iter().copied())
            .chain(self.mean_e.as_flattened().iter().copied())
            .chain(widen(self.var_w.as_flattened().as_flattened()))
            .chain(self.var_b.as_flattened().iter().copied())
            .chain(self.var_e.as_flattened().iter().copied())
    }

    /// Validates a fixed-point blob and, only if it passes, overwrites `self`.
    ///
    /// # Errors
    /// Any error of [`QBlob::parse`], or [`BlobError::ShapeMismatch`].
    pub fn load_into(&mut self, bytes: &[u8]) -> Result<(), BlobError> {
        let blob = QBlob::parse(bytes)?;
        blob.header().dims.expect(&Self::DIMS)?;
        const I32_SECTIONS: [QSection; 15] = [
            QSection::InputOffset,
            QSection::InputScale,
            QSection::InputShift,
            QSection::OutputOffset,
            QSection::OutputScale,
            QSection::B1,
            QSection::E1,
            QSection::B2,
            QSection::E2,
            QSection::LogitB,
            QSection::LogitE,
            QSection::MeanB,
            QSection::MeanE,
            QSection::VarB,
            QSection::VarE,
        ];
        for (dst, src) in self.sections_mut().into_iter().zip(I32_SECTIONS) {
            for (d, v) in dst.iter_mut().zip(blob.section(src)) {
                *d = v;
            }
        }
        let weights: [&mut [i16]; 5] = [
            self.w1.as_flattened_mut(),
            self.w2.as_flattened_mut(),
            self.logit_w.as_flattened_mut(),
            self.mean_w.as_flattened_mut().as_flattened_mut(),
            self.var_w.as_flattened_mut().as_flattened_mut(),
        ];
        for (dst, (src, _, _)) in weights.into_iter().zip(LAYERS) {
            for (d, v) in dst.iter_mut().zip(blob.section(src)) {
                *d = v as i16;
            }
        }
        self.sigma_max_q16 = blob.sigma_max_q16();
        self.safe_threshold_q32 = Optional::<u64>::of(blob.safe_threshold_q32());
        self.meta = blob.header().meta;
        Ok(())
    }

    /// Header of this network as a fixed-point blob (its f32 σ_max is 1 and
    /// its threshold none: the integer ones are in the payload).
    pub fn header(&self) -> Header {
        Header { dims: Self::DIMS, activation: Activation::Tanh, sigma_max: 1.0, safe_threshold: None, meta: self.meta }
    }

    /// One integer forward pass and the variance decomposition. `x` holds raw
    /// features in Q16.16. Every operation saturates or is exact, so there is
    /// no error case and no input makes it panic; the same blob and input give
    /// the same bits on every target.
    pub fn evaluate(&self, x: &[i32; IN], scratch: &mut QScratch<H1, H2>) -> QPrediction<K, D> {
        let mut p = QPrediction {
            weights: [0; K],
            means: [[0; D]; K],
            variances: [[0; D]; K],
            mean: [0; D],
            explained: [0; D],
            unexplained: [0; D],
        };
        self.evaluate_into(x, scratch, &mut p);
        p
    }

    /// [`Self::evaluate`] into a caller-owned prediction, every field
    /// overwritten in place (the intermediate normalised values too), with no
    /// copy through the stack: the C API evaluates so.
    pub fn evaluate_into(&self, x: &[i32; IN], scratch: &mut QScratch<H1, H2>, out: &mut QPrediction<K, D>) {
        let QPrediction {
            weights,
            means: mu,
            variances: var_n,
            mean: mean_n,
            explained: explained_n,
            unexplained: unexplained_n,
        } = out;
        // z (Q12) = (x − offset)·scale / 2^shift, word-aligned for the SMLAD kernel.
        let mut z = WordAligned([0i16; IN]);
        for ((((zj, &xj), &o), &s), &sh) in
            z.0.iter_mut().zip(x).zip(&self.input_offset).zip(&self.input_scale).zip(&self.input_shift)
        {
            *zj = z_q12(xj, o, s, sh);
        }
        dense_q(self.w1.as_flattened(), &self.b1, &z.0, &mut scratch.acc1);
        hidden(&scratch.acc1, &self.e1, Q_Z, &mut scratch.h1);
        dense_q(self.w2.as_flattened(), &self.b2, &scratch.h1, &mut scratch.acc2);
        hidden(&scratch.acc2, &self.e2, Q_HIDDEN, &mut scratch.h2);

        let mut logits = [0i32; K];
        dense_q(self.logit_w.as_flattened(), &self.logit_b, &scratch.h2, &mut logits);
        for (l, &e) in logits.iter_mut().zip(&self.logit_e) {
            *l = requantise_i32(*l, (e as u32).saturating_add(Q_HIDDEN), Q_IN);
        }
        softmax_q15(&logits, weights);

        // μ, normalised, Q16 (converted to raw units in place at the end).
        dense_q(
            self.mean_w.as_flattened().as_flattened(),
            self.mean_b.as_flattened(),
            &scratch.h2,
            mu.as_flattened_mut(),
        );
        for (m, &e) in mu.as_flattened_mut().iter_mut().zip(self.mean_e.as_flattened()) {
            *m = requantise_i32(*m, (e as u32).saturating_add(Q_HIDDEN), Q_RAW);
        }
        let mut raw = [[0i32; D]; K];
        dense_q(
            self.var_w.as_flattened().as_flattened(),
            self.var_b.as_flattened(),
            &scratch.h2,
            raw.as_flattened_mut(),
        );
        // Σ, normalised, Q32 (converted in place at the end).
        let sigma = u64::from(self.sigma_max_q16.unsigned_abs());
        for ((v, &r), &e) in var_n.as_flattened_mut().iter_mut().zip(raw.as_flattened()).zip(self.var_e.as_flattened())
        {
            let r = requantise_i32(r, (e as u32).saturating_add(Q_HIDDEN), Q_IN);
            // Q16 · Q30 = Q46 → Q32; σ_max < 2^15 keeps it below 2^61.
            *v = sigma.wrapping_mul(u64::from(sigmoid_q30(r))) >> 14;
        }

        // Mixture mean and the decomposition in normalised units.
        for d in 0..D {
            let mut acc = 0i64;
            for (&p, m) in weights.iter().zip(mu.iter()) {
                // π ≤ 2^15, |μ| < 2^31: each term < 2^46, K ≤ 4096 of them.
                acc = acc.wrapping_add(i64::from(p).wrapping_mul(i64::from(m.get(d).copied().unwrap_or(0))));
            }
            let m_d = saturate_i32(round_shift(acc, Q_WEIGHT));
            if let Some(slot) = mean_n.get_mut(d) {
                *slot = m_d;
            }
            let (mut ex, mut un) = (0u64, 0u64);
            for ((&p, m), v) in weights.iter().zip(mu.iter()).zip(var_n.iter()) {
                let delta = i64::from(m.get(d).copied().unwrap_or(0)).wrapping_sub(i64::from(m_d)); // |Δ| < 2^32
                let delta = delta.unsigned_abs().min(u64::from(u32::MAX >> 1)); // < 2^31
                ex = ex.saturating_add(mul_q15(delta.wrapping_mul(delta), p)); // Q32
                un = un.saturating_add(mul_q15(v.get(d).copied().unwrap_or(0), p));
            }
            if let (Some(e), Some(u)) = (explained_n.get_mut(d), unexplained_n.get_mut(d)) {
                *e = ex;
                *u = un;
            }
        }

        // Back to raw units, in place: μ·std + mean, variances · std².
        let to_raw = |m: i32, d: usize| -> i32 {
            let std = i64::from(self.output_scale.get(d).copied().unwrap_or(1 << 16));
            let off = i64::from(self.output_offset.get(d).copied().unwrap_or(0));
            saturate_i32(round_shift(i64::from(m).wrapping_mul(std), Q_RAW).saturating_add(off))
        };
        let var_raw = |v: u64, d: usize| -> u64 {
            let std = u128::from(self.output_scale.get(d).copied().unwrap_or(1 << 16).unsigned_abs());
            // Q32 · Q32 (std² from Q16·Q16) → Q32.
            let r = (u128::from(v).wrapping_mul(std.wrapping_mul(std))) >> 32;
            u64::try_from(r).unwrap_or(u64::MAX)
        };
        for (m, v) in mu.iter_mut().zip(var_n.iter_mut()) {
            for (d, (a, b)) in m.iter_mut().zip(v.iter_mut()).enumerate() {
                *a = to_raw(*a, d);
                *b = var_raw(*b, d);
            }
        }
        for (d, ((m, e), u)) in mean_n.iter_mut().zip(explained_n.iter_mut()).zip(unexplained_n.iter_mut()).enumerate()
        {
            *m = to_raw(*m, d);
            *e = var_raw(*e, d);
            *u = var_raw(*u, d);
        }
    }

    /// Bytes of this network as a fixed-point blob.
    pub fn blob_len(&self) -> Result<usize, BlobError> {
        qblob::encoded_len(&self.header())
    }

    /// Encodes the network as a fixed-point blob into `out`.
    ///
    /// # Errors
    /// See [`qblob::write`].
    pub fn write_blob(&self, out: &mut [u8]) -> Result<usize, BlobError> {
        qblob::write(&self.header(), self.payload(), out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn from_parts_agrees_with_the_loader() {
        type Tiny = QNetwork<2, 3, 4, 2, 1>;
        let breaks: [fn(&mut QNetworkParts<2, 3, 4, 2, 1>); 8] = [
            |p| p.sigma_max_q16 = 0,
            |p| p.input_scale[1] = 0,
            |p| p.input_shift[0] = 63,
            |p| p.output_scale[0] = -1,
            |p| p.output_scale[0] = 0,
            |p| p.e2[3] = 25,
            |p| p.w2_output_major = [[i16::MIN; 4]; 3],
            |p| p.var_b[1][0] = i32::MIN,
        ];
        for (i, change) in breaks.iter().enumerate() {
            let mut p = QNetworkParts::zeroed();
            p.mean_b = [[1 << 16], [-(1 << 16)]];
            change(&mut p);
            let from_parts = Tiny::from_parts(p.clone()).unwrap_err();
            let widen = |w: &[i16]| w.iter().map(|&v| i32::from(v)).collect::<Vec<_>>();
            let values: Vec<i32> = [
                &[p.sigma_max_q16, 0, 0, 0][..],
                &p.input_offset,
                &p.input_scale,
                &p.input_shift,
                &p.output_offset,
                &p.output_scale,
                &widen(p.w1_output_major.as_flattened()),
                &p.b1,
                &p.e1,
                &widen(p.w2_output_major.as_flattened()),
                &p.b2,
                &p.e2,
                &widen(p.logit_w_output_major.as_flattened()),
                &p.logit_b,
                &p.logit_e,
                &widen(p.mean_w_output_major.as_flattened().as_flattened()),
                p.mean_b.as_flattened(),
                p.mean_e.as_flattened(),
                &widen(p.var_w_output_major.as_flattened().as_flattened()),
                p.var_b.as_flattened(),
                p.var_e.as_flattened(),
            ]
            .concat();
            let header = Tiny::zeroed().header();
            let mut bytes = vec![0u8; qblob::encoded_len(&header).unwrap()];
            let loaded = qblob::write(&header, values, &mut bytes).unwrap_err();
            assert_eq!(from_parts, loaded, "change {i}");
        }
        assert!(Tiny::from_parts(QNetworkParts::zeroed()).is_ok());
    }

    /// Every part survives the blob (threshold or none, metadata), the
    /// header reads back, and the loaded network predicts the same words.
    #[test]
    fn a_fixed_network_round_trips_through_its_blob() {
        use crate::blob::{Note, NOTE_CAPACITY};
        use crate::fixed::blob::{QBlob, QSection};
        type Tiny = QNetwork<2, 3, 4, 2, 1>;
        let mut rng = crate::test_rng::SplitMix64(41);
        let mut small = |s: &mut [i16]| s.iter_mut().for_each(|v| *v = (rng.next_u64() % 2001) as i16 - 1000);
        let mut p = QNetworkParts::<2, 3, 4, 2, 1>::zeroed();
        small(p.w1_output_major.as_flattened_mut());
        small(p.w2_output_major.as_flattened_mut());
        small(p.logit_w_output_major.as_flattened_mut());
        small(p.mean_w_output_major.as_flattened_mut().as_flattened_mut());
        small(p.var_w_output_major.as_flattened_mut().as_flattened_mut());
        p.b1 = [300, -200, 100];
        p.logit_b = [0, 5000];
        p.sigma_max_q16 = 3 << 16;
        p.output_scale = [2 << 16];
        p.output_offset = [5 << 16];
        p.meta.note = Note::new("q");
        for threshold in [Some(0x1_2345_6789), None] {
            p.safe_threshold_q32 = threshold;
            let net = Tiny::from_parts(p.clone()).unwrap();
            let mut bytes = vec![0u8; net.blob_len().unwrap()];
            assert_eq!(net.write_blob(&mut bytes), Ok(bytes.len()));
            let blob = QBlob::parse(&bytes).unwrap();
            assert_eq!((blob.sigma_max_q16(), blob.safe_threshold_q32()), (3 << 16, threshold));
            let mut back = Tiny::zeroed();
            back.load_into(&bytes).unwrap();
            assert_eq!(back.to_parts(), p);
            assert_eq!((back.sigma_max_q16(), back.safe_threshold_q32()), (3 << 16, threshold));
            let x = [1 << 16, -(3 << 15)];
            let (a, b) = (net.evaluate(&x, &mut QScratch::new()), back.evaluate(&x, &mut QScratch::new()));
            assert_eq!(
                (a.weights, a.mean, a.explained, a.unexplained),
                (b.weights, b.mean, b.explained, b.unexplained)
            );
        }
        // Section names: as documented, one each.
        let names = QSection::ALL.map(QSection::name);
        assert_eq!((names[0], names[names.len() - 1]), ("scalars", "var_e"));
        assert_eq!(std::format!("{}", QSection::VarE), "var_e", "Display is the name");
        assert!(names.iter().enumerate().all(|(i, n)| !n.is_empty() && !names[..i].contains(n)));
        // A note may fill its capacity, not one byte more.
        p.meta.note = Note::new(&"n".repeat(NOTE_CAPACITY));
        assert!(Tiny::from_parts(p.clone()).is_ok());
        p.meta.note.len = NOTE_CAPACITY as u8 + 1;
        assert!(Tiny::from_parts(p).is_err());
        assert_eq!(crate::fixed::QPaperNetwork::MACS, crate::PaperNetwork::MACS);
        assert_eq!(Tiny::MACS, 3 * 2 + 4 * 3 + (2 + 2 * 2) * 4);
    }

    /// The checks' ranges include their ends, in `from_parts` and in the loader.
    #[test]
    fn the_largest_allowed_values_load() {
        use super::super::blob::{MAX_INPUT_SHIFT, MAX_WEIGHT_EXP};
        type Tiny = QNetwork<2, 3, 4, 2, 1>;
        let mut p = QNetworkParts::<2, 3, 4, 2, 1>::zeroed();
        p.input_shift = [MAX_INPUT_SHIFT, 0];
        p.input_scale = [1, i32::MAX];
        p.output_scale = [i32::MAX];
        p.e1[0] = MAX_WEIGHT_EXP;
        let net = Tiny::from_parts(p.clone()).unwrap();
        let mut bytes = vec![0u8; net.blob_len().unwrap()];
        net.write_blob(&mut bytes).unwrap();
        let mut back = Tiny::zeroed();
        back.load_into(&bytes).unwrap();
        assert_eq!(back.to_parts(), p);
    }

    /// Two components at the ends of the Q16.16 range, equal weights: a
    /// component's distance to the mixture mean saturates at 2^31 − 1
    /// before it is squared, and the explained variance is
    /// `Σ_k ⌊π_k · min(|μ_k − μ|, 2^31 − 1)² / 2^15⌋` exactly.
    #[test]
    fn the_explained_variance_saturates_the_distance_at_the_range_ends() {
        type Tiny = QNetwork<2, 3, 4, 2, 1>;
        let mut p = QNetworkParts::<2, 3, 4, 2, 1>::zeroed();
        // Zero weights: every head is its bias; Q15 biases shifted to Q16 saturate.
        p.mean_b = [[i32::MAX], [-i32::MAX]];
        p.sigma_max_q16 = 1 << 16;
        let net = Tiny::from_parts(p).unwrap();
        let q = net.evaluate(&[0, 0], &mut QScratch::new());
        assert_eq!(q.weights, [1 << 14, 1 << 14]);
        assert_eq!(q.means, [[i32::MAX], [i32::MIN]]);
        let far = |m: i32| (i64::from(m) - i64::from(q.mean[0])).unsigned_abs();
        assert!(q.means.iter().any(|m| far(m[0]) > u64::from(i32::MAX as u32)), "one distance is past the end");
        let expected: u64 = q
            .means
            .iter()
            .zip(q.weights)
            .map(|(m, w)| {
                let d = u128::from(far(m[0]).min(i32::MAX as u64));
                u64::try_from((d * d * u128::from(w)) >> 15).unwrap()
            })
            .sum();
        assert_eq!(q.explained, [expected]);
    }

    /// `⌊v · p / 2^15⌋` exactly, for any `v` (the low 15 bits included).
    #[test]
    fn mul_q15_is_the_floor_of_the_product() {
        for v in [0, 1, 0x7FFF, 0x8000, 12_345_678_901, u64::MAX >> 1, u64::MAX] {
            for p in [0u32, 1, 3, 1 << 14, 32_767, 1 << 15] {
                let want = u64::try_from((u128::from(v) * u128::from(p)) >> 15).unwrap();
                assert_eq!(mul_q15(v, p), want, "{v} · {p}");
            }
        }
        assert_eq!(mul_q15(7, u32::MAX), 7, "a weight above one reads one");
    }

    #[test]
    fn the_prediction_helpers_sum_and_pick_the_largest_weight() {
        let p = QPrediction::<3, 2> {
            weights: [100, 300, 300],
            means: [[1, 2], [3, 4], [5, 6]],
            variances: [[0; 2]; 3],
            mean: [0; 2],
            explained: [5, 7],
            unexplained: [11, u64::MAX],
        };
        assert_eq!(p.map_component(), 1, "the first of the tied largest");
        assert_eq!(p.map_prediction(), [3, 4], "its means");
        assert_eq!(QPrediction { weights: [100, 300, 400], ..p }.map_component(), 2);
        assert_eq!((p.explained_sum(), p.unexplained_sum()), (12, u64::MAX), "saturating");
        assert_eq!(p.total_sum(), u64::MAX);
    }

    fn word_aligned(s: &[i16]) -> bool {
        (s.as_ptr() as usize).is_multiple_of(4)
    }

    #[test]
    fn hidden_is_requantise_then_tanh_for_every_exponent() {
        use crate::fixed::activation::requantise;
        let accs = [0, 1, -1, 4095, -4096, 1 << 20, -(1 << 27) - 1, 123_456_789, i32::MAX, i32::MIN];
        let exps: Vec<i32> = (-3..70).chain([i32::MAX, i32::MIN, 1 << 20]).collect();
        for q_in in [Q_Z, Q_HIDDEN] {
            for &a in &accs {
                let acc = vec![a; exps.len()];
                let mut out = vec![0i16; exps.len()];
                hidden(&acc, &exps, q_in, &mut out);
                for (&e, &o) in exps.iter().zip(&out) {
                    let x = requantise(i64::from(a), (e as u32).saturating_add(q_in), Q_IN);
                    assert_eq!(o, tanh_q15(x) as i16, "acc {a}, exponent {e}, Q{q_in}");
                }
            }
        }
    }

    #[test]
    fn weights_and_activations_are_word_aligned_for_the_smlad_kernel() {
        // Odd sizes everywhere, where a default-layout struct could misalign.
        let net = Box::new(QNetwork::<7, 3, 5, 3, 1>::zeroed());
        for w in [
            net.w1.as_flattened(),
            net.w2.as_flattened(),
            net.logit_w.as_flattened(),
            net.mean_w.as_flattened().as_flattened(),
            net.var_w.as_flattened().as_flattened(),
        ] {
            assert!(word_aligned(w));
        }
        let s = Box::new(QScratch::<3, 5>::new());
        assert!(word_aligned(&s.h1) && word_aligned(&s.h2));
        let z = WordAligned([0i16; 3]);
        assert!(word_aligned(&z.0));
    }
}
