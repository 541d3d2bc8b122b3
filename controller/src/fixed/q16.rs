//! Q16.16 arithmetic for the integer controller: `i32` values scaled by
//! 2^16 (metres, m/s, m/s², degrees and dimensionless ratios alike), so
//! 1 LSB is 1.5e-5 of the unit and the range is ±32 768. Every operation
//! rounds to nearest and saturates to the `i32` range; none branches on its
//! data except where said, so an operation's instruction count does not
//! depend on its input.
//!
//! | function | error against f64 (tested) |
//! |---|---|
//! | [`mul`] | ½ LSB (rounding), exact otherwise |
//! | [`sqrt`] | < 1 LSB (the floor of the exact root) |
//! | [`sin_deg`], [`cos_deg`] | ≤ 2 LSB = 3.1e-5 (a 0.5° table, linear interpolation) |
//! | [`atan2_deg`] | ≤ 1e-4° (24 CORDIC iterations in 32 bits) |

/// One in Q16.16.
pub const ONE: i32 = 1 << 16;

/// `x` in Q16.16, rounded to nearest (halves away from zero) and saturated.
/// A `const fn` for the controller's constants, evaluated by the compiler:
/// the tick itself never converts a float.
pub const fn q16(x: f32) -> i32 {
    let scaled = x * 65536.0;
    let rounded = if scaled >= 0.0 { scaled + 0.5 } else { scaled - 0.5 };
    // `as` saturates (and maps NaN to 0).
    rounded as i32
}

/// `v` saturated to the `i32` range.
#[inline(always)]
fn saturate(v: i64) -> i32 {
    v.clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32
}

/// `a · b`, rounded (halves up) and saturated.
#[inline(always)]
pub fn mul(a: i32, b: i32) -> i32 {
    let p = i64::from(a).wrapping_mul(i64::from(b)); // |p| ≤ 2^62
    saturate(p.wrapping_add(1 << 15) >> 16)
}

/// `floor(√v)` for any `u64`: 32 steps of the bitwise method, the same
/// count for every input.
#[inline]
pub fn isqrt(v: u64) -> u32 {
    let mut rem = v;
    let mut root = 0u64;
    let mut bit = 1u64 << 62;
    for _ in 0..32 {
        let trial = root.wrapping_add(bit);
        // Select without a branch: `take` is all ones when trial ≤ rem.
        let take = 0u64.wrapping_sub(u64::from(rem >= trial));
        rem = rem.wrapping_sub(trial & take);
        root = (root >> 1).wrapping_add(bit & take);
        bit >>= 2;
    }
    root as u32
}

/// `√a` in Q16.16 for `a ≥ 0` (negative reads 0): `floor(√(a · 2^16))`,
/// less than 1 LSB below the exact root.
#[inline]
pub fn sqrt(a: i32) -> i32 {
    let a = u64::from(a.max(0).unsigned_abs());
    isqrt(a << 16) as i32
}

/// Q16.16 degrees of a whole turn and of half a turn.
const TURN: i32 = 360 << 16;
const HALF_TURN: i32 = 180 << 16;

/// `a` wrapped to `(−180°, 180°]` (Q16.16 degrees), for any `a`. The
/// remainder by a constant compiles to multiplications (no division
/// routine), so every angle costs the same.
#[inline(always)]
pub fn wrap_deg(a: i32) -> i32 {
    let r = a.rem_euclid(TURN); // [0°, 360°)
    if r > HALF_TURN {
        r.wrapping_sub(TURN)
    } else {
        r
    }
}

/// `round(sin(i · 0.5°) · 2^16)` for i = 0..=180 (checked by a test).
const SIN_TABLE_Q16: [i32; 181] = [
    0, 572, 1144, 1716, 2287, 2859, 3430, 4001, 4572, 5142, 5712, 6281, 6850, 7419, 7987, 8554, 9121, 9687, 10252,
    10817, 11380, 11943, 12505, 13066, 13626, 14185, 14742, 15299, 15855, 16409, 16962, 17514, 18064, 18613, 19161,
    19707, 20252, 20795, 21336, 21876, 22415, 22951, 23486, 24019, 24550, 25080, 25607, 26132, 26656, 27177, 27697,
    28214, 28729, 29242, 29753, 30261, 30767, 31271, 31772, 32271, 32768, 33262, 33754, 34242, 34729, 35212, 35693,
    36172, 36647, 37120, 37590, 38057, 38521, 38982, 39441, 39896, 40348, 40797, 41243, 41686, 42126, 42562, 42995,
    43425, 43852, 44275, 44695, 45112, 45525, 45935, 46341, 46744, 47143, 47538, 47930, 48318, 48703, 49084, 49461,
    49834, 50203, 50569, 50931, 51289, 51643, 51993, 52339, 52682, 53020, 53354, 53684, 54010, 54332, 54650, 54963,
    55273, 55578, 55879, 56175, 56468, 56756, 57040, 57319, 57594, 57865, 58131, 58393, 58650, 58903, 59152, 59396,
    59635, 59870, 60100, 60326, 60547, 60764, 60976, 61183, 61386, 61584, 61777, 61966, 62149, 62328, 62503, 62672,
    62837, 62997, 63152, 63303, 63449, 63589, 63725, 63856, 63983, 64104, 64220, 64332, 64439, 64540, 64637, 64729,
    64816, 64898, 64975, 65048, 65115, 65177, 65234, 65287, 65334, 65376, 65414, 65446, 65474, 65496, 65514, 65526,
    65534, 65536,
];

/// `sin(a)` of Q16.16 degrees, as Q16.16: a quarter-wave table at 0.5°
/// with linear interpolation; any angle (wrapped first).
#[inline]
pub fn sin_deg(a: i32) -> i32 {
    let w = wrap_deg(a); // (−180°, 180°]
    let mut x = w.unsigned_abs(); // [0°, 180°]
    if x > (90 << 16) {
        x = (180u32 << 16).wrapping_sub(x); // sin(180° − x) = sin(x)
    }
    // x ∈ [0°, 90°]; the table step is 0.5° = 2^15 in Q16.
    let index = ((x >> 15) as usize).min(179);
    let frac = i64::from(x.wrapping_sub((index as u32) << 15)); // ≤ 2^15
    let y0 = i64::from(SIN_TABLE_Q16.get(index).copied().unwrap_or(ONE));
    let y1 = i64::from(SIN_TABLE_Q16.get(index.wrapping_add(1)).copied().unwrap_or(ONE));
    let y = y0.wrapping_add((y1.wrapping_sub(y0).wrapping_mul(frac).wrapping_add(1 << 14)) >> 15) as i32;
    if w < 0 {
        y.wrapping_neg()
    } else {
        y
    }
}

/// `cos(a)` of Q16.16 degrees, as Q16.16: `sin(a + 90°)`.
#[inline]
pub fn cos_deg(a: i32) -> i32 {
    sin_deg(wrap_deg(a).wrapping_add(90 << 16))
}

/// `round(atan(2^−i) in degrees · 2^22)` for i = 0..=23 (checked by a test).
const ATAN_TABLE_Q22_DEG: [i32; 24] = [
    188743680, 111421900, 58872272, 29884485, 15000234, 7507429, 3754631, 1877430, 938729, 469366, 234683, 117342,
    58671, 29335, 14668, 7334, 3667, 1833, 917, 458, 229, 115, 57, 29,
];

/// `atan2(y, x)` in Q16.16 degrees, `(−180°, 180°]`, of two equally scaled
/// values (any `i32`); `atan2(0, 0) = 0`, as libm's. CORDIC in vectoring
/// mode in 32-bit arithmetic: both values scaled (by a shift) so that the
/// larger has its top bit at 2^29, a quarter turn into the right half-plane,
/// then 24 iterations, each a branch-free add or subtract.
#[inline]
pub fn atan2_deg(y: i32, x: i32) -> i32 {
    if x == 0 && y == 0 {
        return 0;
    }
    // The scale: the larger magnitude to [2^29, 2^30), so that the CORDIC
    // gain (1.65) and the quarter turn keep every value below 2^31.
    let big = x.unsigned_abs().max(y.unsigned_abs());
    let lz = big.leading_zeros(); // 0..=31
    let (up, down) = (lz.saturating_sub(2), 2u32.saturating_sub(lz));
    let (mut x, mut y) = ((x >> down) << up, (y >> down) << up);
    let mut z: i32 = 0; // Q22 degrees
    if x < 0 {
        // (x, y) → (y, −x) is −90° (so z starts at +90°); (−y, x) is +90°.
        let (nx, ny, turn) = if y >= 0 { (y, x.wrapping_neg(), 90 << 22) } else { (y.wrapping_neg(), x, -(90 << 22)) };
        x = nx;
        y = ny;
        z = turn;
    }
    for (i, &a) in ATAN_TABLE_Q22_DEG.iter().enumerate() {
        // m = −1 when y < 0: rotate the other way.
        let m = y >> 31;
        let neg = |v: i32| (v ^ m).wrapping_sub(m);
        let dx = neg(y >> i);
        let dy = neg(x >> i);
        x = x.wrapping_add(dx);
        y = y.wrapping_sub(dy);
        z = z.wrapping_add(neg(a));
    }
    // Q22 → Q16 degrees, rounded; then into (−180°, 180°].
    wrap_deg(z.wrapping_add(1 << 5) >> 6)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f(v: i32) -> f64 {
        f64::from(v) / 65536.0
    }

    #[test]
    fn tables_are_what_their_docs_say() {
        for (i, &s) in SIN_TABLE_Q16.iter().enumerate() {
            assert_eq!(f64::from(s), ((i as f64 * 0.5).to_radians().sin() * 65536.0).round(), "sin entry {i}");
        }
        for (i, &a) in ATAN_TABLE_Q22_DEG.iter().enumerate() {
            assert_eq!(a as f64, (2f64.powi(-(i as i32)).atan().to_degrees() * 4194304.0).round(), "atan entry {i}");
        }
    }

    #[test]
    fn q16_rounds_and_saturates() {
        assert_eq!(q16(1.0), ONE);
        assert_eq!(q16(-0.5), -(1 << 15));
        assert_eq!(q16(0.1), 6554);
        assert_eq!(q16(1e9), i32::MAX);
        assert_eq!(q16(-1e9), i32::MIN);
    }

    #[test]
    fn mul_is_within_half_an_lsb() {
        let vals = [0, 1, -1, 6554, -6554, ONE, -ONE, 3 * ONE + 77, -25 * ONE, 60 * ONE, 1 << 30, -(1 << 30)];
        let sat = |v: f64| v.clamp(f64::from(i32::MIN), f64::from(i32::MAX));
        for &a in &vals {
            for &b in &vals {
                let want = sat(f(a) * f(b) * 65536.0);
                assert!((f64::from(mul(a, b)) - want).abs() <= 0.5, "{a} * {b}");
            }
        }
    }

    #[test]
    fn sqrt_is_the_floor_of_the_root() {
        for v in [0u64, 1, 2, 3, 4, 15, 16, 17, u64::from(u32::MAX), 1 << 40, (1 << 40) + 1, u64::MAX] {
            let r = u128::from(isqrt(v));
            assert!(r * r <= u128::from(v) && (r + 1) * (r + 1) > u128::from(v), "isqrt({v}) = {r}");
        }
        for a in [0, 1, ONE, 2 * ONE, 655, 285 * ONE, i32::MAX] {
            let want = f(a).sqrt() * 65536.0;
            let got = f64::from(sqrt(a));
            assert!(got <= want + 1e-9 && want - got < 1.0, "sqrt({a}): {got} vs {want}");
        }
        assert_eq!(sqrt(-ONE), 0);
    }

    #[test]
    fn wrap_is_into_the_half_open_turn() {
        for (a, want) in [(0, 0), (180, 180), (-180, 180), (190, -170), (-190, 170), (540, 180), (720, 0)] {
            assert_eq!(wrap_deg(a << 16), want << 16, "{a}°");
        }
        assert_eq!(wrap_deg(i32::MAX), wrap_deg(i32::MAX - (360 << 16)));
    }

    #[test]
    fn sin_and_cos_within_2_lsb_on_a_dense_sweep() {
        let mut worst = 0.0f64;
        for a in (-(400 << 16)..(400 << 16)).step_by(977) {
            let r = f(a).to_radians();
            worst = worst.max((f(sin_deg(a)) - r.sin()).abs()).max((f(cos_deg(a)) - r.cos()).abs());
        }
        assert!(worst <= 2.0 / 65536.0, "max error {worst:e}");
        assert_eq!(sin_deg(90 << 16), ONE);
        assert_eq!(sin_deg(-90 << 16), -ONE);
        assert_eq!(cos_deg(0), ONE);
    }

    /// Halfway between two table entries the interpolation is their mean,
    /// rounded like every operation here (halves up).
    #[test]
    fn sin_between_two_entries_is_their_mean_rounded() {
        for (i, pair) in SIN_TABLE_Q16.windows(2).enumerate() {
            let mid = ((i as i32) << 15) + (1 << 14); // (i + ½) · 0.5°
            assert_eq!(sin_deg(mid), (pair[0] + pair[1] + 1) >> 1, "between entries {i} and {}", i + 1);
        }
    }

    #[test]
    fn atan2_within_1e_4_degrees_on_a_dense_sweep() {
        let mut worst = 0.0f64;
        for k in 0..20_000 {
            let t = (k as f64 / 20_000.0 * 360.0 - 180.0).to_radians();
            for r in [1e-3, 0.3, 1.0, 1.7, 300.0] {
                let (y, x) = (q16((r * t.sin()) as f32), q16((r * t.cos()) as f32));
                let want = f(y).atan2(f(x)).to_degrees();
                let mut d = (f(atan2_deg(y, x)) - want).abs();
                if d > 180.0 {
                    d = 360.0 - d; // ±180° are the same heading
                }
                worst = worst.max(d);
            }
        }
        assert!(worst <= 1e-4, "max error {worst:e}°");
        assert_eq!(atan2_deg(0, 0), 0);
        assert_eq!(atan2_deg(0, -ONE), 180 << 16);
        assert_eq!(atan2_deg(ONE, 0), 90 << 16);
        // The axes and diagonals to the LSB: CORDIC's residual rounds away.
        for k in 1..2000 {
            // Anywhere on the y axis.
            let y = k * 1_000_003;
            assert_eq!((atan2_deg(y, 0), atan2_deg(-y, 0)), (90 << 16, -90 << 16), "{y}");
        }
        assert_eq!(atan2_deg(0, ONE), 0);
        assert_eq!(atan2_deg(-ONE, 0), -90 << 16);
        assert_eq!(
            [atan2_deg(ONE, ONE), atan2_deg(-ONE, ONE), atan2_deg(-ONE, -ONE)],
            [45 << 16, -45 << 16, -135 << 16]
        );
        assert!((f(atan2_deg(i32::MIN, i32::MIN)) + 135.0).abs() < 1e-4);
    }
}
