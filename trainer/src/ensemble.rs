//! Ensemble blobs on the host: M network blobs packed into one
//! [`mdn_core::ensemble`] container, and an f32 ensemble quantised member by
//! member into a fixed-point one.

use anyhow::{anyhow, Result};
use mdn_core::ensemble::{self, EnsembleBlob};
use nalgebra::DMatrix;

/// The ensemble blob of `members` (network blobs of one shape and one
/// format, none twice), checked as mdn-core's loader checks it.
///
/// # Errors
/// mdn-core's [`ensemble::EnsembleError`], naming the member.
pub fn pack(members: &[&[u8]]) -> Result<Vec<u8>> {
    let mut out = vec![0; ensemble::encoded_len(members).map_err(|e| anyhow!("{e}"))?];
    ensemble::write(members, &mut out).map_err(|e| anyhow!("{e}"))?;
    Ok(out)
}

/// Whether `bytes` start like an ensemble blob (its magic).
pub fn is_ensemble(bytes: &[u8]) -> bool {
    bytes.starts_with(&ensemble::ENSEMBLE_MAGIC)
}

/// The fixed-point ensemble of an f32 one: every member through
/// [`crate::quantise::quantise`] (with the same calibration rows), packed
/// again. Returns the blob and each member's report.
///
/// # Errors
/// The container's or a member's error, naming the member.
pub fn quantise(
    f32_ensemble: &[u8],
    calibration: Option<&DMatrix<f32>>,
) -> Result<(Vec<u8>, Vec<crate::quantise::QuantReport>)> {
    let blob = EnsembleBlob::parse(f32_ensemble).map_err(|e| anyhow!("{e}"))?;
    let mut fixed = Vec::new();
    let mut reports = Vec::new();
    for (i, m) in blob.members().enumerate() {
        let (q, r) =
            crate::quantise::quantise(m, calibration).map_err(|e| e.context(format!("ensemble member {i}")))?;
        fixed.push(q);
        reports.push(r);
    }
    let refs: Vec<&[u8]> = fixed.iter().map(Vec::as_slice).collect();
    Ok((pack(&refs)?, reports))
}

#[cfg(test)]
mod tests {
    use super::*;
    use mdn_core::fixed::QNetwork;
    use mdn_core::{Network, NetworkParts};

    type Tiny = Network<2, 3, 3, 2, 1>;

    fn member(bias: f32) -> Vec<u8> {
        let mut p = NetworkParts::<2, 3, 3, 2, 1>::zeroed();
        p.mean_b = [[bias], [-bias]];
        p.w1_tiled.as_flattened_mut().iter_mut().enumerate().for_each(|(i, w)| *w = 0.1 * i as f32 - 0.3);
        let net = Tiny::from_parts(p).unwrap();
        let mut b = vec![0; net.blob_len().unwrap()];
        net.write_blob(&mut b).unwrap();
        b
    }

    #[test]
    fn a_quantised_ensemble_is_its_members_quantised() {
        let members = [member(0.5), member(1.5), member(-1.0)];
        let refs: Vec<&[u8]> = members.iter().map(Vec::as_slice).collect();
        let packed = pack(&refs).unwrap();
        assert!(is_ensemble(&packed) && !is_ensemble(&members[0]));
        let (fixed, reports) = quantise(&packed, None).unwrap();
        assert_eq!(reports.len(), 3);
        let blob = EnsembleBlob::parse(&fixed).unwrap();
        assert_eq!(blob.format_version(), mdn_core::blob::FIXED_FORMAT_VERSION);
        for (m, q) in members.iter().zip(blob.members()) {
            assert_eq!(crate::quantise::quantise(m, None).unwrap().0, q);
        }
        let mut nets: [QNetwork<2, 3, 3, 2, 1>; 3] = core::array::from_fn(|_| QNetwork::zeroed());
        blob.load_into(&mut nets).unwrap();
    }

    #[test]
    fn a_duplicate_member_is_named() {
        let a = member(0.5);
        let e = pack(&[&a, &member(1.0), &a]).unwrap_err().to_string();
        assert!(e.contains("members 0 and 2 are the same blob"), "{e}");
    }
}
