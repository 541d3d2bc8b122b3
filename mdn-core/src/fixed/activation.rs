//! Integer primitives of the fixed-point path: rounding shifts, saturation,
//! tanh, sigmoid, exp(−x) and the softmax. No floating point anywhere; every
//! function is branch-free in its data (table lookups and shifts by
//! data-dependent amounts are single instructions), so its instruction count
//! does not depend on the input.
//!
//! | function | input | output | max. error (tested against f64 on every input / a dense sweep) |
//! |---|---|---|---|
//! | [`tanh_q15`] | Q12 `i32` (saturates at ±8) | Q15 `i32`, `[−32767, 32767]` | 5 LSB = 1.5e-4 |
//! | [`exp_neg_q30`] | Q12 `i32` ≥ 0 (negative reads 0) | Q30 `u32`, `(0, 2^30]` | 2e-6 relative (+1 LSB) |
//! | [`sigmoid_q30`] | Q12 `i32` | Q30 `u32`, `[0, 2^30]` | 2e-6 relative (+1 LSB) |
//! | [`softmax_q15`] | Q12 logits | Q15 weights, sum within ±K/2 LSB of 32768 | 2 LSB per weight |

/// Fraction bits of the activations' input format (Q12: 1.0 = 4096).
pub(crate) const Q_IN: u32 = 12;
/// Largest magnitude [`tanh_q15`] distinguishes: 8.0 in Q12, minus 1 LSB.
pub(crate) const TANH_LIMIT_Q12: i32 = 8 * 4096 - 1;

/// `round(x / 2^shift)` (halves round up), for `shift` in `0..=62`; larger
/// shifts are treated as 62.
#[inline(always)]
pub(crate) fn round_shift(x: i64, shift: u32) -> i64 {
    let s = shift.min(62);
    let half = (1i64 << s) >> 1;
    x.saturating_add(half) >> s
}

/// `x` saturated to the `i32` range.
#[inline(always)]
pub(crate) fn saturate_i32(x: i64) -> i32 {
    x.clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32
}

/// `x` saturated to the `i16` range.
#[inline(always)]
pub(crate) fn saturate_i16(x: i64) -> i16 {
    x.clamp(i64::from(i16::MIN), i64::from(i16::MAX)) as i16
}

/// Converts `x` from Q`from` to Q`to` (rounding when bits are dropped,
/// saturating to `i32`). Shift amounts are capped at 62.
#[inline(always)]
pub(crate) fn requantise(x: i64, from: u32, to: u32) -> i32 {
    if from >= to {
        saturate_i32(round_shift(x, from.saturating_sub(to)))
    } else {
        saturate_i32(x.saturating_mul(1i64 << to.saturating_sub(from).min(62)))
    }
}

/// [`round_shift`] of an `i32`, the same result for every `x` and `shift`,
/// in 32-bit arithmetic (`round_shift` works in `i64`, whose adds and
/// variable shifts take several instructions each on Cortex-M).
///
/// `round(x / 2^s)` is `(x >> s)` plus the carry of the dropped low bits
/// and half, `(x mod 2^s + 2^(s−1)) >> s`, which is 0 or 1 and, for
/// `s ≤ 31`, below `2^32`; for `s ≥ 32` the result is 0
/// (`|x| ≤ 2^31 ≤ 2^(s−1)`). Neither step can overflow.
#[inline(always)]
pub(crate) fn round_shift_i32(x: i32, shift: u32) -> i32 {
    if shift >= 32 {
        return 0;
    }
    let low = (x as u32) & (1u32 << shift).wrapping_sub(1);
    let half = (1u32 << shift) >> 1;
    let carry = (low.wrapping_add(half) >> shift) as i32;
    (x >> shift).wrapping_add(carry)
}

/// [`requantise`] of an `i32`, the same result for every input; drops
/// bits with [`round_shift_i32`].
#[inline(always)]
pub(crate) fn requantise_i32(x: i32, from: u32, to: u32) -> i32 {
    if from < to {
        return requantise(i64::from(x), from, to);
    }
    round_shift_i32(x, from.wrapping_sub(to))
}

/// `tanh` of a Q12 value as Q15 (so `±1` reads `±32767`): a 257-entry table
/// over `[0, 8]` (step 1/32) with linear interpolation, odd symmetry.
///
/// Error ≤ 5 LSB (1.5e-4) over the whole `i32` range: interpolation ≤ 3.1
/// LSB, table and interpolation rounding 1 LSB, saturation beyond ±8 1 LSB.
#[inline(always)]
pub(crate) fn tanh_q15(x_q12: i32) -> i32 {
    let sign = x_q12 >> 31; // 0 or −1
                            // |x| clamped to the limit: the same as clamping x, then taking |x|.
    let ax = x_q12.unsigned_abs().min(TANH_LIMIT_Q12 as u32);
    // ax >> 7 ≤ 255 already; the mask lets the compiler drop both bounds checks.
    let index = (ax >> 7) as usize & 0xFF;
    let frac = (ax & 127) as i32;
    let y0 = i32::from(TANH_Q15.get(index).copied().unwrap_or(32767));
    let y1 = i32::from(TANH_Q15.get(index.wrapping_add(1)).copied().unwrap_or(32767));
    // |y1 − y0| ≤ 1024 and frac < 128: no overflow.
    let y = y0.wrapping_add((y1.wrapping_sub(y0).wrapping_mul(frac).wrapping_add(64)) >> 7);
    (y ^ sign).wrapping_sub(sign)
}

/// `exp(−x)` of a Q12 value `x ≥ 0` as Q30 (`1.0 = 2^30`); negative inputs
/// read as 0 (result `2^30`), inputs above 22 give 0 or a few LSB.
///
/// Computed as `2^−u`, `u = x·log2 e` in Q20: the integer part of `u` is a
/// shift, the fraction a 257-entry table of `2^−f` with linear interpolation.
#[inline(always)]
pub(crate) fn exp_neg_q30(x_q12: i32) -> u32 {
    // log2(e) in Q30.
    const LOG2E_Q30: i64 = 1_549_082_005;
    let x = i64::from(x_q12.clamp(0, 64 * 4096));
    // Q12 · Q30 = Q42 → Q20.
    let u = round_shift(x.wrapping_mul(LOG2E_Q30), 22);
    let whole = (u >> 20) as u32; // ≤ 93
    let frac = (u & 0xF_FFFF) as usize;
    let index = frac >> 12;
    let r = (frac & 0xFFF) as u64;
    let y0 = u64::from(EXP2_NEG_Q30.get(index).copied().unwrap_or(0));
    let y1 = u64::from(EXP2_NEG_Q30.get(index.wrapping_add(1)).copied().unwrap_or(0));
    // y0 ≥ y1; (y0 − y1)·r < 2^22·2^12.
    let y = y0.wrapping_sub((y0.wrapping_sub(y1).wrapping_mul(r).wrapping_add(2048)) >> 12);
    (y >> whole.min(63)) as u32
}

/// `sigmoid` of a Q12 value as Q30 (`1.0 = 2^30`): `e/(1+e)` with
/// `e = exp(−|x|)`, mirrored for `x > 0`, so small values keep their
/// relative precision (the variance head needs that).
#[inline(always)]
pub(crate) fn sigmoid_q30(x_q12: i32) -> u32 {
    let ax = x_q12.unsigned_abs().min(64 * 4096) as i32;
    let e = exp_neg_q30(ax); // ≤ 2^30
                             // e / (1 + e) in Q30, rounded; the divisor is in [2^30, 2^31].
    let d = e.wrapping_add(1 << 30);
    let n = (u64::from(e) << 30).wrapping_add(u64::from(d >> 1));
    let low = div_by_q30_divisor(n, d).min(1 << 30);
    if x_q12 > 0 {
        (1u32 << 30).wrapping_sub(low)
    } else {
        low
    }
}

/// `floor(n / d)` for `d ∈ [2^30, 2^31]` and `n < d · 2^32` (so the quotient
/// fits 32 bits): what [`sigmoid_q30`] divides. Two 32-by-16-bit `UDIV` steps
/// on a normalised divisor (Hacker's Delight's `divlu`, 2nd ed., fig. 9-3)
/// with both correction rounds always executed, so its instruction count
/// does not depend on `n` and `d` (a `u64` division, `__aeabi_uldivmod` on
/// Cortex-M, loops as long as its operands make it). Exact; outside its
/// preconditions it falls back to the `u64` division.
#[inline(always)]
pub(crate) fn div_by_q30_divisor(n: u64, d: u32) -> u32 {
    const B: u32 = 1 << 16;
    if !(1 << 30..=1 << 31).contains(&d) || (n >> 32) >= u64::from(d) {
        return n.checked_div(u64::from(d)).map_or(u32::MAX, |q| q.min(u64::from(u32::MAX)) as u32);
    }
    // Normalise: the divisor's top bit set (s = 1, except d = 2^31).
    let s = d.leading_zeros(); // 0 or 1
    let v = d << s;
    let n = n << s; // < v · 2^32 ≤ 2^64: no bit is lost
    let (n1, n0) = ((n >> 32) as u32, n as u32); // n1 < v
    let (vh, vl) = (v >> 16, v & 0xFFFF);
    let (un1, un0) = (n0 >> 16, n0 & 0xFFFF);
    // One 16-bit quotient digit of (hi·2^16 + lo) / v, hi < v: estimate from
    // the divisor's top half, then at most two corrections, both always run.
    let digit = |hi: u32, lo: u32| -> u32 {
        let mut q = hi.checked_div(vh).unwrap_or(0);
        let mut rhat = hi.wrapping_sub(q.wrapping_mul(vh));
        let mut go = true;
        for _ in 0..2 {
            let fix =
                go && (q >= B || u64::from(q).wrapping_mul(u64::from(vl)) > (u64::from(rhat) << 16 | u64::from(lo)));
            let f = u32::from(fix);
            q = q.wrapping_sub(f);
            rhat = rhat.wrapping_add(vh & 0u32.wrapping_sub(f));
            go = fix && rhat < B;
        }
        q
    };
    let q1 = digit(n1, un1);
    let un21 = (n1 << 16 | un1).wrapping_sub(q1.wrapping_mul(v));
    let q0 = digit(un21, un0);
    (q1 << 16) | q0
}

/// Softmax of Q12 logits into Q15 weights (`1.0 = 32768`), the maximum
/// subtracted first (paper eq. 2): `π_k = round(e_k · 2^15 / Σ e)` with
/// `e_k = exp(−(max − l_k))` in Q30, rounded to Q15 before the division
/// (an integer division: one `UDIV` on Cortex-M3/M4). Weights below
/// 2^−15 read 0; the largest weight is always ≥ 32768 / K.
pub(crate) fn softmax_q15(logits_q12: &[i32], weights_q15: &mut [u32]) {
    let max = logits_q12.iter().copied().fold(i32::MIN, i32::max);
    let mut sum = 0u32;
    for (w, &l) in weights_q15.iter_mut().zip(logits_q12) {
        // max − l ≥ 0; saturating keeps a 2^32-wide spread finite.
        let d = max.saturating_sub(l);
        // Q30 → Q15, rounded: ≤ 32768.
        let e = exp_neg_q30(d).wrapping_add(1 << 14) >> 15;
        *w = e;
        sum = sum.wrapping_add(e); // ≤ K·32768
    }
    let sum = sum.max(1);
    for w in weights_q15.iter_mut() {
        // e ≤ 2^15, so e·2^15 ≤ 2^30: no overflow.
        *w = ((*w << 15).wrapping_add(sum >> 1)).checked_div(sum).unwrap_or(0);
    }
}

/// `round(tanh(i/32) · 32768)` for i = 0..=256, capped at 32767 (checked by a test).
const TANH_Q15: [u16; 257] = [
    0, 1024, 2045, 3063, 4075, 5079, 6073, 7056, 8025, 8980, 9919, 10840, 11743, 12625, 13486, 14326, 15143, 15936,
    16706, 17452, 18173, 18870, 19542, 20189, 20813, 21411, 21986, 22538, 23066, 23571, 24054, 24516, 24956, 25376,
    25776, 26157, 26519, 26864, 27191, 27502, 27797, 28076, 28341, 28592, 28830, 29055, 29268, 29470, 29660, 29840,
    30010, 30170, 30322, 30465, 30600, 30727, 30847, 30960, 31067, 31167, 31262, 31351, 31435, 31515, 31589, 31659,
    31726, 31788, 31846, 31901, 31953, 32002, 32048, 32091, 32132, 32170, 32206, 32240, 32271, 32301, 32329, 32356,
    32381, 32404, 32426, 32447, 32466, 32484, 32501, 32517, 32532, 32547, 32560, 32573, 32584, 32596, 32606, 32616,
    32625, 32634, 32642, 32649, 32657, 32663, 32670, 32676, 32681, 32686, 32691, 32696, 32700, 32704, 32708, 32712,
    32715, 32718, 32721, 32724, 32727, 32729, 32732, 32734, 32736, 32738, 32740, 32741, 32743, 32745, 32746, 32747,
    32749, 32750, 32751, 32752, 32753, 32754, 32755, 32755, 32756, 32757, 32758, 32758, 32759, 32759, 32760, 32760,
    32761, 32761, 32762, 32762, 32762, 32763, 32763, 32763, 32764, 32764, 32764, 32764, 32765, 32765, 32765, 32765,
    32765, 32766, 32766, 32766, 32766, 32766, 32766, 32766, 32766, 32767, 32767, 32767, 32767, 32767, 32767, 32767,
    32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767,
    32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767,
    32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767,
    32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767,
    32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767,
];

/// `round(2^(−i/256) · 2^30)` for i = 0..=256 (checked by a test).
const EXP2_NEG_Q30: [u32; 257] = [
    1073741824, 1070838486, 1067942999, 1065055341, 1062175491, 1059303428, 1056439131, 1053582579, 1050733751,
    1047892626, 1045059183, 1042233401, 1039415261, 1036604740, 1033801819, 1031006477, 1028218693, 1025438448,
    1022665720, 1019900489, 1017142735, 1014392438, 1011649578, 1008914134, 1006186087, 1003465416, 1000752102,
    998046124, 995347464, 992656100, 989972014, 987295185, 984625594, 981963222, 979308048, 976660054, 974019220,
    971385527, 968758955, 966139485, 963527098, 960921775, 958323496, 955732243, 953147997, 950570738, 948000448,
    945437108, 942880699, 940331203, 937788600, 935252872, 932724001, 930201967, 927686753, 925178340, 922676710,
    920181844, 917693724, 915212331, 912737649, 910269657, 907808339, 905353676, 902905651, 900464244, 898029440,
    895601218, 893179563, 890764456, 888355878, 885953814, 883558244, 881169153, 878786521, 876410331, 874040567,
    871677210, 869320244, 866969651, 864625413, 862287515, 859955938, 857630665, 855311680, 852998965, 850692504,
    848392279, 846098274, 843810471, 841528855, 839253408, 836984114, 834720956, 832463917, 830212982, 827968132,
    825729353, 823496627, 821269938, 819049271, 816834607, 814625932, 812423229, 810226483, 808035676, 805850792,
    803671817, 801498734, 799331526, 797170178, 795014675, 792865000, 790721137, 788583072, 786450787, 784324269,
    782203500, 780088465, 777979150, 775875538, 773777614, 771685363, 769598769, 767517817, 765442492, 763372778,
    761308661, 759250125, 757197155, 755149737, 753107854, 751071493, 749040637, 747015274, 744995386, 742980960,
    740971982, 738968435, 736970306, 734977579, 732990241, 731008277, 729031671, 727060411, 725094480, 723133865,
    721178552, 719228525, 717283772, 715344277, 713410026, 711481005, 709557200, 707638598, 705725183, 703816941,
    701913860, 700015924, 698123120, 696235434, 694352853, 692475362, 690602947, 688735596, 686873293, 685016026,
    683163781, 681316545, 679474303, 677637043, 675804750, 673977412, 672155015, 670337545, 668524990, 666717336,
    664914570, 663116678, 661323648, 659535466, 657752119, 655973594, 654199878, 652430958, 650666822, 648907455,
    647152846, 645402981, 643657847, 641917433, 640181724, 638450708, 636724373, 635002706, 633285695, 631573326,
    629865587, 628162466, 626463950, 624770026, 623080683, 621395908, 619715688, 618040012, 616368866, 614702239,
    613040119, 611382493, 609729349, 608080675, 606436459, 604796689, 603161352, 601530438, 599903933, 598281827,
    596664106, 595050760, 593441776, 591837143, 590236848, 588640881, 587049229, 585461881, 583878825, 582300049,
    580725543, 579155293, 577589290, 576027521, 574469975, 572916640, 571367506, 569822560, 568281792, 566745190,
    565212742, 563684439, 562160268, 560640218, 559124278, 557612438, 556104685, 554601009, 553101399, 551605844,
    550114332, 548626854, 547143398, 545663953, 544188508, 542717053, 541249576, 539786068, 538326517, 536870912,
];

#[cfg(test)]
mod tests {
    use super::*;

    const Q12: f64 = 4096.0;
    const Q15: f64 = 32768.0;
    const Q30: f64 = 1073741824.0;

    #[test]
    fn tables_are_what_their_docs_say() {
        for (i, &t) in TANH_Q15.iter().enumerate() {
            assert_eq!(t as f64, ((i as f64 / 32.0).tanh() * Q15).round().min(32767.0), "tanh entry {i}");
        }
        for (i, &e) in EXP2_NEG_Q30.iter().enumerate() {
            assert_eq!(e as f64, (2f64.powf(-(i as f64) / 256.0) * Q30).round(), "exp2 entry {i}");
        }
    }

    #[test]
    fn tanh_within_5_lsb_on_every_q12_input_and_saturates() {
        let mut worst = 0.0f64;
        for x in -40_000..=40_000 {
            let got = tanh_q15(x) as f64;
            let want = (x as f64 / Q12).tanh() * Q15;
            worst = worst.max((got - want).abs());
        }
        assert!(worst <= 5.0, "max error {worst} LSB");
        for x in [i32::MIN, i32::MIN + 1, -1 << 20, 1 << 20, i32::MAX] {
            assert_eq!(tanh_q15(x), 32767 * x.signum());
        }
        assert_eq!(tanh_q15(0), 0);
        assert_eq!(tanh_q15(-1), -tanh_q15(1), "odd");
    }

    #[test]
    fn exp_neg_relative_error_and_edges() {
        for x in (0..=22 * 4096).step_by(7) {
            let got = exp_neg_q30(x) as f64;
            let want = (-(x as f64) / Q12).exp() * Q30;
            assert!((got - want).abs() <= want * 2e-6 + 1.0, "x = {x}: {got} vs {want}");
        }
        assert_eq!(exp_neg_q30(0), 1 << 30);
        assert_eq!(exp_neg_q30(-5), 1 << 30, "negative reads 0");
        assert_eq!(exp_neg_q30(i32::MIN), 1 << 30);
        assert_eq!(exp_neg_q30(i32::MAX), 0);
        assert_eq!(exp_neg_q30(64 * 4096), 0);
    }

    #[test]
    fn sigmoid_relative_error_and_edges() {
        for x in (-30 * 4096..=30 * 4096).step_by(13) {
            let got = sigmoid_q30(x) as f64;
            let want = 1.0 / (1.0 + (-(x as f64) / Q12).exp()) * Q30;
            let tol = want.min(Q30 - want) * 2e-6 + 2.0;
            assert!((got - want).abs() <= tol, "x = {x}: {got} vs {want}");
        }
        assert_eq!(sigmoid_q30(i32::MIN), 0);
        assert_eq!(sigmoid_q30(i32::MAX), 1 << 30);
        assert_eq!(sigmoid_q30(0), 1 << 29);
        assert_eq!(sigmoid_q30(4096) + sigmoid_q30(-4096), 1 << 30, "symmetric");
    }

    #[test]
    fn softmax_matches_f64_and_survives_extremes() {
        let cases: [&[i32]; 5] = [
            &[0, 0],
            &[4096, -4096, 0, 8192],
            &[i32::MAX, i32::MIN, 0],
            &[-100_000, -100_000, -100_000, -100_000, -100_000, -100_000, -100_000, -100_000, -100_000, -100_000],
            &[1, 2, 3, 40_000, 5, 6, 7, 8, 9, 10],
        ];
        for logits in cases {
            let mut w = [0u32; 10];
            let w = &mut w[..logits.len()];
            softmax_q15(logits, w);
            let max = logits.iter().map(|&l| l as f64 / Q12).fold(f64::MIN, f64::max);
            let z: f64 = logits.iter().map(|&l| (l as f64 / Q12 - max).exp()).sum();
            for (&l, &p) in logits.iter().zip(w.iter()) {
                let want = (l as f64 / Q12 - max).exp() / z * Q15;
                assert!((p as f64 - want).abs() <= 2.0, "{logits:?}: {p} vs {want}");
            }
            let sum: u32 = w.iter().sum();
            assert!(sum.abs_diff(32768) <= logits.len() as u32 / 2 + 1, "{logits:?}: sum {sum}");
        }
    }

    #[test]
    fn the_sigmoid_division_is_the_u64_division() {
        let mut rng = crate::test_rng::SplitMix64(0x2545_F491_4F6C_DD1D);
        let mut cases = vec![(0u64, 1u32 << 30), (u64::MAX, 1 << 31), ((1u64 << 62) - 1, 1 << 30)];
        for d in [1u32 << 30, (1 << 30) + 1, (1 << 31) - 1, 1 << 31, 3 << 29] {
            for n in [0, 1, u64::from(d) - 1, u64::from(d), (u64::from(d) << 32) - 1, u64::from(d) << 31] {
                cases.push((n, d));
            }
        }
        for _ in 0..200_000 {
            let s = rng.next_u64();
            let d = (1u32 << 30) + ((s >> 33) as u32 % ((1 << 30) + 1));
            let n = s % (u64::from(d) << 32);
            cases.push((n, d));
            // The sigmoid's own operands: e in 0..=2^30.
            let e = (s >> 34) as u32;
            cases.push(((u64::from(e) << 30) + u64::from((e + (1 << 30)) >> 1), e + (1 << 30)));
        }
        for (n, d) in cases {
            let want = (n / u64::from(d)).min(u64::from(u32::MAX)) as u32;
            assert_eq!(div_by_q30_divisor(n, d), want, "{n} / {d}");
        }
        assert_eq!(div_by_q30_divisor(7, 0), u32::MAX, "outside the preconditions: u64 division (here by 0)");
        // Below and above the divisor's range, and a quotient past 32 bits: the same.
        assert_eq!(div_by_q30_divisor(1_000_003, 3), 333_334);
        assert_eq!(div_by_q30_divisor(10 * ((1 << 31) + 1) + 5, (1 << 31) + 1), 10);
        assert_eq!(div_by_q30_divisor(u64::MAX, 1 << 30), u32::MAX, "saturated");
    }

    #[test]
    fn requantise_i32_is_requantise_for_every_shift() {
        let mut rng = crate::test_rng::SplitMix64(0x9E37_79B9_7F4A_7C15);
        let mut values = vec![0, 1, -1, 2, -2, i32::MAX, i32::MIN, i32::MAX - 1, i32::MIN + 1, 1 << 30, -(1 << 30)];
        for _ in 0..2000 {
            let s = rng.next_u64();
            values.push(s as i32);
            values.push((s as i32) >> (s >> 59));
        }
        for from in (0..80u32).chain([u32::MAX - 1, u32::MAX]) {
            for to in [0u32, 12, 15, 16, 30] {
                for &x in &values {
                    assert_eq!(requantise_i32(x, from, to), requantise(i64::from(x), from, to), "{x} Q{from} → Q{to}");
                }
            }
        }
        // Every tie: x = (2k + 1)·2^(s−1) rounds up (|x| ≤ 5·2^27 fits i32).
        for sh in 1..29u32 {
            for k in [-3i64, -2, -1, 0, 1, 2] {
                let x = ((2 * k + 1) << (sh - 1)) as i32;
                assert_eq!(requantise_i32(x, sh, 0), requantise(i64::from(x), sh, 0));
                assert_eq!(requantise_i32(x, sh, 0), (k + 1) as i32);
            }
        }
    }

    #[test]
    fn shifts_round_and_saturate() {
        assert_eq!(round_shift(5, 1), 3);
        assert_eq!(round_shift(-5, 1), -2, "halves round up");
        assert_eq!(round_shift(i64::MAX, 1), i64::MAX >> 1, "saturates instead of wrapping");
        assert_eq!(round_shift(7, 0), 7);
        assert_eq!(round_shift(-1, 100), 0, "shift capped at 62");
        assert_eq!(requantise(3 << 20, 20, 12), 3 << 12);
        assert_eq!(requantise(3, 12, 20), 3 << 8);
        assert_eq!(requantise(i64::MAX, 0, 10), i32::MAX);
        assert_eq!(requantise(i64::MIN, 0, 0), i32::MIN);
        assert_eq!(saturate_i16(40_000), i16::MAX);
        assert_eq!(saturate_i16(-40_000), i16::MIN);
    }
}
