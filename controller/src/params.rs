//! The controller's parameters in SI units (m, s, m/s, m/s², deg, deg/s),
//! in one place: the car's limits and the control period, the frame's
//! physical ranges, the safe controller's gaps, the tick's hold and filter,
//! and the plausibility tolerances. Every arithmetic converts them once
//! ([`crate::scalar::Constants`]); the modules that use them re-export them.

/// Largest yaw rate either controller commands [deg/s].
pub const W_MAX_DEG_S: f32 = 30.0;
/// Speed of the learned policies: 90 km/h [m/s].
pub const CRUISE_SPEED_M_S: f32 = 25.0;
/// Control period \[s\] (10 Hz).
pub const TICK_S: f32 = 0.1;
/// Largest acceleration of the car [m/s²]: a passenger car's full throttle at
/// highway speed (0–100 km/h in about 9 s). Both controllers command speeds
/// reachable within it, and the simulated car is limited to it.
pub const ACCEL_MAX_M_S2: f32 = 3.0;
/// Largest deceleration of the car [m/s²]: an emergency stop on dry asphalt
/// (about 0.8 g). The gates plan with it; the simulated car is limited to it.
pub const DECEL_MAX_M_S2: f32 = 8.0;
/// Comfortable deceleration [m/s²] (IDM's usual comfortable braking): the
/// safe controller brakes harder only when its stopping cap needs it. (The
/// simulator's judge has its own hard-braking threshold and imports none of
/// these constants.)
pub const DECEL_COMFORT_M_S2: f32 = 3.0;

/// Sensing range of the gap features \[m\]: a gap with no car within it reads this.
pub const SENSING_RANGE_M: f32 = 60.0;
/// Largest plausible |lateral deviation| \[m\]: beyond two lane widths (12 ft
/// each) the sensor is wrong.
pub const MAX_LANE_DEV_M: f32 = 7.5;
/// Largest plausible |heading deviation| \[deg\].
pub const MAX_HEADING_DEV_DEG: f32 = 90.0;
/// Largest plausible speed of the ego or a neighbouring car [m/s].
pub const MAX_SPEED_M_S: f32 = 60.0;

/// Gap below which the safe controller reacts to the car ahead or behind \[m\];
/// also the gap its comfortable-braking cap keeps to the car ahead.
pub const SAFE_GAP_M: f32 = 3.0;
/// Gap its emergency-braking cap keeps to the car ahead \[m\].
pub const EMERGENCY_GAP_M: f32 = 1.0;
/// How far ahead the speed-aware family's rear floor looks at the car
/// behind \[s\] (`control::rear_floor`). A power of two: the f32 tick
/// multiplies by its reciprocal, which is then exact.
pub const REAR_HORIZON_S: f32 = 2.0;
/// Gap the rear floor keeps to the car behind over that horizon \[m\].
pub const REAR_GAP_M: f32 = SAFE_GAP_M;

/// Ticks the gate must stay clear after a safe tick before the learned
/// policy drives again (0.5 s at 10 Hz).
pub const SAFE_HOLD_TICKS: u8 = 5;
/// Time constant of the lane-speed estimate \[s\] (see `Controller`).
pub const LANE_SPEED_TAU_S: f32 = 2.0;
/// Implausible frames in a row the safe controller bridges on the last
/// plausible frame, dead-reckoned (0.3 s); beyond, it drives on the newest.
pub const IMPLAUSIBLE_DEAD_RECKON_TICKS: u8 = 3;

/// Width of a lane \[m\] (12 ft, the US-101's and the simulator's).
pub const LANE_WIDTH_M: f32 = 12.0 * 0.3048;
/// Measurement tolerance of a gap \[m\] beyond what the cars' motion explains.
pub const GAP_TOLERANCE_M: f32 = 1.0;
/// Measurement tolerance of the lateral deviation [m per elapsed tick]
/// beyond what the ego's own motion explains.
pub const LANE_DEV_TOLERANCE_M: f32 = 0.15;

#[cfg(test)]
mod tests {
    /// 12 ft, 0.3048 m each.
    #[test]
    fn a_lane_is_twelve_feet() {
        assert!((super::LANE_WIDTH_M - 3.6576).abs() < 1e-6);
    }
}
