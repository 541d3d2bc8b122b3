//! A minimal ECU firmware around the UALfD controller: the network's weights
//! in flash (default) or loaded into RAM at start-up (`--features ram`), then
//! a 10 Hz loop: read the sensors, tick the controller, command the actuators.
//! The sensor and actuator functions are stubs to replace with the ECU's own.
//!
//! A core with an FPU (hard-float ABI, e.g. `thumbv7em-none-eabihf`) runs the
//! shipped f32 driving network and the f32 tick (`Controller`); any other
//! (e.g. the Cortex-M0, `thumbv6m-none-eabi`) its fixed-point twin and the
//! integer tick (`fixed::QController`): no floating-point operation per tick.
//! With `--features novelty` the controller gates on the shipped feature
//! density (f32 or integer, in flash) at its calibrated threshold.
#![no_std]
#![no_main]

use cortex_m::peripheral::{syst::SystClkSource, SYST};
use cortex_m_rt::entry;
use heapless::HistoryBuffer;
use mdn_core::BlobError;
use panic_halt as _;
use platform::{Command, Net, Telemetry};

/// Core clock [Hz] (the SysTick source): set the ECU's.
const CORE_CLOCK_HZ: u32 = 16_000_000;

/// A core with an FPU: the f32 network, frames and tick.
#[cfg(target_abi = "eabihf")]
mod platform {
    pub use ualfd_controller::{Command, SensorFrame as Frame, Telemetry};
    use ualfd_controller::{Controller, Gate};
    /// The network this core runs.
    pub type Net = mdn_core::PaperNetwork;
    /// The controller, with UALfD's gate at the blob's calibrated threshold.
    #[cfg(not(feature = "novelty"))]
    pub fn controller(net: Option<&'static Net>) -> Controller<'static, Net> {
        Controller::new(net, Gate::UALFD.with_threshold(net.and_then(|n| n.safe_threshold())))
    }
    /// The shipped feature density, in flash (build.rs validated its blob).
    #[cfg(feature = "novelty")]
    static DENSITY: mdn_core::novelty::FeatureDensity<256, 16, 8> = include!(concat!(env!("OUT_DIR"), "/density.rs"));
    /// The network and its density, as the controller's policy.
    #[cfg(feature = "novelty")]
    pub type Policy =
        ualfd_controller::WithNovelty<&'static Net, &'static mdn_core::novelty::FeatureDensity<256, 16, 8>>;
    /// The controller, gating on the density at its calibrated threshold.
    #[cfg(feature = "novelty")]
    pub fn controller(net: Option<&'static Net>) -> Controller<'static, Policy> {
        // build.rs refused a density without a threshold; were it missing, always safe.
        let gate =
            Gate::Novelty { ln_threshold: DENSITY.ln_threshold().unwrap_or(f32::NEG_INFINITY), min_front_gap_m: 1.5 };
        Controller::new_owned(net.map(|net| ualfd_controller::WithNovelty { net, signal: &DENSITY }), gate)
    }
    /// One tick; `None`: no frame arrived.
    #[cfg(not(feature = "novelty"))]
    pub fn tick(c: &mut Controller<'static, Net>, frame: Option<&Frame>) -> Telemetry {
        c.tick(frame)
    }
    /// One tick; `None`: no frame arrived.
    #[cfg(feature = "novelty")]
    pub fn tick(c: &mut Controller<'static, Policy>, frame: Option<&Frame>) -> Telemetry {
        c.tick(frame)
    }
    /// Stub: the frame the sensor fusion delivers this tick (`None`: no frame
    /// arrived). Here a steady drive in the centre of the lane at 25 m/s, a
    /// car 40 m ahead and one 30 m behind at the same speed, the neighbouring
    /// lanes clear, and the alive counter the sensor increments with every frame.
    pub fn read_sensors(counter: u8) -> Option<Frame> {
        Some(Frame {
            front_m: [60.0, 40.0, 60.0],
            back_m: [60.0, 30.0, 60.0],
            lane_dev_m: 0.0,
            heading_dev_deg: 0.0,
            speed_front_m_s: Some(25.0),
            speed_back_m_s: Some(25.0),
            ego_speed_m_s: 25.0,
            counter,
        })
    }
}

/// A core without an FPU: the fixed-point network and the integer tick, on
/// frames in Q16.16 (metres, m/s, degrees · 2^16) as the sensor interface
/// delivers them.
#[cfg(not(target_abi = "eabihf"))]
mod platform {
    use ualfd_controller::fixed::q16::q16;
    use ualfd_controller::fixed::QController;
    pub use ualfd_controller::fixed::{QCommand as Command, QSensorFrame as Frame, QTelemetry as Telemetry};
    use ualfd_controller::Gate;
    /// The network this core runs.
    pub type Net = mdn_core::fixed::QPaperNetwork;
    /// The controller, with UALfD's gate at the blob's calibrated threshold
    /// (stored in Q32; the gate takes its ln and converts it back once, here,
    /// at start-up: the only floating-point steps of this firmware).
    #[cfg(not(feature = "novelty"))]
    pub fn controller(net: Option<&'static Net>) -> QController<'static, Net> {
        let ln = net.and_then(|n| n.safe_threshold_q32()).map(|q| libm::logf(mdn_core::fixed::q32_to_f32(q)));
        QController::new(net, Gate::UALFD.with_threshold(ln))
    }
    /// The shipped integer feature density, in flash.
    #[cfg(feature = "novelty")]
    static DENSITY: mdn_core::novelty::QFeatureDensity<256, 16, 8> = include!(concat!(env!("OUT_DIR"), "/density.rs"));
    /// The network and its density, as the controller's policy.
    #[cfg(feature = "novelty")]
    pub type Policy =
        ualfd_controller::WithNovelty<&'static Net, &'static mdn_core::novelty::QFeatureDensity<256, 16, 8>>;
    /// The controller, gating on the integer density's Q32 score at its
    /// calibrated threshold (ln, converted to Q32 once, here).
    #[cfg(feature = "novelty")]
    pub fn controller(net: Option<&'static Net>) -> QController<'static, Policy> {
        // build.rs refused a density without a threshold; were it missing, always safe.
        let gate =
            Gate::Novelty { ln_threshold: DENSITY.ln_threshold().unwrap_or(f32::NEG_INFINITY), min_front_gap_m: 1.5 };
        QController::new_owned(net.map(|net| ualfd_controller::WithNovelty { net, signal: &DENSITY }), gate)
    }
    /// One tick; `None`: no frame arrived.
    #[cfg(not(feature = "novelty"))]
    pub fn tick(c: &mut QController<'static, Net>, frame: Option<&Frame>) -> Telemetry {
        c.tick(frame)
    }
    /// One tick; `None`: no frame arrived.
    #[cfg(feature = "novelty")]
    pub fn tick(c: &mut QController<'static, Policy>, frame: Option<&Frame>) -> Telemetry {
        c.tick(frame)
    }
    /// Stub: the frame the sensor interface delivers this tick (`None`: no
    /// frame arrived; a frame with invalid signals would be
    /// `QInput::Faulty`). The same steady drive as on an FPU core, in Q16.16.
    pub fn read_sensors(counter: u8) -> Option<Frame> {
        const CLEAR: i32 = q16(60.0);
        const SPEED: i32 = q16(25.0);
        const AHEAD: i32 = q16(40.0);
        const BEHIND: i32 = q16(30.0);
        Some(Frame {
            front_m: [CLEAR, AHEAD, CLEAR],
            back_m: [CLEAR, BEHIND, CLEAR],
            lane_dev_m: 0,
            heading_dev_deg: 0,
            speed_front_m_s: Some(SPEED),
            speed_back_m_s: Some(SPEED),
            ego_speed_m_s: SPEED,
            counter,
        })
    }
}

/// Path (a): the weights as build.rs wrote them, a `static` in flash. No
/// copy, no check at run time (build.rs validated the blob), so no error.
#[cfg(not(feature = "ram"))]
fn network() -> Result<&'static Net, BlobError> {
    static NET: Net = include!(concat!(env!("OUT_DIR"), "/net.rs"));
    Ok(&NET)
}

/// Path (b): the blob as bytes in flash (here `include_bytes!`; on an ECU,
/// e.g. a calibration sector written by the flashing tool), checked and
/// loaded into a RAM `static` at start-up. A bad blob gives its
/// [`BlobError`] (kept for the diagnostic service); the controller then
/// has no network and drives in safe mode.
#[cfg(feature = "ram")]
fn network() -> Result<&'static Net, BlobError> {
    use static_cell::ConstStaticCell;
    static BLOB: &[u8] = include_bytes!(env!("NET_BLOB"));
    // Built at compile time, so never through the stack. `zeroed()` has
    // non-zero fields (unit normalisation, σ_max), so the static is in .data:
    // its initial image costs flash as large as the network.
    static NET: ConstStaticCell<Net> = ConstStaticCell::new(Net::zeroed());
    let net = NET.take();
    net.load_into(BLOB)?;
    Ok(net)
}

#[entry]
fn main() -> ! {
    let (net, load_error) = match network() {
        Ok(net) => (Some(net), None),
        Err(e) => (None, Some(e)),
    };
    let mut controller = platform::controller(net);

    let mut syst = cortex_m::Peripherals::take().map(|p| p.SYST);
    if let Some(syst) = syst.as_mut() {
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(CORE_CLOCK_HZ / 10 - 1); // 100 ms
        syst.clear_current();
        syst.enable_counter();
    }
    let mut diagnostics = Diagnostics { load_error, overruns: 0, recent: HistoryBuffer::new() };
    let mut tick: u8 = 0;
    loop {
        if wait_for_tick(syst.as_mut()) == Tick::Late {
            diagnostics.overruns = diagnostics.overruns.saturating_add(1);
        }
        tick = tick.wrapping_add(1);
        let frame = platform::read_sensors(tick);
        let telemetry = platform::tick(&mut controller, frame.as_ref());
        command_actuators(telemetry.command);
        diagnostics.recent.write(telemetry);
        report_diagnostics(&diagnostics);
    }
}

/// What the diagnostic service can read out.
struct Diagnostics {
    /// Why the blob was refused at start-up (`None`: it loaded, or it is
    /// compiled in); the controller then drives in safe mode.
    load_error: Option<BlobError>,
    /// Ticks whose work (sensors, tick, actuators, diagnostics) outlasted
    /// the 100 ms period: a lower bound, as SysTick's wrap flag cannot tell
    /// one missed period from several.
    overruns: u32,
    /// The last 10 s of telemetry (mode, reason, command, variances), for a
    /// read-out after a hand-over: a fixed-capacity ring, overwriting the
    /// oldest tick.
    recent: HistoryBuffer<Telemetry, RECENT_TICKS>,
}

/// Ticks of telemetry kept for diagnostics: 10 s at 10 Hz.
const RECENT_TICKS: usize = 100;

/// Stub: hands the load error, the overrun count and the recent telemetry
/// to the ECU's diagnostic service (e.g. a UDS read-out after a switch to
/// safe mode; the telemetry oldest first via `oldest_ordered()`).
/// `black_box` stands for the service.
fn report_diagnostics(d: &Diagnostics) {
    core::hint::black_box((d.load_error, d.overruns, d.recent.recent()));
}

/// Whether a tick started on time.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Tick {
    /// The loop waited for the period to end.
    OnTime,
    /// The period had already ended when the loop came to wait: the last
    /// tick's work overran it, and this tick starts late.
    Late,
}

/// Blocks until the next 10 Hz tick; [`Tick::Late`] when the period had
/// already ended (SysTick's wrap flag was set before waiting).
fn wait_for_tick(syst: Option<&mut SYST>) -> Tick {
    let Some(syst) = syst else { return Tick::OnTime };
    if syst.has_wrapped() {
        return Tick::Late;
    }
    while !syst.has_wrapped() {}
    Tick::OnTime
}

/// Stub: sends the speed [m/s] and yaw-rate [deg/s] command (f32, or Q16.16
/// on the integer tick) to the actuators (e.g. on CAN). `black_box` stands for the write, so that the
/// optimiser keeps the tick.
fn command_actuators(command: Command) {
    core::hint::black_box(command);
}
