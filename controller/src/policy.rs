//! What the controller needs from its network each tick, for both of
//! mdn-core's evaluators: the f32 [`Network`] and the integer [`QNetwork`],
//! of either policy family:
//! * the paper's: [`FEATURES`] inputs, outputs `(cos θ, sin θ)`;
//! * speed-aware (our extension): [`SPEED_FEATURES`] inputs, outputs
//!   `(cos θ, sin θ, acceleration [m/s²])`.
//!
//! The family follows from the network's sizes, which the blob's header
//! states and the loader checks: a network with another input count does
//! not compile into a controller.

use crate::frame::{FEATURES, SPEED_FEATURES};
use crate::scalar::Scalar;
use mdn_core::fixed::{q16_from_f32, q16_to_f32, q32_to_f32, QNetwork, QScratch};
use mdn_core::{Network, Scratch};

/// The network's answer for one tick, in arithmetic `S` (variances in
/// `S::Variance`: f32, or Q32 for the integer network).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inference<S: Scalar = f32> {
    /// `(cos θ, sin θ)` of the MAP component's heading.
    pub heading: [S; 2],
    /// The MAP component's acceleration [m/s²] (speed-aware family only).
    pub accel_m_s2: Option<S>,
    /// The mixture mean of the outputs (`(cos θ, sin θ, 0)` for the
    /// paper's family).
    pub mean: [S; 3],
    /// Explained, unexplained and total variance, summed over the outputs.
    pub variances: [S::Variance; 3],
    /// The novelty score (≥ 0; larger: farther from the training data) of a
    /// network that carries a novelty signal ([`crate::WithNovelty`]), for
    /// [`crate::Gate::Novelty`]; `None` for a plain network.
    pub novelty: Option<S::Variance>,
}

/// Why a policy network gave no inference this tick; the tick reports it
/// in [`crate::Telemetry::inference_error`] (reason
/// [`crate::Reason::InferenceError`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum InferenceError {
    /// The evaluator refused: mdn-core's error (a non-finite input, or a
    /// non-finite output from extreme weights).
    Evaluator(mdn_core::Error),
    /// Fewer features than the network has inputs.
    TooFewFeatures {
        /// The network's inputs.
        needed: usize,
        /// Features given.
        given: usize,
    },
    /// An ensemble without members.
    NoMember,
    /// The gate is [`crate::Gate::Novelty`] but the network gives no
    /// novelty score (it is not a [`crate::WithNovelty`]).
    NoNovelty,
}

/// The kind of an [`InferenceError`], one byte: what the telemetry of a
/// tick keeps ([`crate::Telemetry::inference_error`]), as embedded-hal's
/// error kinds do.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
#[repr(u8)]
pub enum InferenceErrorKind {
    /// A feature is NaN or ±∞ (mdn-core's `Error::NonFiniteInput`).
    NonFiniteInput = 1,
    /// The network's output is not finite (`Error::NonFiniteOutput`).
    NonFiniteOutput = 2,
    /// The network and its input or gate do not fit: too few features, no
    /// member, no novelty score for a novelty gate.
    Shape = 3,
    /// Another evaluator error.
    Other = 4,
}

impl InferenceError {
    /// Its kind.
    pub fn kind(&self) -> InferenceErrorKind {
        match self {
            InferenceError::Evaluator(mdn_core::Error::NonFiniteInput { .. }) => InferenceErrorKind::NonFiniteInput,
            InferenceError::Evaluator(mdn_core::Error::NonFiniteOutput) => InferenceErrorKind::NonFiniteOutput,
            InferenceError::Evaluator(_) => InferenceErrorKind::Other,
            InferenceError::TooFewFeatures { .. } | InferenceError::NoMember | InferenceError::NoNovelty => {
                InferenceErrorKind::Shape
            }
        }
    }
}

impl From<mdn_core::Error> for InferenceError {
    fn from(e: mdn_core::Error) -> InferenceError {
        InferenceError::Evaluator(e)
    }
}

impl core::fmt::Display for InferenceError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            InferenceError::Evaluator(e) => write!(f, "the evaluator refused: {e}"),
            InferenceError::TooFewFeatures { needed, given } => {
                write!(f, "{given} features given, the network has {needed} inputs")
            }
            InferenceError::NoMember => write!(f, "the ensemble has no member"),
            InferenceError::NoNovelty => write!(f, "the gate needs a novelty score the network does not give"),
        }
    }
}

/// The first `IN` of `features`.
pub(crate) fn inputs<S: Scalar, const IN: usize>(features: &[S]) -> Result<&[S; IN], InferenceError> {
    features
        .get(..IN)
        .and_then(|x| x.try_into().ok())
        .ok_or(InferenceError::TooFewFeatures { needed: IN, given: features.len() })
}

/// The MAP component's heading `(cos θ, sin θ)`: its first two outputs
/// (every policy family has them: [`Family`]).
fn heading<S: Scalar>(map: &[S]) -> [S; 2] {
    [map.first().copied().unwrap_or(S::ZERO), map.get(1).copied().unwrap_or(S::ZERO)]
}

/// A policy network the [`crate::Controller`] can run in arithmetic `S`:
/// `S` features in, an [`Inference<S>`] out. The f32 [`Network`] runs in
/// f32; the integer [`QNetwork`] runs in both: in Q16.16 with no
/// conversion, and in f32 between two conversions.
pub trait PolicyNet<S: Scalar = f32> {
    /// Its caller-owned activation memory.
    type Scratch;
    /// Fresh scratch.
    fn scratch() -> Self::Scratch;
    /// One evaluation on the first inputs of `features`, as many as the
    /// network has ([`FEATURES`] or [`SPEED_FEATURES`]; the controller passes
    /// [`crate::Frame::speed_features`], whose first seven are the
    /// paper's).
    ///
    /// # Errors
    /// [`InferenceError`]: the evaluator's error, or too few features.
    fn infer(&self, features: &[S], scratch: &mut Self::Scratch) -> Result<Inference<S>, InferenceError>;
}

/// Refuses, at compile time, a network whose sizes are no policy family's.
pub(crate) struct Family<const IN: usize, const D: usize>;

impl<const IN: usize, const D: usize> Family<IN, D> {
    pub(crate) const CHECK: () = assert!(
        (IN == FEATURES && D == 2) || (IN == SPEED_FEATURES && D == 3),
        "a policy network has 7 inputs and 2 outputs, or 10 inputs and 3 outputs"
    );
}

/// The first three of `v`, zero-padded.
fn first3<S: Scalar>(v: &[S]) -> [S; 3] {
    core::array::from_fn(|i| v.get(i).copied().unwrap_or(S::ZERO))
}

impl<const IN: usize, const H1: usize, const H2: usize, const K: usize, const D: usize> PolicyNet<f32>
    for Network<IN, H1, H2, K, D>
{
    type Scratch = Scratch<H1, H2>;

    fn scratch() -> Self::Scratch {
        Scratch::new()
    }

    fn infer(&self, features: &[f32], scratch: &mut Self::Scratch) -> Result<Inference, InferenceError> {
        let () = Family::<IN, D>::CHECK;
        let p = self.evaluate(inputs(features)?, scratch)?;
        let u = p.uncertainty;
        let map = p.mixture.map_prediction();
        Ok(Inference {
            heading: heading(&map),
            accel_m_s2: map.get(2).copied(),
            mean: first3(&p.mixture.mean()),
            variances: [u.explained_sum(), u.unexplained_sum(), u.total_sum()],
            novelty: None,
        })
    }
}

impl<const IN: usize, const H1: usize, const H2: usize, const K: usize, const D: usize> PolicyNet<f32>
    for QNetwork<IN, H1, H2, K, D>
{
    type Scratch = QScratch<H1, H2>;

    fn scratch() -> Self::Scratch {
        QScratch::new()
    }

    /// The integer network between two conversions: features to Q16.16 in,
    /// outputs (Q16.16) and variances (Q32) back to f32 out.
    fn infer(&self, features: &[f32], scratch: &mut Self::Scratch) -> Result<Inference, InferenceError> {
        let () = Family::<IN, D>::CHECK;
        let x: &[f32; IN] = inputs(features)?;
        let p = self.evaluate(&x.map(q16_from_f32), scratch);
        let map = p.map_prediction().map(q16_to_f32);
        Ok(Inference {
            heading: heading(&map),
            accel_m_s2: map.get(2).copied(),
            mean: first3(&p.mean.map(q16_to_f32)),
            variances: [q32_to_f32(p.explained_sum()), q32_to_f32(p.unexplained_sum()), q32_to_f32(p.total_sum())],
            novelty: None,
        })
    }
}

/// The integer network in the integer tick: Q16.16 features in, the MAP
/// heading (and acceleration) and the mixture mean in Q16.16 and the summed
/// variances in Q32 out, with no conversion to float.
impl<const IN: usize, const H1: usize, const H2: usize, const K: usize, const D: usize> PolicyNet<i32>
    for QNetwork<IN, H1, H2, K, D>
{
    type Scratch = QScratch<H1, H2>;

    fn scratch() -> Self::Scratch {
        QScratch::new()
    }

    fn infer(&self, features: &[i32], scratch: &mut Self::Scratch) -> Result<Inference<i32>, InferenceError> {
        let () = Family::<IN, D>::CHECK;
        let p = self.evaluate(inputs(features)?, scratch);
        let map = p.map_prediction();
        Ok(Inference {
            heading: heading(&map),
            accel_m_s2: map.get(2).copied(),
            mean: first3(&p.mean),
            variances: [p.explained_sum(), p.unexplained_sum(), p.total_sum()],
            novelty: None,
        })
    }
}

/// A deep ensemble (Lakshminarayanan et al. 2017) of `M` policy networks as
/// one [`PolicyNet`], the stronger epistemic reference of the driving
/// study: it costs `M` inferences per tick where the explained variance
/// costs one.
///
/// The heading (and acceleration) is the first member's (so the ensemble
/// drives like that network); the variances, summed over the outputs, are those of the
/// uniform mixture of the members' predictive distributions (law of total
/// variance):
/// * `variances[0]`, the epistemic part: the variance of the members'
///   mixture means, `(1/M) Σ_m |μ_m − μ̄|²`;
/// * `variances[1]`: the members' mean total variance;
/// * `variances[2]`: their sum.
///
/// So a [`super::Gate::Explained`] gate on an ensemble gates on the
/// members' disagreement. Members are anything that dereferences to a
/// network (`&Network` in firmware, `Box<Network>` on the host) and share
/// one scratch, run one after the other.
///
/// ```
/// use ualfd_controller::{Ensemble, PolicyNet};
/// use mdn_core::{Network, NetworkParts};
/// type Tiny = Network<7, 4, 4, 1, 2>;
/// let member = |sin| Tiny::from_parts(NetworkParts { mean_b: [[1.0, sin]], ..NetworkParts::zeroed() });
/// let (a, b) = (member(0.1)?, member(-0.1)?);
/// let ensemble = Ensemble { members: [&a, &b] };
/// let mut scratch = <Ensemble<&Tiny, 2> as PolicyNet>::scratch();
/// let out = ensemble.infer(&[0.0; 7], &mut scratch).unwrap();
/// assert!((out.variances[0] - 0.01).abs() < 1e-6); // the sin means differ by 0.2
/// assert_eq!(out.heading, [1.0, 0.1]); // the first member's
/// # Ok::<(), mdn_core::BlobError>(())
/// ```
#[derive(Clone, Copy, Debug)]
pub struct Ensemble<B, const M: usize> {
    /// The members; the first one steers.
    pub members: [B; M],
}

impl<B, const M: usize> PolicyNet<f32> for Ensemble<B, M>
where
    B: core::ops::Deref,
    B::Target: PolicyNet<f32>,
{
    type Scratch = <B::Target as PolicyNet<f32>>::Scratch;

    fn scratch() -> Self::Scratch {
        <B::Target as PolicyNet<f32>>::scratch()
    }

    /// The error of the first member that fails; [`InferenceError::NoMember`] without members.
    fn infer(&self, features: &[f32], scratch: &mut Self::Scratch) -> Result<Inference, InferenceError> {
        let first = self.members.first().ok_or(InferenceError::NoMember)?.infer(features, scratch)?;
        // Welford's update over the members' means.
        let (mut mean, mut m2, mut total) = (first.mean, [0.0f32; 3], first.variances[2]);
        // Members so far, counted in f32 (exact far beyond any ensemble).
        let mut n = 1.0f32;
        for member in self.members.iter().skip(1) {
            let m = member.infer(features, scratch)?;
            n += 1.0;
            for ((mean_d, m2_d), &x) in mean.iter_mut().zip(m2.iter_mut()).zip(m.mean.iter()) {
                let delta = x - *mean_d;
                *mean_d += delta / n;
                *m2_d += delta * (x - *mean_d);
            }
            total += m.variances[2];
        }
        let n = M as f32;
        let epistemic = (m2[0] + m2[1] + m2[2]) / n;
        let aleatoric = total / n;
        Ok(Inference {
            heading: first.heading,
            accel_m_s2: first.accel_m_s2,
            mean,
            variances: [epistemic, aleatoric, epistemic + aleatoric],
            novelty: first.novelty,
        })
    }
}

/// The ensemble in the integer tick: Q16.16 features in, the members' mean
/// and disagreement in Q16.16 and Q32, no floating-point operation. The mean
/// is the members' mean rounded half away from zero (`i64` sums, exact);
/// the disagreement `(1/M) Σ_m |μ_m − μ̄|²` with each square in `u64` and the
/// sums saturating; the aleatoric part the members' mean total variance.
impl<B, const M: usize> PolicyNet<i32> for Ensemble<B, M>
where
    B: core::ops::Deref,
    B::Target: PolicyNet<i32>,
{
    type Scratch = <B::Target as PolicyNet<i32>>::Scratch;

    fn scratch() -> Self::Scratch {
        <B::Target as PolicyNet<i32>>::scratch()
    }

    /// The error of the first member that fails; [`InferenceError::NoMember`] without members.
    fn infer(&self, features: &[i32], scratch: &mut Self::Scratch) -> Result<Inference<i32>, InferenceError> {
        let mut first = None;
        let mut means = [[0i32; 3]; M];
        let mut total = 0u64;
        for (slot, member) in means.iter_mut().zip(&self.members) {
            let m = member.infer(features, scratch)?;
            *slot = m.mean;
            total = total.saturating_add(m.variances[2]);
            first.get_or_insert(m);
        }
        let first = first.ok_or(InferenceError::NoMember)?;
        let n = M as i64;
        let mean: [i32; 3] = core::array::from_fn(|d| {
            let sum: i64 = means.iter().map(|m| i64::from(m.get(d).copied().unwrap_or(0))).sum();
            let half = (M / 2) as i64;
            let half = if sum < 0 { half.wrapping_neg() } else { half };
            // |sum| < M · 2^31: the quotient is within i32.
            sum.saturating_add(half).checked_div(n).unwrap_or(0) as i32
        });
        let mut m2 = 0u64; // Q32
        for m in &means {
            for (&x, &mu) in m.iter().zip(&mean) {
                let d = i64::from(x).wrapping_sub(i64::from(mu)).unsigned_abs(); // < 2^32
                m2 = m2.saturating_add(d.saturating_mul(d));
            }
        }
        let count = M as u64;
        let epistemic = m2.checked_div(count).unwrap_or(0);
        let aleatoric = total.checked_div(count).unwrap_or(0);
        Ok(Inference {
            heading: first.heading,
            accel_m_s2: first.accel_m_s2,
            mean,
            variances: [epistemic, aleatoric, epistemic.saturating_add(aleatoric)],
            novelty: first.novelty,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    type Tiny = Network<7, 4, 4, 2, 2>;

    fn member(s: f32) -> Tiny {
        let p = mdn_core::NetworkParts {
            mean_b: [[1.0, s], [1.0, s + 0.2]],
            logit_b: [0.3, 0.0],
            ..mdn_core::NetworkParts::zeroed()
        };
        Tiny::from_parts(p).unwrap()
    }

    #[test]
    fn identical_members_do_not_disagree_and_keep_the_first_members_heading() {
        let a = member(0.1);
        let single = a.infer(&[1.0; 7], &mut Tiny::scratch()).unwrap();
        let e = Ensemble { members: [&a, &a, &a] };
        let out = e.infer(&[1.0; 7], &mut Tiny::scratch()).unwrap();
        assert_eq!(out.variances[0], 0.0);
        assert_eq!(out.heading, single.heading);
        assert!((out.variances[1] - single.variances[2]).abs() < 1e-7, "the members' mean total variance");
    }

    /// Every output's spread counts: here the members disagree only on the
    /// speed family's third output.
    /// Every error says what is wrong, with the numbers.
    #[test]
    fn inference_errors_say_what_is_wrong() {
        let few = InferenceError::TooFewFeatures { needed: 7, given: 6 };
        assert_eq!(few.to_string(), "6 features given, the network has 7 inputs");
        assert_eq!(InferenceError::NoMember.to_string(), "the ensemble has no member");
        let e = InferenceError::from(mdn_core::Error::NonFiniteOutput);
        assert_eq!(e.to_string(), "the evaluator refused: the network produced a non-finite output");
        assert!(InferenceError::NoNovelty.to_string().contains("novelty"));
    }

    #[test]
    fn disagreement_sums_the_spread_of_every_output() {
        type Speed = Network<10, 4, 4, 2, 3>;
        let member = |s: f32| {
            let p = mdn_core::NetworkParts { mean_b: [[1.0, 0.0, s]; 2], ..mdn_core::NetworkParts::zeroed() };
            Speed::from_parts(p).unwrap()
        };
        let (a, b) = (member(0.0), member(0.4));
        let third = |m: &Speed| m.infer(&[0.0; 10], &mut Speed::scratch()).unwrap().mean;
        let (ma, mb) = (third(&a), third(&b));
        assert_eq!((ma[0], ma[1]), (mb[0], mb[1]), "the first two outputs agree");
        let expected = ((ma[2] - mb[2]) / 2.0).powi(2);
        let out = Ensemble { members: [&a, &b] }.infer(&[0.0; 10], &mut Speed::scratch()).unwrap();
        assert!(expected > 0.01 && (out.variances[0] - expected).abs() < 1e-6, "{} vs {expected}", out.variances[0]);
    }

    #[test]
    fn disagreement_is_the_variance_of_the_members_means() {
        let (a, b, c) = (member(0.0), member(0.3), member(0.6));
        let means: Vec<f32> =
            [&a, &b, &c].iter().map(|m| m.infer(&[0.0; 7], &mut Tiny::scratch()).unwrap().mean[1]).collect();
        let mu = means.iter().sum::<f32>() / 3.0;
        let expected = means.iter().map(|m| (m - mu) * (m - mu)).sum::<f32>() / 3.0;
        let out = Ensemble { members: [&a, &b, &c] }.infer(&[0.0; 7], &mut Tiny::scratch()).unwrap();
        assert!((out.variances[0] - expected).abs() < 1e-6, "{} vs {expected}", out.variances[0]);
        assert!((expected - 0.06).abs() < 1e-3, "means 0.3 apart: variance 0.06, got {expected}");
        assert_eq!(out.variances[2], out.variances[0] + out.variances[1]);
        let empty = Ensemble::<&Tiny, 0> { members: [] };
        assert_eq!(empty.infer(&[0.0; 7], &mut Tiny::scratch()), Err(InferenceError::NoMember));
        let short = a.infer(&[0.0; 6], &mut Tiny::scratch());
        assert_eq!(short, Err(InferenceError::TooFewFeatures { needed: 7, given: 6 }));
    }

    #[test]
    fn the_integer_ensemble_is_the_variance_of_the_members_means_in_q32() {
        use mdn_core::fixed::{QNetwork, QNetworkParts};
        type QTiny = QNetwork<7, 4, 4, 1, 2>;
        // One component each, its sin mean s (Q15 bias, e = 0: s · 2^15).
        let q = |s: i32| QTiny::from_parts(QNetworkParts { mean_b: [[32768, s]], ..QNetworkParts::zeroed() }).unwrap();
        let (a, b, c) = (q(0), q(9830), q(19661)); // 0, 0.3, 0.6
        let scratch = &mut <QTiny as PolicyNet<i32>>::scratch();
        let means: Vec<f64> = [&a, &b, &c]
            .iter()
            .map(|m| f64::from(PolicyNet::<i32>::infer(*m, &[0; 7], scratch).unwrap().mean[1]) / 65536.0)
            .collect();
        let mu = means.iter().sum::<f64>() / 3.0;
        let want = means.iter().map(|m| (m - mu).powi(2)).sum::<f64>() / 3.0;
        let out = PolicyNet::<i32>::infer(&Ensemble { members: [&a, &b, &c] }, &[0; 7], scratch).unwrap();
        let got = out.variances[0] as f64 / 4_294_967_296.0;
        assert!((got - want).abs() < 1e-6, "{got} vs {want}");
        assert!((want - 0.06).abs() < 1e-3);
        assert_eq!(out.variances[2], out.variances[0] + out.variances[1]);
        assert_eq!(f64::from(out.mean[1]) / 65536.0, (mu * 65536.0).round() / 65536.0);
        let same = PolicyNet::<i32>::infer(&Ensemble { members: [&a, &a] }, &[0; 7], scratch).unwrap();
        assert_eq!(same.variances[0], 0);
        // Four members whose means sum to ±2 mod 4: the mean is a half, rounded away from 0.
        for (s, side) in [(1, 1i64), (-1, -1)] {
            let (a, b, c) = (q(0), q(s * 9830), q(s * 19661));
            let four = [&a, &b, &c, &a];
            let sum: i64 =
                four.iter().map(|m| i64::from(PolicyNet::<i32>::infer(*m, &[0; 7], scratch).unwrap().mean[1])).sum();
            assert_eq!(sum % 4, 2 * side);
            let out = PolicyNet::<i32>::infer(&Ensemble { members: four }, &[0; 7], scratch).unwrap();
            assert_eq!(i64::from(out.mean[1]), (sum + 2 * side) / 4, "sum {sum}");
        }
        let empty = Ensemble::<&QTiny, 0> { members: [] };
        assert_eq!(PolicyNet::<i32>::infer(&empty, &[0; 7], scratch), Err(InferenceError::NoMember));
    }
}
