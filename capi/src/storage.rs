//! Caller-provided memory: the opaque storage types of the header, and the
//! checks that turn C's pointers into Rust references.
//!
//! Each storage type (`ualfd_net_t`, `ualfd_qnet_t`, `ualfd_density_t`,
//! `ualfd_qdensity_t`, `ualfd_controller_t`, `ualfd_qcontroller_t`) is an array of `u64`
//! words, so a C object of that type has the size and the 8-byte alignment
//! the Rust value inside needs; the word counts are literals (the header
//! states them) and compile-time assertions below check them on every
//! target. Inside, a [`Slot`]: a state word, then the value. The state word
//! reads [`READY`] only once a load or an initialisation has succeeded, so a
//! storage that was never loaded (zero in a C `static`, anything on the
//! stack) is refused as [`ualfd_status_t::UALFD_ERR_NOT_READY`] rather than
//! read as a network.
//!
//! A network is put in place field by field ([`InPlace`]), never built on
//! the stack first: the paper's f32 network is 323 KB, far more than an
//! ECU's stack.

use crate::paper::{Density, Net, QDensity, QNet};
use crate::policy::{Policy, QPolicy};
use crate::status::{done, ualfd_error_t, ualfd_status_t};
use core::mem::{align_of, size_of};
use core::ptr::addr_of_mut;
use mdn_core::ensemble::EnsembleMember;
use ualfd_controller::fixed::QController;
use ualfd_controller::Controller;

/// Storage words of `ualfd_net_t` (8 bytes each): the f32 paper network.
pub const UALFD_NET_WORDS: usize = 40364;
/// Storage words of `ualfd_qnet_t`: the fixed-point paper network.
pub const UALFD_QNET_WORDS: usize = 20617;
/// Storage words of `ualfd_density_t`: the f32 feature density.
pub const UALFD_DENSITY_WORDS: usize = 2311;
/// Storage words of `ualfd_qdensity_t`: the integer feature density.
pub const UALFD_QDENSITY_WORDS: usize = 2247;
/// Storage words of `ualfd_controller_t`: the f32 controller.
pub const UALFD_CONTROLLER_WORDS: usize = 281;
/// Storage words of `ualfd_qcontroller_t`: the integer controller.
pub const UALFD_QCONTROLLER_WORDS: usize = 409;

/// Memory for one f32 paper network, loaded by `ualfd_net_load`.
/// Declare it `static` (323 KB): it need not be initialised.
#[repr(C)]
pub struct ualfd_net_t {
    _opaque: [u64; UALFD_NET_WORDS],
}

/// Memory for one fixed-point paper network, loaded by
/// `ualfd_qnet_load` (165 KB).
#[repr(C)]
pub struct ualfd_qnet_t {
    _opaque: [u64; UALFD_QNET_WORDS],
}

/// Memory for one f32 feature density, loaded by `ualfd_density_load`
/// (18 KB).
#[repr(C)]
pub struct ualfd_density_t {
    _opaque: [u64; UALFD_DENSITY_WORDS],
}

/// Memory for one integer feature density, loaded by
/// `ualfd_qdensity_load` (18 KB).
#[repr(C)]
pub struct ualfd_qdensity_t {
    _opaque: [u64; UALFD_QDENSITY_WORDS],
}

/// Memory for one f32 controller, set up by `ualfd_controller_init`.
#[repr(C)]
pub struct ualfd_controller_t {
    _opaque: [u64; UALFD_CONTROLLER_WORDS],
}

/// Memory for one integer controller, set up by
/// `ualfd_qcontroller_init`.
#[repr(C)]
pub struct ualfd_qcontroller_t {
    _opaque: [u64; UALFD_QCONTROLLER_WORDS],
}

/// The state word of a slot whose value is valid: "UALFDRDY".
pub const READY: u64 = u64::from_be_bytes(*b"UALFDRDY");

/// What lives in a storage type: the state word, then the value.
#[repr(C)]
pub struct Slot<T> {
    state: u64,
    value: T,
}

/// The f32 controller in its storage (its policy's storages borrowed for as
/// long as the C caller keeps them, see `ualfd_controller_init`).
pub type CController = Controller<'static, Policy>;
/// The integer controller in its storage.
pub type CQController = QController<'static, QPolicy>;

/// A storage type and the value it holds.
pub trait Storage {
    /// The value.
    type Value;
}
impl Storage for ualfd_net_t {
    type Value = Net;
}
impl Storage for ualfd_qnet_t {
    type Value = QNet;
}
impl Storage for ualfd_density_t {
    type Value = Density;
}
impl Storage for ualfd_qdensity_t {
    type Value = QDensity;
}
impl Storage for ualfd_controller_t {
    type Value = CController;
}
impl Storage for ualfd_qcontroller_t {
    type Value = CQController;
}

/// `Slot<S::Value>` fits `S` and `S` is aligned enough for it.
#[allow(dead_code)] // used by the assertions below (Rust 1.88 does not count those)
const fn fits<S: Storage>() -> bool {
    size_of::<Slot<S::Value>>() <= size_of::<S>() && align_of::<Slot<S::Value>>() <= align_of::<S>()
}
const _: () = assert!(fits::<ualfd_net_t>(), "UALFD_NET_WORDS is too small for this target");
const _: () = assert!(fits::<ualfd_qnet_t>(), "UALFD_QNET_WORDS is too small for this target");
const _: () = assert!(fits::<ualfd_density_t>(), "UALFD_DENSITY_WORDS is too small for this target");
const _: () = assert!(fits::<ualfd_qdensity_t>(), "UALFD_QDENSITY_WORDS is too small for this target");
const _: () = assert!(fits::<ualfd_controller_t>(), "UALFD_CONTROLLER_WORDS is too small for this target");
const _: () = assert!(fits::<ualfd_qcontroller_t>(), "UALFD_QCONTROLLER_WORDS is too small for this target");

/// Bytes of `S` that its slot does not use (the headroom for 64-bit hosts,
/// whose references are wider; a test keeps it small).
pub const fn spare_bytes<S: Storage>() -> usize {
    size_of::<S>().saturating_sub(size_of::<Slot<S::Value>>())
}

/// A value that can be made valid in place, without a copy through the stack.
pub trait InPlace {
    /// Writes a valid (empty) value at `p`.
    ///
    /// # Safety
    /// `p` is valid for writes of `Self` and aligned.
    unsafe fn init_in_place(p: *mut Self);
}

impl InPlace for Net {
    unsafe fn init_in_place(p: *mut Self) {
        // SAFETY: `p` is valid for writes (the caller's promise), and all-zero
        // bytes are a valid (empty) value of `mdn_core::Network`, which its
        // docs guarantee and its tests keep true.
        unsafe { p.write_bytes(0, 1) }
    }
}

impl InPlace for QNet {
    unsafe fn init_in_place(p: *mut Self) {
        // SAFETY: as for `Net`: `mdn_core::fixed::QNetwork` makes the same
        // guarantee.
        unsafe { p.write_bytes(0, 1) }
    }
}

impl InPlace for Density {
    unsafe fn init_in_place(p: *mut Self) {
        // SAFETY: as for `Net`: all-zero bytes are `FeatureDensity::zeroed()`
        // (its docs say so; the test below checks it).
        unsafe { p.write_bytes(0, 1) }
    }
}

impl InPlace for QDensity {
    unsafe fn init_in_place(p: *mut Self) {
        // SAFETY: as for `Density`, with `QFeatureDensity::zeroed()`.
        unsafe { p.write_bytes(0, 1) }
    }
}

/// A network or a signal that loads from a blob.
pub trait Load {
    /// `load_into` of the network type: validates, and changes nothing on
    /// an error.
    fn load(&mut self, bytes: &[u8]) -> Result<(), mdn_core::BlobError>;
}
impl Load for Net {
    fn load(&mut self, bytes: &[u8]) -> Result<(), mdn_core::BlobError> {
        self.load_into(bytes)
    }
}
impl Load for QNet {
    fn load(&mut self, bytes: &[u8]) -> Result<(), mdn_core::BlobError> {
        self.load_into(bytes)
    }
}
impl Load for Density {
    fn load(&mut self, bytes: &[u8]) -> Result<(), mdn_core::BlobError> {
        self.load_into(bytes)
    }
}
impl Load for QDensity {
    fn load(&mut self, bytes: &[u8]) -> Result<(), mdn_core::BlobError> {
        self.load_into(bytes)
    }
}

/// Loads the blob of `len` bytes at `blob` into the storage `net`: the value
/// is made valid in place unless a network is loaded already, then
/// validated and overwritten by the blob; ready only if that succeeded.
///
/// # Safety
/// `net` is NULL or points to memory of type `S` that nothing else uses
/// during the call; `blob` is NULL or valid for reads of `len` bytes.
pub unsafe fn load<S: Storage>(net: *mut S, blob: *const u8, len: usize) -> Result<(), ualfd_error_t>
where
    S::Value: InPlace + Load,
{
    // SAFETY: the caller's promises.
    let bytes = unsafe { bytes(blob, len) }?;
    // SAFETY: as above.
    let slot = unsafe { prepare(net) }?;
    slot.value.load(bytes)?;
    slot.set_ready();
    Ok(())
}

/// Verifies the signed blob of `len` bytes at `blob` against the 32-byte
/// Ed25519 public key at `public_key` and `minimum_version`
/// ([`mdn_core::signed::verify`]) and only then loads the blob inside into
/// `net` with [`load`]; writes the loaded model version to
/// `model_version` if it is not NULL.
///
/// # Safety
/// As [`load`]; `public_key` is NULL or valid for reads of 32 bytes;
/// `model_version` is NULL or valid for writes.
#[cfg(feature = "signed")]
pub unsafe fn load_signed<S: Storage>(
    net: *mut S,
    blob: *const u8,
    len: usize,
    public_key: *const u8,
    minimum_version: u32,
    model_version: *mut u32,
) -> Result<(), ualfd_error_t>
where
    S::Value: InPlace + Load,
{
    // SAFETY: the caller's promises.
    let signed = unsafe { bytes(blob, len) }?;
    // SAFETY: as above; NULL is refused by `bytes` (32 > 0).
    let key = unsafe { bytes(public_key, mdn_core::signed::KEY_LEN) }?;
    let key: &[u8; mdn_core::signed::KEY_LEN] =
        key.try_into().map_err(|_| ualfd_status_t::UALFD_ERR_INVALID_PUBLIC_KEY)?;
    let key = mdn_core::signed::PublicKey::from_bytes(key)?;
    let verified = mdn_core::signed::verify(signed, &key, minimum_version)?;
    // SAFETY: as above; the inner blob lies within the caller's bytes.
    unsafe { load(net, verified.blob.as_ptr(), verified.blob.len()) }?;
    if model_version.is_aligned() {
        // SAFETY: NULL or valid for writes (the caller's promise), aligned.
        if let Some(v) = unsafe { model_version.as_mut() } {
            *v = verified.model_version;
        }
    }
    Ok(())
}

/// Loads the ensemble blob of `len` bytes at `blob` into the `count`
/// storages at `nets`, member `i` into `nets[i]`. The blob is checked whole
/// (every member, and that `count` storages of this type take it) before
/// any storage is touched; then each is loaded and made ready.
///
/// # Safety
/// `nets` is NULL or points to `count` consecutive storages of type `S`
/// that nothing else uses during the call; `blob` is NULL or valid for
/// reads of `len` bytes.
pub unsafe fn load_ensemble<S: Storage>(
    nets: *mut S,
    count: usize,
    blob: *const u8,
    len: usize,
) -> Result<(), ualfd_error_t>
where
    S::Value: InPlace + EnsembleMember,
{
    // SAFETY: the caller's promises.
    let bytes = unsafe { bytes(blob, len) }?;
    let ensemble = mdn_core::ensemble::EnsembleBlob::parse(bytes)?;
    ensemble.fits::<S::Value>(count)?;
    slot_ptr(nets)?;
    for (i, member) in ensemble.members().enumerate() {
        // SAFETY: `i < count` (fits), so `nets + i` is one of the caller's storages.
        let slot = unsafe { prepare(nets.add(i)) }?;
        let failed = |error| mdn_core::ensemble::EnsembleError { member: Some(i), error };
        slot.value.load_member(member).map_err(failed)?;
        slot.set_ready();
    }
    Ok(())
}

/// `p` as a slot pointer: not null, aligned.
fn slot_ptr<S: Storage>(p: *mut S) -> Result<*mut Slot<S::Value>, ualfd_status_t> {
    let slot = p.cast::<Slot<S::Value>>();
    if slot.is_null() {
        Err(ualfd_status_t::UALFD_ERR_NULL_POINTER)
    } else if !slot.is_aligned() {
        Err(ualfd_status_t::UALFD_ERR_MISALIGNED)
    } else {
        Ok(slot)
    }
}

/// The value in `p`, made valid in place first unless it is [`READY`], with
/// a handle to mark it ready.
///
/// # Safety
/// `p` is null or points to memory of type `S` that nothing else uses for
/// the returned lifetime.
pub unsafe fn prepare<'a, S: Storage>(p: *mut S) -> Result<Prepared<'a, S::Value>, ualfd_status_t>
where
    S::Value: InPlace,
{
    let slot = slot_ptr(p)?;
    // SAFETY: `slot` is aligned and points into the caller's storage of
    // size `S` (which `fits::<S>` checks); the state word is a plain u64.
    let state = unsafe { &mut *addr_of_mut!((*slot).state) };
    // SAFETY: as above; only the address is taken.
    let value = unsafe { addr_of_mut!((*slot).value) };
    if *state != READY {
        // SAFETY: `value` is valid for writes and aligned (above).
        unsafe { S::Value::init_in_place(value) };
    }
    // SAFETY: the value is now valid: either READY (a valid value was
    // written before) or initialised just above.
    Ok(Prepared { state, value: unsafe { &mut *value } })
}

/// A valid value in its storage, and its state word.
pub struct Prepared<'a, T> {
    state: &'a mut u64,
    /// The value.
    pub value: &'a mut T,
}

impl<T> Prepared<'_, T> {
    /// Marks the storage's value ready for use.
    pub fn set_ready(self) {
        *self.state = READY;
    }
}

/// Writes `value` into the storage `p` and marks it ready (a small value,
/// such as a controller, built on the stack first).
///
/// # Safety
/// `p` is null or points to memory of type `S` that nothing else uses.
pub unsafe fn put<S: Storage>(p: *mut S, value: S::Value) -> Result<(), ualfd_status_t> {
    let slot = slot_ptr(p)?;
    // SAFETY: aligned, inside the caller's storage (as in `prepare`); the old
    // value, if any, needs no drop (no stored type implements `Drop`).
    unsafe {
        addr_of_mut!((*slot).value).write(value);
        addr_of_mut!((*slot).state).write(READY);
    }
    Ok(())
}

/// The ready value in `p`.
///
/// # Safety
/// `p` is null or points to memory of type `S` that is not written for the
/// returned lifetime.
pub unsafe fn ready<'a, S: Storage>(p: *const S) -> Result<&'a S::Value, ualfd_status_t> {
    let slot = slot_ptr(p.cast_mut())?;
    // SAFETY: aligned and inside the storage; the value is valid once the
    // state word reads READY (set only after a valid value was written).
    unsafe {
        if *addr_of_mut!((*slot).state) != READY {
            return Err(ualfd_status_t::UALFD_ERR_NOT_READY);
        }
        Ok(&*addr_of_mut!((*slot).value))
    }
}

/// The ready value in `p`, mutable.
///
/// # Safety
/// `p` is null or points to memory of type `S` that nothing else uses for
/// the returned lifetime.
pub unsafe fn ready_mut<'a, S: Storage>(p: *mut S) -> Result<&'a mut S::Value, ualfd_status_t> {
    let slot = slot_ptr(p)?;
    // SAFETY: as in `ready`, and the caller promises exclusive use.
    unsafe {
        if *addr_of_mut!((*slot).state) != READY {
            return Err(ualfd_status_t::UALFD_ERR_NOT_READY);
        }
        Ok(&mut *addr_of_mut!((*slot).value))
    }
}

/// A C struct of plain numbers, for which every bit pattern is valid.
///
/// # Safety
/// Implement only for `repr(C)` structs of integers and floats.
pub unsafe trait Plain {}

/// `p` as an output reference.
///
/// # Safety
/// `p` is null or valid for writes of `T` for the returned lifetime.
pub unsafe fn out<'a, T: Plain>(p: *mut T) -> Result<&'a mut T, ualfd_status_t> {
    if p.is_null() {
        Err(ualfd_status_t::UALFD_ERR_NULL_POINTER)
    } else if !p.is_aligned() {
        Err(ualfd_status_t::UALFD_ERR_MISALIGNED)
    } else {
        // SAFETY: not null, aligned, valid for writes (the caller's promise),
        // and any bits are a valid `T` (`Plain`).
        Ok(unsafe { &mut *p })
    }
}

/// `p` as an input reference.
///
/// # Safety
/// `p` is null or valid for reads of `T` for the returned lifetime.
pub unsafe fn input<'a, T: Plain>(p: *const T) -> Result<&'a T, ualfd_status_t> {
    if p.is_null() {
        Err(ualfd_status_t::UALFD_ERR_NULL_POINTER)
    } else if !p.is_aligned() {
        Err(ualfd_status_t::UALFD_ERR_MISALIGNED)
    } else {
        // SAFETY: as in `out`, for reads.
        Ok(unsafe { &*p })
    }
}

/// `p` as an input reference, or none when it is NULL.
///
/// # Safety
/// `p` is null or valid for reads of `T` for the returned lifetime.
pub unsafe fn optional_input<'a, T: Plain>(p: *const T) -> Result<Option<&'a T>, ualfd_status_t> {
    if p.is_null() {
        Ok(None)
    } else {
        // SAFETY: the caller's promise, passed on.
        unsafe { input(p) }.map(Some)
    }
}

/// `n` values at `p` as an array (`N` is the input count).
///
/// # Safety
/// `p` is null or valid for reads of `N` values of `T`.
pub unsafe fn array<'a, T: Copy, const N: usize>(p: *const T) -> Result<&'a [T; N], ualfd_status_t> {
    let a = p.cast::<[T; N]>();
    if a.is_null() {
        Err(ualfd_status_t::UALFD_ERR_NULL_POINTER)
    } else if !a.is_aligned() {
        Err(ualfd_status_t::UALFD_ERR_MISALIGNED)
    } else {
        // SAFETY: not null, aligned; `N` readable values (the caller's
        // promise); f32 and i32 have no invalid bits.
        Ok(unsafe { &*a })
    }
}

/// `len` bytes at `p` (`p` may be null when `len` is 0).
///
/// # Safety
/// `p` is null or valid for reads of `len` bytes.
pub unsafe fn bytes<'a>(p: *const u8, len: usize) -> Result<&'a [u8], ualfd_status_t> {
    if p.is_null() {
        if len == 0 {
            Ok(&[])
        } else {
            Err(ualfd_status_t::UALFD_ERR_NULL_POINTER)
        }
    } else {
        // SAFETY: `len` readable bytes at `p` (the caller's promise).
        Ok(unsafe { core::slice::from_raw_parts(p, len) })
    }
}

/// Runs `f`, which writes its answer into `out` in place (no copy of the
/// answer through the stack), and writes its detail to `detail`; on an error
/// `out` is set to `zero`, so that a failed call leaves no stale or NaN values.
///
/// # Safety
/// `out` and `detail` are NULL or valid for writes of their types.
pub unsafe fn answer<T: Plain>(
    out: *mut T,
    detail: *mut ualfd_error_t,
    zero: T,
    f: impl FnOnce(&mut T) -> Result<(), ualfd_error_t>,
) -> ualfd_status_t {
    // SAFETY: the caller's promise.
    let r = unsafe { self::out(out) }.map_err(ualfd_error_t::of).and_then(|out| {
        let r = f(out);
        if r.is_err() {
            *out = zero;
        }
        r
    });
    // SAFETY: as above.
    unsafe { done(detail, r) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zeroed_memory_is_an_empty_density() {
        let mut d: Box<core::mem::MaybeUninit<Density>> = Box::new(core::mem::MaybeUninit::uninit());
        let mut q: Box<core::mem::MaybeUninit<QDensity>> = Box::new(core::mem::MaybeUninit::uninit());
        // SAFETY: the pointers are valid for writes; init_in_place makes the values valid.
        let (d, q) = unsafe {
            Density::init_in_place(d.as_mut_ptr());
            QDensity::init_in_place(q.as_mut_ptr());
            (d.assume_init(), q.assume_init())
        };
        assert_eq!(*d, Density::zeroed());
        assert_eq!(*q, QDensity::zeroed());
    }

    #[test]
    fn storage_words_are_tight_on_this_host() {
        // At most one word of headroom for the networks (same layout on 32-
        // and 64-bit targets) and 128 bytes for the controllers (wider
        // references on a 64-bit host).
        assert!(spare_bytes::<ualfd_net_t>() < 8, "{}", spare_bytes::<ualfd_net_t>());
        assert!(spare_bytes::<ualfd_qnet_t>() < 8, "{}", spare_bytes::<ualfd_qnet_t>());
        assert!(spare_bytes::<ualfd_density_t>() < 8, "{}", spare_bytes::<ualfd_density_t>());
        assert!(spare_bytes::<ualfd_qdensity_t>() < 8, "{}", spare_bytes::<ualfd_qdensity_t>());
        assert!(spare_bytes::<ualfd_controller_t>() < 128, "{}", spare_bytes::<ualfd_controller_t>());
        assert!(spare_bytes::<ualfd_qcontroller_t>() < 128, "{}", spare_bytes::<ualfd_qcontroller_t>());
    }
}
