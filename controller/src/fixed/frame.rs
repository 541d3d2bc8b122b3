//! The integer sensor frame: the f32 [`SensorFrame`]'s fields in Q16.16, as
//! an FPU-less ECU's sensor interface would deliver them, its validation,
//! and the policy features.

use super::q16::q16;
use crate::frame::{
    FrameFault, SensorFrame, FEATURES, MAX_HEADING_DEV_DEG, MAX_LANE_DEV_M, MAX_SPEED_M_S, SENSING_RANGE_M,
    SPEED_FEATURES,
};

/// [`SENSING_RANGE_M`] in Q16.16.
pub const SENSING_RANGE_Q16: i32 = q16(SENSING_RANGE_M);

/// [`SensorFrame`] in Q16.16 (value · 2^16): metres, degrees, m/s.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct QSensorFrame {
    /// Gaps ahead in the left, own, right lane \[m\], `0..=60`.
    pub front: [i32; 3],
    /// Gaps behind \[m\].
    pub back: [i32; 3],
    /// Lateral deviation from the lane centre \[m\], positive = right.
    pub lane_dev: i32,
    /// Heading relative to the road \[deg\], positive = turned left.
    pub heading_dev: i32,
    /// Speed of the closest car ahead in the own lane [m/s].
    pub speed_front: Option<i32>,
    /// Speed of the closest car behind in the own lane [m/s].
    pub speed_back: Option<i32>,
    /// The ego car's own speed [m/s].
    pub ego_speed: i32,
    /// Alive counter (see [`SensorFrame::counter`]).
    pub counter: u8,
}

impl QSensorFrame {
    /// The f32 frame in Q16.16, each value rounded to nearest and saturated
    /// (so a value out of range stays out of range). The conversion a host
    /// or a sensor gateway does; it is not part of the integer tick.
    ///
    /// # Errors
    /// [`FrameFault::NonFinite`] if any value is NaN or ±∞ (an integer
    /// frame cannot carry them).
    pub fn from_frame(f: &SensorFrame) -> Result<QSensorFrame, FrameFault> {
        // `validate` checks finiteness first: NonFinite exactly when a value is NaN or ±∞.
        if f.validate() == Err(FrameFault::NonFinite) {
            return Err(FrameFault::NonFinite);
        }
        Ok(QSensorFrame {
            front: f.front_m.map(q16),
            back: f.back_m.map(q16),
            lane_dev: q16(f.lane_dev_m),
            heading_dev: q16(f.heading_dev_deg),
            speed_front: f.speed_front_m_s.map(q16),
            speed_back: f.speed_back_m_s.map(q16),
            ego_speed: q16(f.ego_speed_m_s),
            counter: f.counter,
        })
    }

    /// The 7 policy features in Q16.16 (the integer network's input format),
    /// in [`SensorFrame::features`]' order.
    pub fn features(&self) -> [i32; FEATURES] {
        let [fl, fc, fr] = self.front;
        let [bl, bc, br] = self.back;
        [fl, fc, fr, bl, bc, br, self.lane_dev]
    }

    /// The speed-aware family's 10 features (see
    /// [`SensorFrame::speed_features`]), Q16.16.
    pub fn speed_features(&self) -> [i32; SPEED_FEATURES] {
        let [a, b, c, d, e, f, g] = self.features();
        let v = self.ego_speed;
        let rel = |s: Option<i32>, gap: i32| s.filter(|_| gap < SENSING_RANGE_Q16).map_or(0, |s| s.saturating_sub(v));
        [a, b, c, d, e, f, g, v, rel(self.speed_front, self.front[1]), rel(self.speed_back, self.back[1])]
    }

    /// Checks every value's range (the limits of [`SensorFrame::validate`],
    /// in Q16.16).
    ///
    /// # Errors
    /// [`FrameFault::OutOfRange`].
    pub fn validate(&self) -> Result<(), FrameFault> {
        const MAX_SPEED: i32 = q16(MAX_SPEED_M_S);
        const MAX_LANE_DEV: i32 = q16(MAX_LANE_DEV_M);
        const MAX_HEADING_DEV: i32 = q16(MAX_HEADING_DEV_DEG);
        let gaps_ok = self.front.iter().chain(&self.back).all(|g| (0..=SENSING_RANGE_Q16).contains(g));
        let speeds = [self.speed_front, self.speed_back];
        let speeds_ok = speeds.into_iter().flatten().chain([self.ego_speed]).all(|v| (0..=MAX_SPEED).contains(&v));
        if gaps_ok
            && speeds_ok
            && self.lane_dev.saturating_abs() <= MAX_LANE_DEV
            && self.heading_dev.saturating_abs() <= MAX_HEADING_DEV
        {
            Ok(())
        } else {
            Err(FrameFault::OutOfRange)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::example_frame;

    #[test]
    fn conversion_keeps_validity_and_features() {
        let f = example_frame();
        let q = QSensorFrame::from_frame(&f).unwrap();
        assert_eq!(q.validate(), Ok(()));
        for (a, b) in q.speed_features().iter().zip(f.speed_features()) {
            assert!((f64::from(*a) / 65536.0 - f64::from(b)).abs() <= 1.0 / 65536.0);
        }
        let mut bad = f;
        bad.front_m[2] = f32::NAN;
        assert_eq!(QSensorFrame::from_frame(&bad), Err(FrameFault::NonFinite));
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
            assert_eq!(QSensorFrame::from_frame(&g).unwrap().validate(), Err(FrameFault::OutOfRange), "{g:?}");
        }
    }
}
