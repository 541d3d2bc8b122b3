//! One tick's sensor data and its validation.

/// Sensing range of the gap features \[m\]: a gap with no car within it reads this.
pub const SENSING_RANGE_M: f32 = 60.0;

/// Number of policy features of the paper's family.
pub const FEATURES: usize = 7;
/// Number of policy features of the speed-aware family (our extension): the
/// paper's seven, then the ego's speed and the relative speeds of the cars
/// closest ahead and behind in the own lane ([`SensorFrame::speed_features`]).
pub const SPEED_FEATURES: usize = 10;

/// Largest plausible |lateral deviation| \[m\]: beyond two lane widths (12 ft
/// each) the sensor is wrong.
pub const MAX_LANE_DEV_M: f32 = 7.5;
/// Largest plausible |heading deviation| \[deg\].
pub const MAX_HEADING_DEV_DEG: f32 = 90.0;
/// Largest plausible speed of the ego or a neighbouring car [m/s].
pub const MAX_SPEED_M_S: f32 = 60.0;

/// What the sensors report at one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorFrame {
    /// Gaps ahead in the left, own, right lane \[m\], `0..=SENSING_RANGE_M`.
    pub front_m: [f32; 3],
    /// Gaps behind in the left, own, right lane \[m\], `0..=SENSING_RANGE_M`.
    pub back_m: [f32; 3],
    /// Lateral deviation from the lane centre \[m\], positive = right.
    pub lane_dev_m: f32,
    /// Heading relative to the road \[deg\], positive = turned left.
    pub heading_dev_deg: f32,
    /// Speed of the closest car ahead in the own lane [m/s], `None` if none in range.
    pub speed_front_m_s: Option<f32>,
    /// Speed of the closest car behind in the own lane [m/s], `None` if none in range.
    pub speed_back_m_s: Option<f32>,
    /// The ego car's own speed [m/s], `0..=MAX_SPEED_M_S` (wheel speed).
    pub ego_speed_m_s: f32,
    /// Alive counter: the sensor increments it (wrapping) with every new
    /// frame. A frame that repeats the previous frame's counter is stale (a
    /// frozen sensor), however plausible its values.
    pub counter: u8,
}

/// Why a frame was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameFault {
    /// A value is NaN or ±∞.
    NonFinite,
    /// A value is outside its physical range.
    OutOfRange,
}

impl SensorFrame {
    /// The 7 policy features, in the documented order.
    pub fn features(&self) -> [f32; FEATURES] {
        let [fl, fc, fr] = self.front_m;
        let [bl, bc, br] = self.back_m;
        [fl, fc, fr, bl, bc, br, self.lane_dev_m]
    }

    /// The speed-aware family's 10 features: [`SensorFrame::features`], then
    /// `v_ego` [m/s], `vF_C − v_ego` and `vB_C − v_ego` [m/s] (0 when no car
    /// is in range there: no information, no relative motion assumed).
    pub fn speed_features(&self) -> [f32; SPEED_FEATURES] {
        let [a, b, c, d, e, f, g] = self.features();
        let v = self.ego_speed_m_s;
        let rel = |s: Option<f32>, gap: f32| s.filter(|_| gap < SENSING_RANGE_M).map_or(0.0, |s| s - v);
        [a, b, c, d, e, f, g, v, rel(self.speed_front_m_s, self.front_m[1]), rel(self.speed_back_m_s, self.back_m[1])]
    }

    /// Checks every value: finite first, then in range.
    ///
    /// # Errors
    /// The first [`FrameFault`] found.
    pub fn validate(&self) -> Result<(), FrameFault> {
        let speeds = [self.speed_front_m_s, self.speed_back_m_s];
        let all = self.features().into_iter().chain([self.heading_dev_deg, self.ego_speed_m_s]);
        if all.chain(speeds.into_iter().flatten()).any(|v| !v.is_finite()) {
            return Err(FrameFault::NonFinite);
        }
        let gaps_ok = self.front_m.iter().chain(&self.back_m).all(|g| (0.0..=SENSING_RANGE_M).contains(g));
        let speeds_ok =
            speeds.into_iter().flatten().chain([self.ego_speed_m_s]).all(|v| (0.0..=MAX_SPEED_M_S).contains(&v));
        if gaps_ok
            && speeds_ok
            && self.lane_dev_m.abs() <= MAX_LANE_DEV_M
            && self.heading_dev_deg.abs() <= MAX_HEADING_DEV_DEG
        {
            Ok(())
        } else {
            Err(FrameFault::OutOfRange)
        }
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
