//! The paper's three synthetic data sets (Sec. V) on x ∈ [−6, 6]².

use crate::data::Dataset;
use nalgebra::DMatrix;
use rand::Rng;

/// Half-width of the input square.
pub const EXTENT: f64 = 6.0;

/// Which data set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scenario {
    /// No training points with x1 > 0 and x2 > 0.
    Absence,
    /// y + U[−2, 2] for points with x1 > 0 and x2 > 0.
    HeavyNoise,
    /// y = f(x) or −f(x), each with probability ½.
    Composition,
}

impl Scenario {
    /// All three, in the paper's order.
    pub const ALL: [Scenario; 3] = [Scenario::Absence, Scenario::HeavyNoise, Scenario::Composition];

    /// File-name style name.
    pub fn name(self) -> &'static str {
        match self {
            Scenario::Absence => "absence",
            Scenario::HeavyNoise => "heavy_noise",
            Scenario::Composition => "composition",
        }
    }

    /// Title as in the paper.
    pub fn title(self) -> &'static str {
        match self {
            Scenario::Absence => "Absence of data",
            Scenario::HeavyNoise => "Heavy noise",
            Scenario::Composition => "Composition of functions",
        }
    }
}

/// `f(x) = 5 cos(π/2 · ‖x/2‖) · exp(−π‖x‖/20)`.
pub fn f(x1: f64, x2: f64) -> f64 {
    let r = (x1 * x1 + x2 * x2).sqrt();
    5.0 * (std::f64::consts::FRAC_PI_2 * r / 2.0).cos() * (-std::f64::consts::PI * r / 20.0).exp()
}

/// The special quadrant: x1 > 0 and x2 > 0.
pub fn in_quadrant(x1: f64, x2: f64) -> bool {
    x1 > 0.0 && x2 > 0.0
}

/// `n` training points of `scenario`, inputs uniform on the square.
pub fn generate(scenario: Scenario, n: usize, rng: &mut impl Rng) -> Dataset {
    let mut xs = Vec::with_capacity(2 * n);
    let mut ys = Vec::with_capacity(n);
    while ys.len() < n {
        let (x1, x2) = (rng.random_range(-EXTENT..EXTENT), rng.random_range(-EXTENT..EXTENT));
        let y = match scenario {
            Scenario::Absence if in_quadrant(x1, x2) => continue,
            Scenario::Absence => f(x1, x2),
            Scenario::HeavyNoise if in_quadrant(x1, x2) => f(x1, x2) + rng.random_range(-2.0..2.0),
            Scenario::HeavyNoise => f(x1, x2),
            Scenario::Composition if rng.random_bool(0.5) => f(x1, x2),
            Scenario::Composition => -f(x1, x2),
        };
        xs.extend([x1 as f32, x2 as f32]);
        ys.push(y as f32);
    }
    Dataset {
        input_names: vec!["x1".into(), "x2".into()],
        output_names: vec!["y".into()],
        x: DMatrix::from_row_slice(n, 2, &xs),
        y: DMatrix::from_row_slice(n, 1, &ys),
        hash: 0,
        groups: Vec::new(),
    }
}

/// A regular `g × g` grid over the square, row-major with x2 outer: point
/// `i2·g + i1` is `(x1[i1], x2[i2])`.
pub fn grid(g: usize) -> DMatrix<f32> {
    let step = 2.0 * EXTENT / (g.max(2) - 1) as f64;
    DMatrix::from_fn(g * g, 2, |p, c| {
        let i = if c == 0 { p % g } else { p / g };
        (-EXTENT + step * i as f64) as f32
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn scenarios_have_their_defining_property() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(1);
        let a = generate(Scenario::Absence, 2000, &mut rng);
        assert!((0..2000).all(|r| !in_quadrant(a.x[(r, 0)] as f64, a.x[(r, 1)] as f64)));
        let c = generate(Scenario::Composition, 2000, &mut rng);
        let flipped = (0..2000)
            .filter(|&r| (c.y[(r, 0)] as f64 + f(c.x[(r, 0)] as f64, c.x[(r, 1)] as f64)).abs() < 1e-5)
            .count();
        assert!((800..1200).contains(&flipped), "{flipped} of 2000 flipped");
        let h = generate(Scenario::HeavyNoise, 2000, &mut rng);
        let noisy = (0..2000)
            .filter(|&r| (h.y[(r, 0)] as f64 - f(h.x[(r, 0)] as f64, h.x[(r, 1)] as f64)).abs() > 1e-4)
            .all(|r| in_quadrant(h.x[(r, 0)] as f64, h.x[(r, 1)] as f64));
        assert!(noisy);
        assert!((f(0.0, 0.0) - 5.0).abs() < 1e-12);
        let g = grid(3);
        assert_eq!(g.row(0).iter().copied().collect::<Vec<_>>(), [-6.0, -6.0]);
        assert_eq!(g.row(5).iter().copied().collect::<Vec<_>>(), [6.0, 0.0]);
    }
}
