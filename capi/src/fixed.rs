//! The fixed-point network: load a blob, evaluate one Q16.16 input. Integer
//! arithmetic only, bit-identical on every target.

use crate::status::{answer, done, ualfd_error_t, ualfd_status_t};
use crate::storage::{self, ualfd_qnet_t, Plain};
use crate::{UALFD_INPUTS, UALFD_MIXTURES, UALFD_OUTPUTS};
use mdn_core::fixed::{QPrediction, QScratch};

/// One fixed-point prediction, in the network's output units: weights Q15,
/// means Q16.16, variances Q32 (unsigned, saturating).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ualfd_qprediction_t {
    /// π_k, Q15 (their sum is within ±K/2 + 1 of 32768).
    pub weights: [u32; UALFD_MIXTURES],
    /// μ_kd, Q16.16.
    pub means: [[i32; UALFD_OUTPUTS]; UALFD_MIXTURES],
    /// Σ_kd, Q32.
    pub variances: [[u64; UALFD_OUTPUTS]; UALFD_MIXTURES],
    /// The mixture mean, Q16.16.
    pub mean: [i32; UALFD_OUTPUTS],
    /// The MAP prediction (μ of the heaviest component), Q16.16.
    pub map: [i32; UALFD_OUTPUTS],
    /// Explained (epistemic) variance per output, Q32.
    pub explained: [u64; UALFD_OUTPUTS],
    /// Unexplained (aleatoric) variance per output, Q32.
    pub unexplained: [u64; UALFD_OUTPUTS],
    /// Total variance per output, Q32 (saturating sum).
    pub total: [u64; UALFD_OUTPUTS],
    /// Explained variance summed over the outputs, Q32: the integer gate
    /// compares it with `e^threshold` in Q32, so no logarithm is needed.
    pub explained_sum: u64,
    /// Unexplained variance summed over the outputs, Q32.
    pub unexplained_sum: u64,
    /// Total variance summed over the outputs, Q32.
    pub total_sum: u64,
    /// The MAP component's index, 0 … K − 1.
    pub map_component: u32,
}

// SAFETY: repr(C), integers only.
unsafe impl Plain for ualfd_qprediction_t {}

impl ualfd_qprediction_t {
    /// All zero: the output of a failed call.
    pub(crate) const ZERO: ualfd_qprediction_t = ualfd_qprediction_t {
        weights: [0; UALFD_MIXTURES],
        means: [[0; UALFD_OUTPUTS]; UALFD_MIXTURES],
        variances: [[0; UALFD_OUTPUTS]; UALFD_MIXTURES],
        mean: [0; UALFD_OUTPUTS],
        map: [0; UALFD_OUTPUTS],
        explained: [0; UALFD_OUTPUTS],
        unexplained: [0; UALFD_OUTPUTS],
        total: [0; UALFD_OUTPUTS],
        explained_sum: 0,
        unexplained_sum: 0,
        total_sum: 0,
        map_component: 0,
    };

    fn set(&mut self, p: &QPrediction<UALFD_MIXTURES, UALFD_OUTPUTS>) {
        self.weights = p.weights;
        self.means = p.means;
        self.variances = p.variances;
        self.mean = p.mean;
        self.map = p.map_prediction();
        self.explained = p.explained;
        self.unexplained = p.unexplained;
        for ((t, e), u) in self.total.iter_mut().zip(&p.explained).zip(&p.unexplained) {
            *t = e.saturating_add(*u);
        }
        self.explained_sum = p.explained_sum();
        self.unexplained_sum = p.unexplained_sum();
        self.total_sum = p.total_sum();
        self.map_component = u32::try_from(p.map_component()).unwrap_or(0);
    }
}

/// Validates the fixed-point weight blob `blob` (`len` bytes) and, only if
/// it passes, loads it into `net`; as `ualfd_net_load`.
///
/// # Errors
/// As `ualfd_net_load`; `UALFD_ERR_FIELD_FIXED_POINT` and
/// `UALFD_ERR_FIELD_OVERFLOW` are the fixed-point format's own.
///
/// # Safety
/// As `ualfd_net_load`, for a `ualfd_qnet_t`.
#[no_mangle]
pub unsafe extern "C" fn ualfd_qnet_load(
    net: *mut ualfd_qnet_t,
    blob: *const u8,
    len: usize,
    detail: *mut ualfd_error_t,
) -> ualfd_status_t {
    // SAFETY: the caller's promises, passed on.
    unsafe { done(detail, storage::load(net, blob, len)) }
}

/// Evaluates the fixed-point network in `net` on the raw features `x`
/// (`UALFD_INPUTS` values, Q16.16) and writes the prediction to `out`.
/// Every Q16.16 input is valid: the integer path has no evaluation error.
///
/// # Errors
/// `UALFD_ERR_NOT_READY`, `UALFD_ERR_NULL_POINTER`, `UALFD_ERR_MISALIGNED`;
/// `*out` is then all zero.
///
/// # Safety
/// As `ualfd_evaluate`, for a `ualfd_qnet_t` and `int32_t` inputs.
#[no_mangle]
pub unsafe extern "C" fn ualfd_qevaluate(
    net: *const ualfd_qnet_t,
    x: *const i32,
    out: *mut ualfd_qprediction_t,
    detail: *mut ualfd_error_t,
) -> ualfd_status_t {
    // SAFETY: the caller's promises, passed on.
    unsafe { answer(out, detail, ualfd_qprediction_t::ZERO, |out| evaluate(net, x, out)) }
}

/// `ualfd_qevaluate` with `?`.
///
/// # Safety
/// As `ualfd_qevaluate`.
unsafe fn evaluate(
    net: *const ualfd_qnet_t,
    x: *const i32,
    out: &mut ualfd_qprediction_t,
) -> Result<(), ualfd_error_t> {
    // SAFETY: the caller's promises.
    let net = unsafe { storage::ready(net) }?;
    // SAFETY: as above.
    let x: &[i32; UALFD_INPUTS] = unsafe { storage::array(x) }?;
    let mut scratch = QScratch::new();
    out.set(&net.evaluate(x, &mut scratch));
    Ok(())
}
