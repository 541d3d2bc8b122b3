//! The novelty signal and the ensemble: load a feature density (f32 or
//! integer) for the novelty gate, and an ensemble blob into
//! `UALFD_ENSEMBLE_MEMBERS` network storages.

use crate::status::{done, ualfd_error_t, ualfd_status_t};
use crate::storage::{self, ualfd_density_t, ualfd_net_t, ualfd_qdensity_t, ualfd_qnet_t};

/// Validates the feature-density blob `blob` (`len` bytes: a novelty blob,
/// format `MDNV`, of the paper network's 256 features, rank
/// `UALFD_DENSITY_RANK`, `UALFD_DENSITY_COMPONENTS` components) and, only
/// if it passes, loads it into `density`. On an error `density` is
/// unchanged.
///
/// # Errors
/// `UALFD_ERR_NULL_POINTER`, `UALFD_ERR_MISALIGNED`, or a blob error:
/// `UALFD_ERR_FIELD_SIGNAL_KIND` for another signal,
/// `UALFD_ERR_SHAPE_MISMATCH` (index 5–7) for other sizes,
/// `UALFD_ERR_NON_FINITE_WEIGHT`, `UALFD_ERR_FIELD_NEGATIVE`.
///
/// # Safety
/// `density` is NULL or points to a `ualfd_density_t` that no controller
/// uses and no other thread touches during the call; `blob` is NULL or
/// valid for `len` bytes; `detail` is NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn ualfd_density_load(
    density: *mut ualfd_density_t,
    blob: *const u8,
    len: usize,
    detail: *mut ualfd_error_t,
) -> ualfd_status_t {
    // SAFETY: the caller's promises, passed on.
    unsafe { done(detail, storage::load(density, blob, len)) }
}

/// As `ualfd_density_load`, for the integer feature density (signal kind
/// `QFeatureDensity`) into a `ualfd_qdensity_t`;
/// `UALFD_ERR_FIELD_NOVELTY_WORD` for a value outside its type.
///
/// # Errors
/// As `ualfd_density_load`.
///
/// # Safety
/// As `ualfd_density_load`, for a `ualfd_qdensity_t`.
#[no_mangle]
pub unsafe extern "C" fn ualfd_qdensity_load(
    density: *mut ualfd_qdensity_t,
    blob: *const u8,
    len: usize,
    detail: *mut ualfd_error_t,
) -> ualfd_status_t {
    // SAFETY: the caller's promises, passed on.
    unsafe { done(detail, storage::load(density, blob, len)) }
}

/// Validates the ensemble blob `blob` (`len` bytes, format `MDNE`: f32
/// members of the paper's sizes) whole and, only if it passes, loads member
/// `i` into `nets[i]` for each of the `count` storages.
///
/// # Errors
/// `UALFD_ERR_SHAPE_MISMATCH` (index 8) when `count` is not the blob's
/// member count; `UALFD_ERR_FIELD_ENSEMBLE_MEMBERS`,
/// `UALFD_ERR_FIELD_DUPLICATE_MEMBER`; any network blob error of a member,
/// with `detail.member` = 1 + that member; `UALFD_ERR_NULL_POINTER`,
/// `UALFD_ERR_MISALIGNED`. On an error no storage has changed.
///
/// # Safety
/// `nets` is NULL or points to `count` consecutive `ualfd_net_t` (an array)
/// that no controller uses and no other thread touches during the call;
/// `blob` is NULL or valid for `len` bytes; `detail` is NULL or valid for
/// writes.
#[no_mangle]
pub unsafe extern "C" fn ualfd_ensemble_load(
    nets: *mut ualfd_net_t,
    count: usize,
    blob: *const u8,
    len: usize,
    detail: *mut ualfd_error_t,
) -> ualfd_status_t {
    // SAFETY: the caller's promises, passed on.
    unsafe { done(detail, storage::load_ensemble(nets, count, blob, len)) }
}

/// As `ualfd_ensemble_load`, for a fixed-point ensemble (members of blob
/// format 2) into `ualfd_qnet_t` storages.
///
/// # Errors
/// As `ualfd_ensemble_load`.
///
/// # Safety
/// As `ualfd_ensemble_load`, for `ualfd_qnet_t`.
#[no_mangle]
pub unsafe extern "C" fn ualfd_qensemble_load(
    nets: *mut ualfd_qnet_t,
    count: usize,
    blob: *const u8,
    len: usize,
    detail: *mut ualfd_error_t,
) -> ualfd_status_t {
    // SAFETY: the caller's promises, passed on.
    unsafe { done(detail, storage::load_ensemble(nets, count, blob, len)) }
}
