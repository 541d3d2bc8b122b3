//! Weights in flash: turn a network into a Rust expression for a `static`.
//!
//! A firmware's `build.rs` loads a blob (validating it exactly as at run
//! time) and writes the expression with [`write_expr`] to a file in
//! `OUT_DIR` (its example shows the build side); the firmware then holds the
//! network in flash with no copy to RAM, checked by the compiler (the
//! expression builds it with the `const fn` [`Network::from_parts`], whose
//! error stops the build):
//! `static NET: mdn_core::Network<7, 256, 256, 10, 2> = include!(concat!(env!("OUT_DIR"), "/model.rs"));`.
//! [`write_qexpr`] does the same for a fixed-point network,
//! [`write_density_expr`] and [`write_qdensity_expr`] for a feature density
//! (with its calibrated threshold).
//!
//! Every float is written with Rust's shortest round-trip formatting, so the
//! static holds exactly the blob's bits.

use crate::blob::{Metadata, ModelKind};
use crate::Network;
use core::fmt::{self, Write};

/// Writes `net` as a `::mdn_core::Network::from_parts(..)` expression for a
/// `static` (an error of the checks is a compile error there).
///
/// ```
/// use mdn_core::{codegen, Network};
///
/// // In build.rs: the blob (here written in place) validated as at run time …
/// let meta = mdn_core::blob::Metadata {
///     kind: mdn_core::blob::ModelKind::Mdn,
///     seed: 7,
///     data_hash: 9,
///     note: mdn_core::blob::Note::new("hi"),
/// };
/// let parts = mdn_core::NetworkParts { mean_b: [[-1.0], [1.0]], meta, ..mdn_core::NetworkParts::zeroed() };
/// let source = Network::<2, 4, 4, 2, 1>::from_parts(parts)?;
/// let mut bytes = vec![0u8; source.blob_len()?];
/// source.write_blob(&mut bytes)?;
/// let mut net = Box::new(Network::<2, 4, 4, 2, 1>::zeroed());
/// net.load_into(&bytes)?;
/// // … and written as a Rust expression, for `std::fs::write(out_dir.join("model.rs"), src)`.
/// let mut src = String::new();
/// codegen::write_expr(&net, &mut src)?;
/// assert!(src.starts_with("match ::mdn_core::Network::from_parts(::mdn_core::NetworkParts {"));
/// assert!(src.contains("mean_b: [[-1.0,],\n[1.0,],\n],"));
/// // The metadata travels too: kind, seed, data hash and note.
/// assert!(src.contains("kind: ::mdn_core::blob::ModelKind::Mdn, seed: 7, data_hash: 9, note: ::mdn_core::blob::Note { len: 2, bytes: [104, 105, 0,"));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// Only those of the writer.
pub fn write_expr<W: Write, const IN: usize, const H1: usize, const H2: usize, const K: usize, const D: usize>(
    net: &Network<IN, H1, H2, K, D>,
    w: &mut W,
) -> fmt::Result {
    w.write_str("match ::mdn_core::Network::from_parts(::mdn_core::NetworkParts {\n")?;
    let p = net.to_parts();
    field(w, "input_mean", &p.input_mean)?;
    field(w, "input_std", &p.input_std)?;
    field(w, "output_mean", &p.output_mean)?;
    field(w, "output_std", &p.output_std)?;
    matrix(w, "w1_tiled", &p.w1_tiled)?;
    field(w, "b1", &p.b1)?;
    matrix(w, "w2_tiled", &p.w2_tiled)?;
    field(w, "b2", &p.b2)?;
    matrix(w, "logit_w_tiled", &p.logit_w_tiled)?;
    field(w, "logit_b", &p.logit_b)?;
    w.write_str("mean_w_tiled: [")?;
    for m in &p.mean_w_tiled {
        rows(w, m)?;
        w.write_str(",")?;
    }
    w.write_str("],\n")?;
    matrix(w, "mean_b", &p.mean_b)?;
    w.write_str("var_w_tiled: [")?;
    for m in &p.var_w_tiled {
        rows(w, m)?;
        w.write_str(",")?;
    }
    w.write_str("],\n")?;
    matrix(w, "var_b", &p.var_b)?;
    writeln!(w, "sigma_max: {:?}f32,", p.sigma_max)?;
    match p.safe_threshold {
        Some(t) => writeln!(w, "safe_threshold: Some({t:?}f32),")?,
        None => w.write_str("safe_threshold: None,\n")?,
    }
    meta(w, &p.meta)?;
    w.write_str("}) {\nOk(net) => net,\nErr(_) => panic!(\"the network does not pass mdn-core's checks\"),\n}\n")
}

fn list<W: Write>(w: &mut W, v: &[f32]) -> fmt::Result {
    w.write_str("[")?;
    for x in v {
        write!(w, "{x:?},")?;
    }
    w.write_str("]")
}

fn field<W: Write>(w: &mut W, name: &str, v: &[f32]) -> fmt::Result {
    write!(w, "{name}: ")?;
    list(w, v)?;
    w.write_str(",\n")
}

fn rows<W: Write, const N: usize>(w: &mut W, m: &[[f32; N]]) -> fmt::Result {
    w.write_str("[")?;
    for r in m {
        list(w, r)?;
        w.write_str(",\n")?;
    }
    w.write_str("]")
}

fn matrix<W: Write, const N: usize>(w: &mut W, name: &str, m: &[[f32; N]]) -> fmt::Result {
    write!(w, "{name}: ")?;
    rows(w, m)?;
    w.write_str(",\n")
}

fn meta<W: Write>(w: &mut W, m: &Metadata) -> fmt::Result {
    let kind = match m.kind {
        ModelKind::Untrained => "Untrained",
        ModelKind::Mdn => "Mdn",
        ModelKind::DensityNet => "DensityNet",
        ModelKind::RegNet => "RegNet",
        ModelKind::McDropout => "McDropout",
    };
    writeln!(
        w,
        "meta: ::mdn_core::blob::Metadata {{ kind: ::mdn_core::blob::ModelKind::{kind}, seed: {}, data_hash: {}, \
         note: ::mdn_core::blob::Note {{ len: {}, bytes: {:?} }} }},",
        m.seed, m.data_hash, m.note.len, m.note.bytes
    )
}

/// Writes a fixed-point network as a
/// `::mdn_core::fixed::QNetwork::from_parts(..)` expression (integers print
/// exactly), for a flash `static` like [`write_expr`]: the compiler runs the
/// loader's checks, the overflow bound included.
///
/// ```
/// use mdn_core::codegen;
/// use mdn_core::fixed::{QNetwork, QNetworkParts};
/// let mut p = QNetworkParts::<1, 2, 2, 1, 1>::zeroed();
/// p.b1 = [3, -4];
/// p.safe_threshold_q32 = Some(1 << 32);
/// let net = QNetwork::from_parts(p)?;
/// let mut src = String::new();
/// codegen::write_qexpr(&net, &mut src)?;
/// assert!(src.starts_with("match ::mdn_core::fixed::QNetwork::from_parts("));
/// assert!(src.contains("b1: [3, -4],") && src.contains("safe_threshold_q32: Some(4294967296),"));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// Only those of the writer.
pub fn write_qexpr<W: Write, const IN: usize, const H1: usize, const H2: usize, const K: usize, const D: usize>(
    net: &crate::fixed::QNetwork<IN, H1, H2, K, D>,
    w: &mut W,
) -> fmt::Result {
    let p = net.to_parts();
    w.write_str("match ::mdn_core::fixed::QNetwork::from_parts(::mdn_core::fixed::QNetworkParts {\n")?;
    writeln!(
        w,
        "input_offset: {:?},\ninput_scale: {:?},\ninput_shift: {:?},",
        p.input_offset, p.input_scale, p.input_shift
    )?;
    writeln!(w, "output_offset: {:?},\noutput_scale: {:?},", p.output_offset, p.output_scale)?;
    writeln!(w, "w1_output_major: {:?},\nb1: {:?},\ne1: {:?},", p.w1_output_major, p.b1, p.e1)?;
    writeln!(w, "w2_output_major: {:?},\nb2: {:?},\ne2: {:?},", p.w2_output_major, p.b2, p.e2)?;
    writeln!(
        w,
        "logit_w_output_major: {:?},\nlogit_b: {:?},\nlogit_e: {:?},",
        p.logit_w_output_major, p.logit_b, p.logit_e
    )?;
    writeln!(w, "mean_w_output_major: {:?},\nmean_b: {:?},\nmean_e: {:?},", p.mean_w_output_major, p.mean_b, p.mean_e)?;
    writeln!(w, "var_w_output_major: {:?},\nvar_b: {:?},\nvar_e: {:?},", p.var_w_output_major, p.var_b, p.var_e)?;
    writeln!(w, "sigma_max_q16: {},", p.sigma_max_q16)?;
    match p.safe_threshold_q32 {
        Some(t) => writeln!(w, "safe_threshold_q32: Some({t}),")?,
        None => w.write_str("safe_threshold_q32: None,\n")?,
    }
    meta(w, &p.meta)?;
    w.write_str("}) {\nOk(net) => net,\nErr(_) => panic!(\"the network does not pass mdn-core's checks\"),\n}\n")
}

/// `.with_ln_threshold(Some(t))` for a signal with a calibrated threshold.
fn threshold<W: Write>(w: &mut W, t: Option<f32>) -> fmt::Result {
    match t {
        Some(t) => write!(w, ".with_ln_threshold(Some({t:?}f32))"),
        None => Ok(()),
    }
}

/// Writes a feature density as a
/// `::mdn_core::novelty::FeatureDensity::from_parts(..)` expression with its
/// calibrated threshold, for a flash `static` like [`write_expr`].
///
/// ```
/// use mdn_core::codegen;
/// use mdn_core::novelty::{FeatureDensity, FeatureDensityParts};
/// let d = FeatureDensity::<2, 1, 1>::from_parts(FeatureDensityParts {
///     mean: [0.5, 0.0],
///     basis: [[1.0, 0.0]],
///     centres: [[0.25]],
///     precisions: [[4.0]],
///     offsets: [0.0],
///     residual_precision: 2.0,
/// })?
/// .with_ln_threshold(Some(1.5));
/// let mut src = String::new();
/// codegen::write_density_expr(&d, &mut src)?;
/// assert!(src.contains("mean: [0.5,0.0,],") && src.contains(".with_ln_threshold(Some(1.5f32))"));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// Only those of the writer.
pub fn write_density_expr<W: Write, const H: usize, const R: usize, const C: usize>(
    d: &crate::novelty::FeatureDensity<H, R, C>,
    w: &mut W,
) -> fmt::Result {
    let p = d.to_parts();
    w.write_str("match ::mdn_core::novelty::FeatureDensity::from_parts(::mdn_core::novelty::FeatureDensityParts {\n")?;
    field(w, "mean", &p.mean)?;
    matrix(w, "basis", &p.basis)?;
    matrix(w, "centres", &p.centres)?;
    matrix(w, "precisions", &p.precisions)?;
    field(w, "offsets", &p.offsets)?;
    writeln!(w, "residual_precision: {:?},", p.residual_precision)?;
    w.write_str("}) {\nOk(d) => d")?;
    threshold(w, d.ln_threshold())?;
    w.write_str(",\nErr(_) => panic!(\"the density does not pass mdn-core's checks\"),\n}\n")
}

/// Writes an integer feature density as a
/// `::mdn_core::novelty::QFeatureDensity::from_parts(..)` expression with
/// its calibrated threshold (integers print exactly).
///
/// ```
/// use mdn_core::codegen;
/// use mdn_core::novelty::{QFeatureDensity, QFeatureDensityParts};
/// let d = QFeatureDensity::<2, 1, 1>::from_parts(QFeatureDensityParts {
///     mean: [3, -4],
///     basis: [[1 << 29, 0]],
///     centres: [[5]],
///     precisions: [[256]],
///     offsets: [7],
///     residual_precision: 9,
/// })
/// .with_ln_threshold(Some(1.5));
/// let mut src = String::new();
/// codegen::write_qdensity_expr(&d, &mut src)?;
/// assert!(src.starts_with("::mdn_core::novelty::QFeatureDensity::from_parts("));
/// assert!(src.contains("mean: [3, -4],") && src.contains("residual_precision: 9,"));
/// assert!(src.contains(".with_ln_threshold(Some(1.5f32))"));
/// # Ok::<(), core::fmt::Error>(())
/// ```
///
/// # Errors
/// Only those of the writer.
pub fn write_qdensity_expr<W: Write, const H: usize, const R: usize, const C: usize>(
    d: &crate::novelty::QFeatureDensity<H, R, C>,
    w: &mut W,
) -> fmt::Result {
    let p = d.to_parts();
    w.write_str("::mdn_core::novelty::QFeatureDensity::from_parts(::mdn_core::novelty::QFeatureDensityParts {\n")?;
    writeln!(w, "mean: {:?},\nbasis: {:?},\ncentres: {:?},", p.mean, p.basis, p.centres)?;
    writeln!(w, "precisions: {:?},\noffsets: {:?},", p.precisions, p.offsets)?;
    writeln!(w, "residual_precision: {},\n}})", p.residual_precision)?;
    threshold(w, d.ln_threshold())?;
    w.write_str("\n")
}
