//! The f32 network: load a blob, evaluate one input.

use crate::paper::{Net, UALFD_INPUTS, UALFD_MIXTURES, UALFD_OUTPUTS};
use crate::status::{done, ualfd_error_t, ualfd_status_t};
use crate::storage::answer;
use crate::storage::{self, ualfd_net_t, Plain};
use mdn_core::{DynPrediction, Scratch, Uncertainty};

/// One f32 prediction: the mixture, its mean, the MAP prediction and the
/// variance decomposition (explained = epistemic, unexplained = aleatoric),
/// in the network's output units.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ualfd_prediction_t {
    /// π_k, the component weights (sum 1).
    pub weights: [f32; UALFD_MIXTURES],
    /// μ_kd, the component means.
    pub means: [[f32; UALFD_OUTPUTS]; UALFD_MIXTURES],
    /// Σ_kd, the component variances (diagonal).
    pub variances: [[f32; UALFD_OUTPUTS]; UALFD_MIXTURES],
    /// The mixture mean Σ_k π_k μ_k.
    pub mean: [f32; UALFD_OUTPUTS],
    /// The MAP prediction: μ of the component with the largest weight.
    pub map: [f32; UALFD_OUTPUTS],
    /// Explained (epistemic) variance per output.
    pub explained: [f32; UALFD_OUTPUTS],
    /// Unexplained (aleatoric) variance per output.
    pub unexplained: [f32; UALFD_OUTPUTS],
    /// Total variance per output: explained + unexplained.
    pub total: [f32; UALFD_OUTPUTS],
    /// Explained variance summed over the outputs (the paper's gate value).
    pub explained_sum: f32,
    /// Unexplained variance summed over the outputs.
    pub unexplained_sum: f32,
    /// Total variance summed over the outputs.
    pub total_sum: f32,
    /// ln of `explained_sum` (−∞ when it is 0), the value UALfD's gate
    /// compares with its threshold.
    pub ln_explained_sum: f32,
    /// The MAP component's index, 0 … K − 1.
    pub map_component: u32,
}

// SAFETY: repr(C), floats and an integer only.
unsafe impl Plain for ualfd_prediction_t {}

impl ualfd_prediction_t {
    /// All zero: the output of a failed call.
    pub(crate) const ZERO: ualfd_prediction_t = ualfd_prediction_t {
        weights: [0.0; UALFD_MIXTURES],
        means: [[0.0; UALFD_OUTPUTS]; UALFD_MIXTURES],
        variances: [[0.0; UALFD_OUTPUTS]; UALFD_MIXTURES],
        mean: [0.0; UALFD_OUTPUTS],
        map: [0.0; UALFD_OUTPUTS],
        explained: [0.0; UALFD_OUTPUTS],
        unexplained: [0.0; UALFD_OUTPUTS],
        total: [0.0; UALFD_OUTPUTS],
        explained_sum: 0.0,
        unexplained_sum: 0.0,
        total_sum: 0.0,
        ln_explained_sum: 0.0,
        map_component: 0,
    };

    /// Evaluates `net` on `x` into `self`: the mixture and the decomposition
    /// straight into its arrays, then the fields derived from them.
    fn evaluate(&mut self, net: &Net, x: &[f32; UALFD_INPUTS]) -> Result<(), mdn_core::Error> {
        let mut scratch = Scratch::new();
        let mut view = DynPrediction {
            weights: &mut self.weights,
            means: self.means.as_flattened_mut(),
            variances: self.variances.as_flattened_mut(),
            mean: &mut self.mean,
            explained: &mut self.explained,
            unexplained: &mut self.unexplained,
        };
        net.evaluate_into(x, &mut scratch, &mut view)?;
        let best = view.map_component();
        self.map_component = u32::try_from(best).unwrap_or(0);
        self.map = self.means.get(best).copied().unwrap_or([0.0; UALFD_OUTPUTS]);
        let u = Uncertainty { mean: self.mean, explained: self.explained, unexplained: self.unexplained };
        self.total = u.total();
        self.explained_sum = u.explained_sum();
        self.unexplained_sum = u.unexplained_sum();
        self.total_sum = u.total_sum();
        self.ln_explained_sum = libm::logf(self.explained_sum);
        Ok(())
    }
}

/// Validates the f32 weight blob `blob` (`len` bytes) and, only if it
/// passes, loads it into `net`. On an error `net` is unchanged (a network
/// loaded before stays loaded) and, if `detail` is not NULL, `*detail` says
/// which value was wrong.
///
/// # Errors
/// `UALFD_ERR_NULL_POINTER`, `UALFD_ERR_MISALIGNED`, or any blob error
/// (10–39), including `UALFD_ERR_SHAPE_MISMATCH` for a network of other
/// sizes than the paper's.
///
/// # Safety
/// `net` is NULL or points to a `ualfd_net_t` that no controller uses and no
/// other thread touches during the call; `blob` is NULL or valid for `len`
/// bytes; `detail` is NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn ualfd_net_load(
    net: *mut ualfd_net_t,
    blob: *const u8,
    len: usize,
    detail: *mut ualfd_error_t,
) -> ualfd_status_t {
    // SAFETY: the caller's promises, passed on.
    unsafe { done(detail, storage::load(net, blob, len)) }
}

/// Verifies the signed blob `blob` (`len` bytes: an `MDNS` container around
/// an f32 network blob, written by `mdn-train sign`) against the Ed25519
/// public key `public_key` (32 bytes, compiled into the firmware) and the
/// model version `minimum_version` (the ECU's stored counter), and only if
/// every check passes loads the network inside into `net`, as
/// `ualfd_net_load`; then writes its model version to `model_version` (if
/// not NULL), for the caller to raise its counter. Checks, in order: the
/// container's shape, the key id, the signature, the version
/// (`docs/signed-blobs.md`). 42.7 M instructions and 3 KB of stack for the
/// paper's f32 network on a Cortex-M4F (`docs/c-api.md`).
///
/// # Errors
/// `UALFD_ERR_WRONG_KEY`, `UALFD_ERR_BAD_SIGNATURE`, `UALFD_ERR_ROLLED_BACK`
/// (`found` its version, `expected` the minimum),
/// `UALFD_ERR_INVALID_PUBLIC_KEY`, `UALFD_ERR_SIGNED_OTHER`, the shape errors
/// of the container (`BAD_MAGIC`, `TRUNCATED`, …), then any error of
/// `ualfd_net_load`. On an error `net` and `*model_version` are unchanged.
///
/// # Safety
/// As `ualfd_net_load`; `public_key` is NULL or valid for 32 bytes;
/// `model_version` is NULL or valid for writes.
#[cfg(feature = "signed")]
#[no_mangle]
pub unsafe extern "C" fn ualfd_net_load_signed(
    net: *mut ualfd_net_t,
    blob: *const u8,
    len: usize,
    public_key: *const u8,
    minimum_version: u32,
    model_version: *mut u32,
    detail: *mut ualfd_error_t,
) -> ualfd_status_t {
    // SAFETY: the caller's promises, passed on.
    unsafe { done(detail, storage::load_signed(net, blob, len, public_key, minimum_version, model_version)) }
}

/// Evaluates the network in `net` on the raw features `x`
/// (`UALFD_INPUTS` values, the order of the blob's training data) and
/// writes the prediction to `out`, in place. Uses about 2.5 KB of stack on
/// a Cortex-M4F, its 2 KB scratch included (`docs/c-api.md`), nothing else.
///
/// # Errors
/// `UALFD_ERR_NON_FINITE_INPUT` (`detail.index` names the element) for a NaN
/// or ±∞ input, `UALFD_ERR_NON_FINITE_OUTPUT`, `UALFD_ERR_NOT_READY` if
/// `net` was never loaded, `UALFD_ERR_NULL_POINTER`, `UALFD_ERR_MISALIGNED`.
/// On any error `*out` is all zero: never NaN.
///
/// # Safety
/// `net` is NULL or points to a `ualfd_net_t` not being loaded during the
/// call; `x` is NULL or valid for `UALFD_INPUTS` floats; `out` and `detail`
/// are NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn ualfd_evaluate(
    net: *const ualfd_net_t,
    x: *const f32,
    out: *mut ualfd_prediction_t,
    detail: *mut ualfd_error_t,
) -> ualfd_status_t {
    // SAFETY: the caller's promises, passed on.
    unsafe { answer(out, detail, ualfd_prediction_t::ZERO, |out| evaluate(net, x, out)) }
}

/// `ualfd_evaluate` with `?`.
///
/// # Safety
/// As `ualfd_evaluate`.
unsafe fn evaluate(net: *const ualfd_net_t, x: *const f32, out: &mut ualfd_prediction_t) -> Result<(), ualfd_error_t> {
    // SAFETY: the caller's promises.
    let net = unsafe { storage::ready(net) }?;
    // SAFETY: as above.
    let x: &[f32; UALFD_INPUTS] = unsafe { storage::array(x) }?;
    Ok(out.evaluate(net, x)?)
}
