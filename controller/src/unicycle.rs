//! The car's kinematics: a unicycle, integrated by explicit Euler: the host
//! simulator's ego car. The controller's dead reckoning through a sensor
//! outage ([`crate::controller::dead_reckon`]) is the same step written over
//! the controller's arithmetic (lateral position and heading only); in f32
//! it gives this step's bits with [`Libm`] (tested).
//!
//! The step is generic over its sine and cosine ([`Trig`]): libm's
//! ([`Libm`]) are the same bits on every target; the simulator has always
//! taken the host's (`f32::sin`, `f32::cos`), which differ from libm's in
//! the last bit for about one angle in 1 300, so keeping each side's
//! functions keeps every recorded drive and report as it was.

/// Sine and cosine of an angle \[rad\].
pub trait Trig {
    /// `sin(x)`.
    fn sin(x: f32) -> f32;
    /// `cos(x)`.
    fn cos(x: f32) -> f32;
}

/// libm's `sinf` and `cosf`: pure Rust, the same bits on the host and on
/// every Cortex-M target; what the controller uses.
#[derive(Clone, Copy, Debug)]
pub enum Libm {}

impl Trig for Libm {
    fn sin(x: f32) -> f32 {
        libm::sinf(x)
    }
    fn cos(x: f32) -> f32 {
        libm::cosf(x)
    }
}

/// Where the car is on the road and where it points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Position along the road \[m\], in the direction of travel.
    pub x_m: f32,
    /// Lateral position \[m\], increasing to the right (NGSIM's `Local_X`;
    /// the frame's lane deviation has the same sign).
    pub y_m: f32,
    /// Heading relative to the road \[deg\], counter-clockwise (left) positive.
    pub heading_deg: f32,
}

impl Pose {
    /// Moves the pose by one explicit-Euler step of `dt_s` \[s\] at speed
    /// `v_m_s` [m/s] and yaw rate `w_deg_s` [deg/s]: the heading first
    /// (`θ += w·dt`), then the position along the new heading
    /// (`x += v·cos θ·dt`, `y −= v·sin θ·dt`, left of the road being −y).
    pub fn step<T: Trig>(&mut self, v_m_s: f32, w_deg_s: f32, dt_s: f32) {
        self.heading_deg += w_deg_s * dt_s;
        let th = self.heading_deg.to_radians();
        self.x_m += v_m_s * T::cos(th) * dt_s;
        self.y_m -= v_m_s * T::sin(th) * dt_s;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_ahead_then_a_left_turn() {
        let mut p = Pose { x_m: 10.0, y_m: 5.0, heading_deg: 0.0 };
        p.step::<Libm>(20.0, 0.0, 0.1);
        assert_eq!(p, Pose { x_m: 12.0, y_m: 5.0, heading_deg: 0.0 });
        // Turning left (counter-clockwise) moves the car to smaller y.
        p.step::<Libm>(20.0, 10.0, 0.1);
        assert_eq!(p.heading_deg, 1.0);
        assert!(p.y_m < 5.0 && p.x_m > 13.99, "{p:?}");
        // Along the new heading of 1°: 2 m · (cos 1°, −sin 1°).
        let th = 1.0f64.to_radians();
        assert!((f64::from(p.x_m) - (12.0 + 2.0 * th.cos())).abs() < 1e-5, "{p:?}");
        assert!((f64::from(p.y_m) - (5.0 - 2.0 * th.sin())).abs() < 1e-5, "{p:?}");
    }
}
