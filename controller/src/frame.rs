//! One tick's sensor data and its validation, in either arithmetic
//! ([`Frame<f32>`] = [`SensorFrame`], `Frame<i32>` = Q16.16, see
//! [`crate::scalar`]), and what the sensor interface delivers in a tick
//! ([`Input`]).

pub use crate::params::{MAX_HEADING_DEV_DEG, MAX_LANE_DEV_M, MAX_SPEED_M_S, SENSING_RANGE_M};
use crate::scalar::Scalar;

/// Number of policy features of the paper's family.
pub const FEATURES: usize = 7;
/// Number of policy features of the speed-aware family (our extension): the
/// paper's seven, then the ego's speed and the relative speeds of the cars
/// closest ahead and behind in the own lane ([`Frame::speed_features`]).
pub const SPEED_FEATURES: usize = 10;

/// What the sensors report at one tick, in arithmetic `S` (f32, or Q16.16
/// in the same units).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Frame<S> {
    /// Gaps ahead in the left, own, right lane \[m\], `0..=SENSING_RANGE_M`.
    pub front_m: [S; 3],
    /// Gaps behind in the left, own, right lane \[m\], `0..=SENSING_RANGE_M`.
    pub back_m: [S; 3],
    /// Lateral deviation from the lane centre \[m\], positive = right.
    pub lane_dev_m: S,
    /// Heading relative to the road \[deg\], positive = turned left.
    pub heading_dev_deg: S,
    /// Speed of the closest car ahead in the own lane [m/s], `None` if none in range.
    pub speed_front_m_s: Option<S>,
    /// Speed of the closest car behind in the own lane [m/s], `None` if none in range.
    pub speed_back_m_s: Option<S>,
    /// The ego car's own speed [m/s], `0..=MAX_SPEED_M_S` (wheel speed).
    pub ego_speed_m_s: S,
    /// Alive counter: the sensor increments it (wrapping) with every new
    /// frame. A frame that repeats the previous frame's counter is stale (a
    /// frozen sensor), however plausible its values.
    pub counter: u8,
}

/// The f32 frame.
pub type SensorFrame = Frame<f32>;

/// Why a frame was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameFault {
    /// A value is NaN or ±∞.
    NonFinite,
    /// A value is outside its physical range.
    OutOfRange,
}

/// What the sensor interface delivers in one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Input<'f, S> {
    /// A frame (its values and plausibility are still checked).
    Frame(&'f Frame<S>),
    /// A frame arrived but its signals are invalid (e.g. NaN before the
    /// conversion to Q16.16, [`Frame::from_frame`]).
    Faulty(FrameFault),
    /// No new frame this tick.
    Lost,
}

impl<'f, S> Input<'f, S> {
    /// The input for a converted frame (`None`: no frame arrived).
    pub fn of(converted: &'f Option<Result<Frame<S>, FrameFault>>) -> Input<'f, S> {
        match converted {
            None => Input::Lost,
            Some(Ok(f)) => Input::Frame(f),
            Some(Err(fault)) => Input::Faulty(*fault),
        }
    }
}

impl<'f, S> From<Option<&'f Frame<S>>> for Input<'f, S> {
    fn from(frame: Option<&'f Frame<S>>) -> Input<'f, S> {
        frame.map_or(Input::Lost, Input::Frame)
    }
}

impl<S: Scalar> Frame<S> {
    /// The 7 policy features, in the documented order.
    pub fn features(&self) -> [S; FEATURES] {
        let [fl, fc, fr] = self.front_m;
        let [bl, bc, br] = self.back_m;
        [fl, fc, fr, bl, bc, br, self.lane_dev_m]
    }

    /// The speed-aware family's 10 features: [`Frame::features`], then
    /// `v_ego` [m/s], `vF_C − v_ego` and `vB_C − v_ego` [m/s] (0 when no car
    /// is in range there: no information, no relative motion assumed).
    pub fn speed_features(&self) -> [S; SPEED_FEATURES] {
        let [a, b, c, d, e, f, g] = self.features();
        let v = self.ego_speed_m_s;
        let range = S::TICK.sensing_range;
        let rel = |s: Option<S>, gap: S| s.filter(|_| gap < range).map_or(S::ZERO, |s| S::sub(s, v));
        [a, b, c, d, e, f, g, v, rel(self.speed_front_m_s, self.front_m[1]), rel(self.speed_back_m_s, self.back_m[1])]
    }

    /// The speed of the car ahead in the own lane, if one is in range.
    pub(crate) fn car_ahead(&self) -> Option<S> {
        self.speed_front_m_s.filter(|_| self.front_m[1] < S::TICK.sensing_range)
    }

    /// The speed of the car behind in the own lane, if one is in range.
    pub(crate) fn car_behind(&self) -> Option<S> {
        self.speed_back_m_s.filter(|_| self.back_m[1] < S::TICK.sensing_range)
    }

    /// Checks every value: finite first, then in range.
    ///
    /// # Errors
    /// The first [`FrameFault`] found.
    pub fn validate(&self) -> Result<(), FrameFault> {
        let speeds = [self.speed_front_m_s, self.speed_back_m_s];
        let all = self.features().into_iter().chain([self.heading_dev_deg, self.ego_speed_m_s]);
        if all.chain(speeds.into_iter().flatten()).any(|v| !S::is_finite(v)) {
            return Err(FrameFault::NonFinite);
        }
        let c = S::TICK;
        let within = |v: S, hi: S| S::ZERO <= v && v <= hi;
        let gaps_ok = self.front_m.iter().chain(&self.back_m).all(|&g| within(g, c.sensing_range));
        let speeds_ok = speeds.into_iter().flatten().chain([self.ego_speed_m_s]).all(|v| within(v, c.max_speed));
        if gaps_ok
            && speeds_ok
            && S::abs(self.lane_dev_m) <= c.max_lane_dev
            && S::abs(self.heading_dev_deg) <= c.max_heading_dev
        {
            Ok(())
        } else {
            Err(FrameFault::OutOfRange)
        }
    }
}

impl Frame<i32> {
    /// The f32 frame in Q16.16, each value rounded to nearest and saturated
    /// (so a value out of range stays out of range). The conversion a host
    /// or a sensor gateway does; it is not part of the integer tick.
    ///
    /// # Errors
    /// [`FrameFault::NonFinite`] if any value is NaN or ±∞ (an integer
    /// frame cannot carry them).
    pub fn from_frame(f: &SensorFrame) -> Result<Frame<i32>, FrameFault> {
        // `validate` checks finiteness first: NonFinite exactly when a value is NaN or ±∞.
        if f.validate() == Err(FrameFault::NonFinite) {
            return Err(FrameFault::NonFinite);
        }
        let q = <i32 as Scalar>::from_f32;
        Ok(Frame {
            front_m: f.front_m.map(q),
            back_m: f.back_m.map(q),
            lane_dev_m: q(f.lane_dev_m),
            heading_dev_deg: q(f.heading_dev_deg),
            speed_front_m_s: f.speed_front_m_s.map(q),
            speed_back_m_s: f.speed_back_m_s.map(q),
            ego_speed_m_s: q(f.ego_speed_m_s),
            counter: f.counter,
        })
    }
}

/// A valid frame in free-flowing traffic, for tests and examples: cars 30 m
/// ahead at 10 m/s and 20 m behind at 12 m/s in the own lane, neighbouring
/// lanes clear, the ego at 11 m/s 0.1 m right of the lane centre, counter 0.
pub fn example_frame() -> SensorFrame {
    SensorFrame {
        front_m: [60.0, 30.0, 60.0],
        back_m: [60.0, 20.0, 60.0],
        lane_dev_m: 0.1,
        heading_dev_deg: 0.0,
        speed_front_m_s: Some(10.0),
        speed_back_m_s: Some(12.0),
        ego_speed_m_s: 11.0,
        counter: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::SENSING_RANGE_M;

    #[test]
    fn relative_speeds_only_for_cars_in_range() {
        let f = example_frame();
        let [.., v, front, back] = f.speed_features();
        assert_eq!((v, front, back), (11.0, 10.0 - 11.0, 12.0 - 11.0));
        // A gap at the sensing range is no car: no relative motion, whatever speed is reported.
        let out = SensorFrame { front_m: [60.0, SENSING_RANGE_M, 60.0], back_m: [60.0, SENSING_RANGE_M, 60.0], ..f };
        assert_eq!(out.speed_features()[8..], [0.0, 0.0]);
        let q = |f: &SensorFrame| Frame::<i32>::from_frame(f).unwrap();
        assert_eq!((out.car_ahead(), q(&out).car_ahead()), (None, None), "at the range: no car ahead");
        assert_eq!(f.car_ahead(), Some(10.0));
        assert_eq!(q(&f).car_ahead(), Some(10 << 16));
    }

    #[test]
    fn conversion_keeps_validity_and_features() {
        let f = example_frame();
        let q = Frame::<i32>::from_frame(&f).unwrap();
        assert_eq!(q.validate(), Ok(()));
        for (a, b) in q.speed_features().iter().zip(f.speed_features()) {
            assert!((f64::from(*a) / 65536.0 - f64::from(b)).abs() <= 1.0 / 65536.0);
        }
        let mut bad = f;
        bad.front_m[2] = f32::NAN;
        assert_eq!(Frame::<i32>::from_frame(&bad), Err(FrameFault::NonFinite));
        let changes: [fn(&mut SensorFrame); 4] = [
            |f| f.back_m[0] = 60.01,
            |f| f.ego_speed_m_s = -0.1,
            |f| f.lane_dev_m = 7.6,
            |f| f.speed_back_m_s = Some(1e12),
        ];
        for change in changes {
            let mut g = f;
            change(&mut g);
            assert_eq!(g.validate(), Err(FrameFault::OutOfRange));
            assert_eq!(Frame::<i32>::from_frame(&g).unwrap().validate(), Err(FrameFault::OutOfRange), "{g:?}");
        }
    }
}
