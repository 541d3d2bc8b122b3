//! Calibration of the safe-mode threshold (paper Sec. VI: "the threshold can
//! be chosen from a percentile of the validation distribution").
//!
//! The threshold is on ln(explained variance summed over the outputs), in
//! the blob's raw output units, and is computed through `mdn-core`'s own
//! evaluator, so it is exactly the quantity the firmware compares with it.

use crate::data::Dataset;
use crate::export::{kind_of, to_blob};
use crate::predict::{predict, McOptions};
use crate::train::{validation_split, Trained};
use anyhow::{bail, Result};
use mdn_core::blob::ModelKind;
use nalgebra::DMatrix;

/// The blob of `t`, with its safe-mode threshold set to the `percentile`
/// of ln(explained variance) on the validation rows `t` was trained with
/// (all rows when it had none), and that threshold.
///
/// # Errors
/// A model that is not an MDN with K ≥ 2 (RegNet, density network, MC
/// dropout: their blobs carry no explained variance to threshold), data that does not match the model, or
/// an error of [`explained_percentile`].
pub fn calibrated_blob(t: &Trained, data: &Dataset, note: &str, percentile: f64) -> Result<(Vec<u8>, f32)> {
    if kind_of(t) != ModelKind::Mdn {
        bail!("only a mixture density network with K >= 2 has an explained variance to calibrate a threshold on");
    }
    if data.x.ncols() != t.arch.input {
        bail!("the data has {} input columns, the model {}", data.x.ncols(), t.arch.input);
    }
    let (mut rows, _) = validation_split(data, &t.config);
    if rows.is_empty() {
        rows = (0..data.x.nrows()).collect();
    }
    let plain = to_blob(t, note, None)?;
    let threshold = explained_percentile(&plain, &data.x, &rows, percentile)?;
    Ok((to_blob(t, note, Some(threshold))?, threshold))
}

/// The `percentile` (0–100, nearest rank) of ln(summed explained variance)
/// of the blob's predictions on `rows` of `x`.
///
/// # Errors
/// An invalid blob, no rows, a percentile outside [0, 100], or a
/// non-finite result (a row whose explained variance is 0 or not finite).
pub fn explained_percentile(blob: &[u8], x: &DMatrix<f32>, rows: &[usize], percentile: f64) -> Result<f32> {
    if !(0.0..=100.0).contains(&percentile) {
        bail!("percentile {percentile} is outside 0-100");
    }
    if rows.is_empty() {
        bail!("no validation rows to calibrate on");
    }
    let sub = DMatrix::from_fn(rows.len(), x.ncols(), |r, c| x[(rows[r], c)]);
    let p = predict(blob, &sub, McOptions::default())?;
    let column = p.header().iter().position(|h| h == "ln_explained_sum").unwrap_or(0);
    let mut ln: Vec<f64> = p.rows.iter().map(|r| r[column]).collect();
    ln.sort_by(f64::total_cmp);
    let t = crate::stats::nearest_rank(&ln, percentile).unwrap_or(f64::NAN) as f32;
    if !t.is_finite() {
        bail!("the {percentile}th percentile of ln(explained variance) is {t}");
    }
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::Dataset;
    use crate::export::to_blob;
    use crate::model::{Arch, Head};
    use crate::train::{train, validation_split, TrainConfig};

    #[test]
    fn the_percentile_is_monotone_and_splits_the_validation_rows() {
        let n = 200;
        let data = Dataset {
            input_names: vec!["x".into()],
            output_names: vec!["y".into()],
            x: DMatrix::from_fn(n, 1, |r, _| r as f32 / n as f32 * 4.0 - 2.0),
            y: DMatrix::from_fn(n, 1, |r, _| if r % 2 == 0 { 1.0 } else { -1.0 } * (r as f32 / 50.0)),
            hash: 0,
            groups: Vec::new(),
        };
        let arch = Arch { input: 1, hidden: [8, 8], head: Head::Mixture { k: 3, d: 1, sigma_max: 5.0, epsilon: None } };
        let cfg = TrainConfig { epochs: 3, val_fraction: 0.25, ..TrainConfig::default() };
        let t = train(arch, &data, &cfg);
        let blob = to_blob(&t, "calibration test", None).unwrap();
        let (val, rest) = validation_split(&data, &cfg);
        assert_eq!((val.len(), rest.len()), (50, 150));
        let p50 = explained_percentile(&blob, &data.x, &val, 50.0).unwrap();
        let p90 = explained_percentile(&blob, &data.x, &val, 90.0).unwrap();
        let p100 = explained_percentile(&blob, &data.x, &val, 100.0).unwrap();
        assert!(p50 <= p90 && p90 <= p100, "{p50} {p90} {p100}");
        // 90 % of the rows are at or below the 90th percentile, and it is one of them.
        let pred = predict(&blob, &data.x, McOptions::default()).unwrap();
        let ln: Vec<f32> = val.iter().map(|&r| *pred.rows[r].last().unwrap() as f32).collect();
        assert_eq!(ln.iter().filter(|&&v| v <= p90).count(), 45);
        assert!(ln.contains(&p90));
        assert!(explained_percentile(&blob, &data.x, &val, 101.0).is_err());
        assert!(explained_percentile(&blob, &data.x, &[], 50.0).is_err());
        // The calibrated blob carries the threshold of its own validation rows.
        let (bytes, th) = calibrated_blob(&t, &data, "calibration test", 90.0).unwrap();
        assert_eq!(th, p90);
        assert_eq!(mdn_core::Blob::parse(&bytes).unwrap().header().safe_threshold, Some(p90));
    }
}
