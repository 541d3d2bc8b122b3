//! The forward pass over flat slices: one definition used by the typed
//! [`crate::Network`] and the run-time sized [`crate::DynNetwork`], so both
//! produce the same bits.

use crate::kernel::{dense3, dense_tanh_with, Isa};
use crate::mixture::{all_finite, check_finite, uncertainty_into};
use crate::normalise::z_score;
use crate::{activation, Error};

/// The payload sections in [`crate::blob::Section::ALL`] order, and σ_max.
pub(crate) struct Params<'a> {
    pub sections: [&'a [f32]; crate::blob::SECTION_COUNT],
    pub sigma_max: f32,
}

/// Caller memory for one pass. Lengths: `z` = input, `h1`/`h2` = hidden
/// widths, `weights` = K, `means`/`variances` = K·D, the last three = D.
pub(crate) struct Buffers<'b> {
    pub z: &'b mut [f32],
    pub h1: &'b mut [f32],
    pub h2: &'b mut [f32],
    pub weights: &'b mut [f32],
    pub means: &'b mut [f32],
    pub variances: &'b mut [f32],
    pub mean: &'b mut [f32],
    pub explained: &'b mut [f32],
    pub unexplained: &'b mut [f32],
}

impl<'b> Buffers<'b> {
    /// The activations `z`, `h1`, `h2` and the outputs of `out`.
    pub(crate) fn new(
        z: &'b mut [f32],
        h1: &'b mut [f32],
        h2: &'b mut [f32],
        out: &'b mut crate::DynPrediction<'_>,
    ) -> Self {
        Buffers {
            z,
            h1,
            h2,
            weights: out.weights,
            means: out.means,
            variances: out.variances,
            mean: out.mean,
            explained: out.explained,
            unexplained: out.unexplained,
        }
    }
}

/// Normalise, two tanh layers, three heads, softmax, σ_max·sigmoid,
/// de-normalisation, decomposition; then the finiteness guard. `isa` picks
/// the dense kernels (the same bits whichever runs).
pub(crate) fn forward(p: &Params<'_>, x: &[f32], b: Buffers<'_>, isa: Isa) -> Result<(), Error> {
    forward_masked(p, x, b, isa, None)
}

/// A mask over one hidden layer's activations (see [`forward_masked`]).
pub(crate) type Mask<'m> = &'m mut dyn FnMut(&mut [f32]);

/// [`forward`] with `mask`, if any, applied to each hidden layer's
/// activations after its `tanh`, first layer first: the one definition of a
/// dropout pass ([`crate::mc_dropout`]). Without a mask it is [`forward`]
/// (a dynamic call, not a generic one, so that `forward` compiles as it did
/// before masks existed).
pub(crate) fn forward_masked(
    p: &Params<'_>,
    x: &[f32],
    b: Buffers<'_>,
    isa: Isa,
    mut mask: Option<Mask<'_>>,
) -> Result<(), Error> {
    let [in_mean, in_std, out_mean, out_std, w1, b1, w2, b2, logit_w, logit_b, mean_w, mean_b, var_w, var_b] =
        p.sections;
    check_finite(x)?;
    for (((z, &x), &m), &s) in b.z.iter_mut().zip(x).zip(in_mean).zip(in_std) {
        *z = z_score(x, m, s);
    }
    dense_tanh_with(isa, w1, b1, b.z, b.h1);
    if let Some(m) = mask.as_mut() {
        m(b.h1);
    }
    dense_tanh_with(isa, w2, b2, b.h1, b.h2);
    if let Some(m) = mask.as_mut() {
        m(b.h2);
    }
    // The three heads read the same h2: side by side where the kernels can.
    dense3(
        isa,
        [(logit_w, logit_b, &mut *b.weights), (mean_w, mean_b, &mut *b.means), (var_w, var_b, &mut *b.variances)],
        b.h2,
    );
    let d = out_mean.len().max(1);
    for (mu, var) in b.means.chunks_exact_mut(d).zip(b.variances.chunks_exact_mut(d)) {
        for (((m, v), &om), &os) in mu.iter_mut().zip(var.iter_mut()).zip(out_mean).zip(out_std) {
            *m = *m * os + om;
            *v = p.sigma_max * activation::sigmoid(*v) * (os * os);
        }
    }
    activation::softmax_in_place(b.weights);
    uncertainty_into(b.weights, b.means, b.variances, b.mean, b.explained, b.unexplained);
    let outputs: [&[f32]; 6] = [b.weights, b.means, b.variances, b.mean, b.explained, b.unexplained];
    if outputs.iter().all(|o| all_finite(o)) {
        Ok(())
    } else {
        Err(Error::NonFiniteOutput)
    }
}
