//! Packs a paper-network prediction into golden-file words. `no_std`-clean so
//! the Cortex-M firmware includes this same file by path.

/// π (10), μ (20), Σ (20), mean (2), explained (2), unexplained (2) as f32 bits.
pub fn prediction_words(p: &mdn_core::Prediction<10, 2>) -> [u32; 56] {
    let m = &p.mixture;
    let u = &p.uncertainty;
    let mut out = [0u32; 56];
    let values = m
        .weights
        .iter()
        .chain(m.means.as_flattened())
        .chain(m.variances.as_flattened())
        .chain(&u.mean)
        .chain(&u.explained)
        .chain(&u.unexplained);
    for (o, v) in out.iter_mut().zip(values) {
        *o = v.to_bits();
    }
    out
}
