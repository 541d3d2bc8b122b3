//! The fixed-point network: load a blob, evaluate one Q16.16 input. Integer
//! arithmetic only, bit-identical on every target.

use crate::paper::{QNet, UALFD_INPUTS, UALFD_MIXTURES, UALFD_OUTPUTS};
use crate::status::{done, ualfd_error_t, ualfd_status_t};
use crate::storage::answer;
use crate::storage::{self, ualfd_qnet_t, Plain};
use mdn_core::fixed::{QPrediction, QScratch};

/// One fixed-point prediction, in the network's output units: weights Q15,
/// means Q16.16, variances Q32 (unsigned, saturating). Its first six
/// fields are mdn-core's `QPrediction`, in its order and layout (the
/// evaluation writes them in place).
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
    /// Explained (epistemic) variance per output, Q32.
    pub explained: [u64; UALFD_OUTPUTS],
    /// Unexplained (aleatoric) variance per output, Q32.
    pub unexplained: [u64; UALFD_OUTPUTS],
    /// The MAP prediction (μ of the heaviest component), Q16.16.
    pub map: [i32; UALFD_OUTPUTS],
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

/// The `QPrediction` that `ualfd_qprediction_t` begins with.
type Prefix = QPrediction<UALFD_MIXTURES, UALFD_OUTPUTS>;

// The prefix is `QPrediction` field for field (both `repr(C)`), so a
// `ualfd_qprediction_t` can be written as one.
const _: () = {
    use core::mem::{align_of, offset_of, size_of};
    assert!(offset_of!(ualfd_qprediction_t, weights) == offset_of!(Prefix, weights));
    assert!(offset_of!(ualfd_qprediction_t, means) == offset_of!(Prefix, means));
    assert!(offset_of!(ualfd_qprediction_t, variances) == offset_of!(Prefix, variances));
    assert!(offset_of!(ualfd_qprediction_t, mean) == offset_of!(Prefix, mean));
    assert!(offset_of!(ualfd_qprediction_t, explained) == offset_of!(Prefix, explained));
    assert!(offset_of!(ualfd_qprediction_t, unexplained) == offset_of!(Prefix, unexplained));
    assert!(offset_of!(ualfd_qprediction_t, map) >= size_of::<Prefix>());
    assert!(align_of::<ualfd_qprediction_t>() >= align_of::<Prefix>());
};

// SAFETY: repr(C), integers only.
unsafe impl Plain for ualfd_qprediction_t {}

impl ualfd_qprediction_t {
    /// All zero: the output of a failed call.
    pub(crate) const ZERO: ualfd_qprediction_t = ualfd_qprediction_t {
        weights: [0; UALFD_MIXTURES],
        means: [[0; UALFD_OUTPUTS]; UALFD_MIXTURES],
        variances: [[0; UALFD_OUTPUTS]; UALFD_MIXTURES],
        mean: [0; UALFD_OUTPUTS],
        explained: [0; UALFD_OUTPUTS],
        unexplained: [0; UALFD_OUTPUTS],
        map: [0; UALFD_OUTPUTS],
        total: [0; UALFD_OUTPUTS],
        explained_sum: 0,
        unexplained_sum: 0,
        total_sum: 0,
        map_component: 0,
    };

    /// Evaluates `net` on `x` into `self`: the prediction in place, then the
    /// fields derived from it.
    fn evaluate(&mut self, net: &QNet, x: &[i32; UALFD_INPUTS]) {
        let mut scratch = QScratch::new();
        let p = self.prediction_mut();
        net.evaluate_into(x, &mut scratch, p);
        let (map, explained_sum, unexplained_sum, total_sum, map_component) =
            (p.map_prediction(), p.explained_sum(), p.unexplained_sum(), p.total_sum(), p.map_component());
        self.map = map;
        for ((t, e), u) in self.total.iter_mut().zip(&self.explained).zip(&self.unexplained) {
            *t = e.saturating_add(*u);
        }
        self.explained_sum = explained_sum;
        self.unexplained_sum = unexplained_sum;
        self.total_sum = total_sum;
        self.map_component = u32::try_from(map_component).unwrap_or(0);
    }

    /// The `QPrediction` this struct begins with.
    fn prediction_mut(&mut self) -> &mut Prefix {
        // SAFETY: both are `repr(C)` and the prefix's fields are this
        // struct's first ones at the same offsets (the assertions above);
        // every bit pattern of these integer arrays is valid.
        unsafe { &mut *(self as *mut ualfd_qprediction_t).cast::<Prefix>() }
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

/// Verifies the signed blob `blob` around a fixed-point network blob and
/// only then loads it into `net`; as `ualfd_net_load_signed` (25.1 M
/// instructions for the paper's fixed-point network on a Cortex-M4F).
///
/// # Errors
/// As `ualfd_net_load_signed`, then as `ualfd_qnet_load`.
///
/// # Safety
/// As `ualfd_net_load_signed`, for a `ualfd_qnet_t`.
#[cfg(feature = "signed")]
#[no_mangle]
pub unsafe extern "C" fn ualfd_qnet_load_signed(
    net: *mut ualfd_qnet_t,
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

/// Evaluates the fixed-point network in `net` on the raw features `x`
/// (`UALFD_INPUTS` values, Q16.16) and writes the prediction to `out`, in place
/// (about 3.4 KB of stack, its 3 KB scratch included).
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
    out.evaluate(net, x);
    Ok(())
}
