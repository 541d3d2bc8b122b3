//! What a loaded network says about itself: its calibrated threshold and
//! its provenance, for the ECU's diagnostic record.

use crate::status::{ualfd_error_t, ualfd_status_t};
use crate::storage::answer;
use crate::storage::{self, ualfd_net_t, ualfd_qnet_t, Plain};
use mdn_core::blob::{Metadata, NOTE_CAPACITY};

/// Bytes of `ualfd_net_info_t.note`: the blob's note (at most 32 bytes) and a NUL.
pub const UALFD_NOTE_BYTES: usize = 33;
const _: () = assert!(UALFD_NOTE_BYTES == NOTE_CAPACITY + 1);

/// A loaded network's calibrated threshold and provenance.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ualfd_net_info_t {
    /// The trainer's seed.
    pub seed: u64,
    /// Hash of the training data.
    pub data_hash: u64,
    /// The calibrated threshold of a fixed-point network, Q32 (0 without
    /// one, and for an f32 network).
    pub safe_threshold_q32: u64,
    /// The calibrated threshold on ln of the summed explained variance
    /// (for a fixed-point network: ln of `safe_threshold_q32`); 0 without one.
    pub ln_safe_threshold: f32,
    /// 1 if the blob carries a calibrated safe-mode threshold, else 0.
    pub has_safe_threshold: u8,
    /// Model kind: 0 untrained, 1 MDN, 2 density network, 3 RegNet, 4 MC dropout.
    pub model_kind: u8,
    /// The blob's note (UTF-8), NUL-terminated.
    pub note: [u8; UALFD_NOTE_BYTES],
}

// SAFETY: repr(C), integers, a float and bytes.
unsafe impl Plain for ualfd_net_info_t {}

impl ualfd_net_info_t {
    pub(crate) const ZERO: ualfd_net_info_t = ualfd_net_info_t {
        seed: 0,
        data_hash: 0,
        safe_threshold_q32: 0,
        ln_safe_threshold: 0.0,
        has_safe_threshold: 0,
        model_kind: 0,
        note: [0; UALFD_NOTE_BYTES],
    };

    fn of(meta: &Metadata, ln_threshold: Option<f32>, threshold_q32: Option<u64>) -> ualfd_net_info_t {
        let mut note = [0; UALFD_NOTE_BYTES];
        for (n, b) in note.iter_mut().zip(meta.note.as_str().bytes()) {
            *n = b;
        }
        ualfd_net_info_t {
            seed: meta.seed,
            data_hash: meta.data_hash,
            safe_threshold_q32: threshold_q32.unwrap_or(0),
            ln_safe_threshold: ln_threshold.unwrap_or(0.0),
            has_safe_threshold: ln_threshold.is_some().into(),
            model_kind: meta.kind.code(),
            note,
        }
    }
}

/// Writes what the loaded f32 network `net` says about itself to `out`.
///
/// # Errors
/// `UALFD_ERR_NOT_READY`, `UALFD_ERR_NULL_POINTER`, `UALFD_ERR_MISALIGNED`.
///
/// # Safety
/// `net` is NULL or points to a `ualfd_net_t` not being loaded during the
/// call; `out` and `detail` are NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn ualfd_net_info(
    net: *const ualfd_net_t,
    out: *mut ualfd_net_info_t,
    detail: *mut ualfd_error_t,
) -> ualfd_status_t {
    // SAFETY: the caller's promises, passed on.
    unsafe {
        answer(out, detail, ualfd_net_info_t::ZERO, |out| {
            let n = storage::ready(net)?;
            *out = ualfd_net_info_t::of(n.meta(), n.safe_threshold(), None);
            Ok(())
        })
    }
}

/// `ualfd_net_info` for a fixed-point network.
///
/// # Errors
/// As `ualfd_net_info`.
///
/// # Safety
/// As `ualfd_net_info`, for a `ualfd_qnet_t`.
#[no_mangle]
pub unsafe extern "C" fn ualfd_qnet_info(
    net: *const ualfd_qnet_t,
    out: *mut ualfd_net_info_t,
    detail: *mut ualfd_error_t,
) -> ualfd_status_t {
    // SAFETY: the caller's promises, passed on.
    unsafe {
        answer(out, detail, ualfd_net_info_t::ZERO, |out| {
            let n = storage::ready(net)?;
            *out =
                ualfd_net_info_t::of(n.meta(), crate::paper::ln_of_q32(n.safe_threshold_q32()), n.safe_threshold_q32());
            Ok(())
        })
    }
}
