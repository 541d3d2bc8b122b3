//! The statistics every study of the project reports: AUROC, Spearman
//! correlation, nearest-rank percentiles, median and range, and the
//! evidence of the driving study: Wilson intervals on rates, the exact
//! McNemar test on paired outcomes, cluster-bootstrap intervals and the
//! restricted mean time to an event under censoring. The synthetic study
//! (`study`), the driving studies (`driving-study`) and the fixed-point
//! accuracy report use these and no other copies.

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// The 97.5 % quantile of the standard normal (two-sided 95 % intervals).
pub const Z_95: f64 = 1.959_963_984_540_054;

/// The 95 % Wilson score interval `(low, high)` of a rate of `k` events in
/// `n` trials (both in 0..=1); `(0, 1)` when `n` is 0. 0 of 500 is
/// \[0, 0.0076\].
pub fn wilson(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (n, p, z2) = (n as f64, k as f64 / n as f64, Z_95 * Z_95);
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = Z_95 / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    // At k = 0 and k = n the bound is exactly 0 or 1; say so, not 4e-19.
    let lo = if k == 0 { 0.0 } else { (centre - half).max(0.0) };
    let hi = if k >= n as usize { 1.0 } else { (centre + half).min(1.0) };
    (lo, hi)
}

/// The two-sided exact McNemar p-value for paired binary outcomes with `b`
/// pairs where only the first had the event and `c` where only the second
/// did: twice the binomial(b + c, ½) tail of the smaller count, at most 1.
/// 1 when there is no discordant pair.
pub fn mcnemar_exact(b: usize, c: usize) -> f64 {
    let n = b + c;
    if n == 0 {
        return 1.0;
    }
    let k = b.min(c);
    // ln C(n, i) − n ln 2, summed in log space (n may be thousands).
    let mut ln_choose = 0.0f64;
    let mut tail = 0.0f64;
    for i in 0..=k {
        if i > 0 {
            ln_choose += ((n - i + 1) as f64).ln() - (i as f64).ln();
        }
        tail += (ln_choose - n as f64 * std::f64::consts::LN_2).exp();
    }
    (2.0 * tail).min(1.0)
}

/// A 95 % percentile interval of `statistic` over `reps` bootstrap
/// resamples of whole clusters: each resample draws as many clusters as
/// there are, with replacement, and passes `statistic` the concatenated
/// item indices of the drawn clusters. `clusters[i]` is the cluster of item
/// `i`; seeded by `seed`. Statistics that are not finite on a resample are
/// left out; NaN if none is finite.
pub fn cluster_bootstrap<F>(clusters: &[u64], reps: usize, seed: u64, statistic: F) -> (f64, f64)
where
    F: Fn(&[usize]) -> f64,
{
    let mut ids: Vec<u64> = clusters.to_vec();
    ids.sort_unstable();
    ids.dedup();
    let members: Vec<Vec<usize>> =
        ids.iter().map(|id| (0..clusters.len()).filter(|&i| clusters[i] == *id).collect()).collect();
    if members.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mut rng = StdRng::seed_from_u64(seed);
    let values: Vec<f64> = (0..reps)
        .map(|_| {
            let items: Vec<usize> =
                (0..members.len()).flat_map(|_| members[rng.random_range(0..members.len())].iter().copied()).collect();
            statistic(&items)
        })
        .collect();
    percentile_interval(&values)
}

/// `reps` cluster-bootstrap resamples of `clusters` clusters, each as the
/// number of times every cluster was drawn (`clusters` draws with
/// replacement; the counts of one resample sum to `clusters`). Seeded by
/// `seed`: the same arguments give the same resamples, so statistics of
/// different signals or seeds computed on them are paired.
pub fn cluster_resamples(clusters: usize, reps: usize, seed: u64) -> Vec<Vec<u32>> {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..reps)
        .map(|_| {
            let mut counts = vec![0u32; clusters];
            for _ in 0..clusters {
                counts[rng.random_range(0..clusters)] += 1;
            }
            counts
        })
        .collect()
}

/// The 95 % percentile interval `(low, high)` of `values`' finite entries
/// (bootstrap replicates); NaN if there is none.
pub fn percentile_interval(values: &[f64]) -> (f64, f64) {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    match (nearest_rank(&v, 2.5), nearest_rank(&v, 97.5)) {
        (Some(lo), Some(hi)) => (lo, hi),
        _ => (f64::NAN, f64::NAN),
    }
}

/// A scoring ranked once, whose AUROC can then be taken under any
/// reweighting of its clusters in one pass: the cluster bootstrap of an
/// AUROC over hundreds of thousands of ticks without sorting them again.
/// Items are ranked by score; ties count ½, as in [`auroc`].
#[derive(Clone, Debug, PartialEq)]
pub struct RankedScores {
    /// The items' clusters, in ascending score order.
    cluster: Vec<u32>,
    /// The items' labels, in the same order.
    positive: Vec<bool>,
    /// Where each group of equal scores begins in that order, and the end.
    group_starts: Vec<usize>,
}

impl RankedScores {
    /// Ranks `score` with the labels `positive` and each item's cluster
    /// index `cluster` (`0..k`); the three slices have one entry per item
    /// (extra entries of the longer ones are ignored).
    pub fn new(score: &[f64], positive: &[bool], cluster: &[u32]) -> RankedScores {
        let n = score.len().min(positive.len()).min(cluster.len());
        let mut idx: Vec<usize> = (0..n).collect();
        idx.sort_by(|&a, &b| score[a].total_cmp(&score[b]));
        let mut group_starts = Vec::new();
        for (i, &k) in idx.iter().enumerate() {
            if i == 0 || score[k] != score[idx[i - 1]] {
                group_starts.push(i);
            }
        }
        group_starts.push(n);
        RankedScores {
            cluster: idx.iter().map(|&i| cluster[i]).collect(),
            positive: idx.iter().map(|&i| positive[i]).collect(),
            group_starts,
        }
    }

    /// The AUROC with every item weighted by its cluster's entry of
    /// `weight` (a resample's counts, [`cluster_resamples`]); `None`
    /// weights every item 1 (the plain [`auroc`]). NaN if either class has
    /// no weight (undefined: a resample without positives says nothing, and
    /// [`percentile_interval`] drops it). A cluster index beyond `weight`
    /// weighs 0.
    pub fn auroc(&self, weight: Option<&[u32]>) -> f64 {
        let w = |i: usize| weight.map_or(1.0, |w| f64::from(w.get(self.cluster[i] as usize).copied().unwrap_or(0)));
        let (mut area, mut neg_below, mut pos_total) = (0.0, 0.0, 0.0);
        for g in self.group_starts.windows(2) {
            let (mut pos, mut neg) = (0.0, 0.0);
            for i in g[0]..g[1] {
                if self.positive[i] {
                    pos += w(i);
                } else {
                    neg += w(i);
                }
            }
            area += pos * (neg_below + 0.5 * neg);
            neg_below += neg;
            pos_total += pos;
        }
        if pos_total == 0.0 || neg_below == 0.0 {
            f64::NAN
        } else {
            area / (pos_total * neg_below)
        }
    }
}

/// The restricted mean time to an event up to `horizon`: the area under
/// the Kaplan–Meier curve of "no event yet" over `[0, horizon]`. Each item
/// is `(time, event)`: the event happened at `time`, or the item was
/// censored then (`event` false: it left the study without the event, e.g.
/// a crash before the goal, or the time limit). Items at or beyond
/// `horizon` count until `horizon`. NaN without items.
pub fn restricted_mean(items: &[(f64, bool)], horizon: f64) -> f64 {
    if items.is_empty() {
        return f64::NAN;
    }
    let mut sorted: Vec<(f64, bool)> = items.iter().map(|&(t, e)| (t.min(horizon), e && t <= horizon)).collect();
    // Events before censorings at equal times (the usual convention).
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0).then(b.1.cmp(&a.1)));
    let (mut area, mut survival, mut last, mut at_risk) = (0.0, 1.0, 0.0, sorted.len() as f64);
    let mut i = 0;
    while i < sorted.len() {
        let t = sorted[i].0;
        area += survival * (t - last);
        last = t;
        let (mut events, mut leaving) = (0.0, 0.0);
        while i < sorted.len() && sorted[i].0 == t {
            events += f64::from(u8::from(sorted[i].1));
            leaving += 1.0;
            i += 1;
        }
        survival *= 1.0 - events / at_risk;
        at_risk -= leaving;
    }
    area + survival * (horizon - last)
}

/// Ranks 1..=n with ties given their average rank.
fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0 + 1.0;
        for &k in &idx[i..=j] {
            r[k] = avg;
        }
        i = j + 1;
    }
    r
}

/// Area under the ROC curve of `score` for telling `positive` points from the
/// rest (Mann–Whitney, ties count ½); 0.5 if either class is empty.
pub fn auroc(score: &[f64], positive: &[bool]) -> f64 {
    let r = ranks(score);
    let n_pos = positive.iter().filter(|&&p| p).count() as f64;
    let n_neg = positive.len() as f64 - n_pos;
    if n_pos == 0.0 || n_neg == 0.0 {
        return 0.5;
    }
    let sum: f64 = r.iter().zip(positive).filter(|(_, &p)| p).map(|(r, _)| r).sum();
    (sum - n_pos * (n_pos + 1.0) / 2.0) / (n_pos * n_neg)
}

/// The `p`-th percentile (0–100) of ascending `sorted` by nearest rank: the
/// value at rank `⌈p/100 · n⌉` (at least 1); `None` if empty.
pub fn nearest_rank<T: Copy>(sorted: &[T], p: f64) -> Option<T> {
    let n = sorted.len();
    let rank = ((p / 100.0 * n as f64).ceil() as usize).clamp(1, n.max(1));
    sorted.get(rank - 1).copied()
}

/// Median and range `(median, min, max)` of the finite values of `v` (the
/// median of an even count is the mean of the two middle values); NaN if
/// there are none.
pub fn median_range(v: &[f64]) -> (f64, f64, f64) {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    s.sort_by(f64::total_cmp);
    let n = s.len();
    let median = if n % 2 == 1 { s[n / 2] } else { 0.5 * (s[n / 2 - 1] + s[n / 2]) };
    (median, s[0], s[n - 1])
}

/// Spearman rank correlation of `a` and `b`.
pub fn spearman(a: &[f64], b: &[f64]) -> f64 {
    let (ra, rb) = (ranks(a), ranks(b));
    let n = ra.len() as f64;
    let (ma, mb) = (ra.iter().sum::<f64>() / n, rb.iter().sum::<f64>() / n);
    let cov: f64 = ra.iter().zip(&rb).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = ra.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = rb.iter().map(|y| (y - mb).powi(2)).sum();
    if va == 0.0 || vb == 0.0 {
        return 0.0;
    }
    cov / (va * vb).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_intervals_match_the_tables() {
        let (lo, hi) = wilson(0, 500);
        assert_eq!(lo, 0.0);
        assert!((hi - 0.00762).abs() < 1e-4, "{hi}");
        // 10 of 100: [0.0552, 0.1744] (Wilson 1927, as in Newcombe 1998's table).
        let (lo, hi) = wilson(10, 100);
        assert!((lo - 0.0552).abs() < 1e-3 && (hi - 0.1744).abs() < 1e-3, "{lo} {hi}");
        assert_eq!(wilson(0, 0), (0.0, 1.0));
        assert_eq!(wilson(7, 7).1, 1.0);
    }

    #[test]
    fn mcnemar_is_the_binomial_tail() {
        assert_eq!(mcnemar_exact(0, 0), 1.0);
        // 0 against 6 discordant pairs: 2 · 0.5^6.
        assert!((mcnemar_exact(0, 6) - 0.03125).abs() < 1e-12);
        // 1 against 9: 2 · (1 + 10) / 1024.
        assert!((mcnemar_exact(9, 1) - 22.0 / 1024.0).abs() < 1e-12);
        assert_eq!(mcnemar_exact(5, 5), 1.0);
        // Thousands of pairs stay finite.
        let p = mcnemar_exact(1000, 1100);
        assert!(p > 0.0 && p < 0.05, "{p}");
    }

    #[test]
    fn the_cluster_bootstrap_resamples_whole_clusters() {
        // Two clusters of constant values: every resample mean is 0, 0.5 or 1.
        let values = [0.0, 0.0, 1.0, 1.0];
        let mean = |items: &[usize]| items.iter().map(|&i| values[i]).sum::<f64>() / items.len() as f64;
        let (lo, hi) = cluster_bootstrap(&[1, 1, 2, 2], 500, 7, mean);
        assert_eq!((lo, hi), (0.0, 1.0));
        assert_eq!(cluster_bootstrap(&[1, 1, 2, 2], 500, 7, mean), (lo, hi), "seeded");
        // One cluster per item of a constant: no spread.
        assert_eq!(cluster_bootstrap(&[1, 2, 3], 100, 1, |_| 0.25), (0.25, 0.25));
        assert!(cluster_bootstrap(&[], 10, 1, |_| 1.0).0.is_nan());
    }

    #[test]
    fn ranked_scores_give_the_auroc_and_its_weighted_resamples() {
        let score = [0.1, 0.4, 0.35, 0.8, 0.4, 0.9, 0.2];
        let positive = [false, true, false, true, false, true, false];
        let cluster = [0, 0, 1, 1, 2, 2, 2];
        let r = RankedScores::new(&score, &positive, &cluster);
        assert!((r.auroc(None) - auroc(&score, &positive)).abs() < 1e-12, "ties count ½ as in auroc");
        assert_eq!(r.auroc(Some(&[1, 1, 1])), r.auroc(None));
        // Cluster 2 drawn twice, cluster 0 not at all: the AUROC of the data so resampled.
        let items: Vec<usize> = vec![2, 3, 4, 5, 6, 4, 5, 6];
        let s: Vec<f64> = items.iter().map(|&i| score[i]).collect();
        let p: Vec<bool> = items.iter().map(|&i| positive[i]).collect();
        assert!((r.auroc(Some(&[0, 1, 2])) - auroc(&s, &p)).abs() < 1e-12);
        // Only negatives left: undefined.
        assert!(RankedScores::new(&[0.1, 0.2], &[false, false], &[0, 1]).auroc(None).is_nan());
        assert!(r.auroc(Some(&[0, 0, 0])).is_nan(), "nothing drawn");
    }

    #[test]
    fn cluster_resamples_are_seeded_draws_with_replacement() {
        let a = cluster_resamples(7, 50, 3);
        assert_eq!(a, cluster_resamples(7, 50, 3), "seeded");
        assert_ne!(a, cluster_resamples(7, 50, 4));
        assert!(a.iter().all(|c| c.len() == 7 && c.iter().sum::<u32>() == 7));
        assert!(a.iter().any(|c| c.contains(&0)), "some cluster is left out of some resample");
        assert_eq!(percentile_interval(&[f64::NAN, 2.0, 1.0, 3.0]), (1.0, 3.0));
        assert!(percentile_interval(&[]).0.is_nan());
    }

    #[test]
    fn restricted_mean_time_with_censoring() {
        // No censoring: the plain mean of the times capped at the horizon.
        assert!((restricted_mean(&[(10.0, true), (20.0, true)], 100.0) - 15.0).abs() < 1e-12);
        assert!((restricted_mean(&[(10.0, true), (200.0, true)], 100.0) - 55.0).abs() < 1e-12);
        // A crash at 5 s censors: the other two carry the curve on, as if it had been one of them.
        let m = restricted_mean(&[(5.0, false), (10.0, true), (20.0, true)], 100.0);
        assert!((m - 15.0).abs() < 1e-12, "{m}");
        // Censored at the horizon without the event: the whole horizon.
        assert_eq!(restricted_mean(&[(60.0, false)], 60.0), 60.0);
        assert!(restricted_mean(&[], 60.0).is_nan());
    }

    #[test]
    fn auroc_cases() {
        assert_eq!(auroc(&[0.1, 0.2, 0.8, 0.9], &[false, false, true, true]), 1.0);
        assert_eq!(auroc(&[0.9, 0.8, 0.2, 0.1], &[false, false, true, true]), 0.0);
        assert_eq!(auroc(&[1.0, 1.0, 1.0, 1.0], &[false, true, false, true]), 0.5);
        // One of the four positive/negative pairs is misordered.
        assert_eq!(auroc(&[0.1, 0.5, 0.4, 0.9], &[false, false, true, true]), 0.75);
        assert_eq!(auroc(&[0.3], &[true]), 0.5);
    }

    #[test]
    fn nearest_rank_percentiles() {
        let v = [1.0f32, 2.0, 3.0, 4.0];
        assert_eq!(nearest_rank(&v, 50.0), Some(2.0));
        assert_eq!(nearest_rank(&v, 99.0), Some(4.0));
        assert_eq!(nearest_rank(&v, 0.0), Some(1.0));
        assert_eq!(nearest_rank::<f32>(&[], 50.0), None);
    }

    #[test]
    fn median_and_range() {
        assert_eq!(median_range(&[3.0, 1.0, 2.0]), (2.0, 1.0, 3.0));
        assert_eq!(median_range(&[4.0, 1.0, f64::NAN, 2.0, 3.0]), (2.5, 1.0, 4.0));
        assert!(median_range(&[]).0.is_nan());
    }

    #[test]
    fn spearman_cases() {
        assert!((spearman(&[1.0, 2.0, 3.0], &[10.0, 20.0, 90.0]) - 1.0).abs() < 1e-12);
        assert!((spearman(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]) + 1.0).abs() < 1e-12);
        assert_eq!(spearman(&[1.0, 1.0], &[1.0, 2.0]), 0.0);
        assert_eq!(ranks(&[5.0, 1.0, 5.0]), [2.5, 1.0, 2.5]);
    }
}
