//! Driving figures: a top view of every policy's trajectory in one episode
//! (paper Fig. 7) and the variances along the road (paper Fig. 6).

use crate::firmware::Mode;
use crate::sim::episode::EpisodeResult;
use crate::sim::world::{GOAL_X_M, LANES, LANE_WIDTH_M, START_X_M};
use anyhow::{anyhow, Result};
use plotters::prelude::*;
use std::path::Path;

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("plotting: {e}")
}

/// Top view: x along the road, y across (lane 1 at the top), one path per policy.
pub fn trajectories(path: &Path, episodes: &[EpisodeResult], names: &[&str]) -> Result<()> {
    let root = BitMapBackend::new(path, (1400, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let road = f32::from(LANES) * LANE_WIDTH_M;
    let mut chart = ChartBuilder::on(&root)
        .caption("Ego trajectories of every policy in one episode (top view; crosses: collisions)", ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(50)
        .build_cartesian_2d(START_X_M - 5.0..GOAL_X_M + 5.0, road..0.0f32)
        .map_err(err)?;
    chart.configure_mesh().x_desc("x along the road [m]").y_desc("y across [m]").disable_mesh().draw().map_err(err)?;
    for l in 0..=LANES {
        let y = f32::from(l) * LANE_WIDTH_M;
        chart.draw_series(LineSeries::new([(START_X_M - 5.0, y), (GOAL_X_M + 5.0, y)], BLACK.mix(0.3))).map_err(err)?;
    }
    for (i, (ep, name)) in episodes.iter().zip(names).enumerate() {
        let colour = Palette99::pick(i).to_rgba();
        let pts: Vec<(f32, f32)> = ep.steps.iter().map(|s| (s.ego.x_m, s.ego.y_m)).collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
            .map_err(err)?
            .label(*name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], colour.stroke_width(2)));
        if ep.collided {
            if let Some(&(x, y)) = pts.last() {
                chart.draw_series(std::iter::once(Cross::new((x, y), 6, colour.stroke_width(3)))).map_err(err)?;
            }
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// Explained, unexplained and total variance (log scale) along the road for
/// one episode, with UALfD's threshold `ln_threshold` (natural log) and the
/// safe-mode ticks shaded.
pub fn variance_along_road(path: &Path, ep: &EpisodeResult, ln_threshold: f32) -> Result<()> {
    let root = BitMapBackend::new(path, (1200, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let series: Vec<(f32, [f32; 3], Mode)> =
        ep.steps.iter().filter_map(|s| s.telemetry.variances.map(|v| (s.ego.x_m, v, s.telemetry.mode))).collect();
    let lo =
        series.iter().flat_map(|s| s.1).filter(|v| *v > 0.0).fold(f32::INFINITY, f32::min).max(1e-8).log10().floor();
    let hi = series.iter().flat_map(|s| s.1).fold(f32::NEG_INFINITY, f32::max).max(1e-6).log10().ceil().max(lo + 1.0);
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("UALfD: variances of the MDN (K = 10) along the road; threshold ln V = {ln_threshold:.2}"),
            ("sans-serif", 20),
        )
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(START_X_M..GOAL_X_M, lo..hi)
        .map_err(err)?;
    chart.configure_mesh().x_desc("x along the road [m]").y_desc("log10 variance").draw().map_err(err)?;
    for &(x, _, mode) in &series {
        if mode == Mode::Safe {
            chart
                .draw_series(std::iter::once(Rectangle::new([(x - 0.6, lo), (x + 0.6, hi)], RED.mix(0.08).filled())))
                .map_err(err)?;
        }
    }
    // Total first, so the explained variance (often nearly all of it) stays visible on top.
    for (i, (name, colour)) in [(2, ("total", BLACK)), (0, ("explained", BLUE)), (1, ("unexplained", GREEN))] {
        let pts = series.iter().map(|s| (s.0, s.1[i].max(1e-12).log10()));
        chart
            .draw_series(LineSeries::new(pts, colour.stroke_width(2)))
            .map_err(err)?
            .label(name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], colour.stroke_width(2)));
    }
    let t = ln_threshold / std::f32::consts::LN_10;
    chart
        .draw_series(LineSeries::new([(START_X_M, t), (GOAL_X_M, t)], RED.stroke_width(1)))
        .map_err(err)?
        .label("threshold (safe mode shaded)")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], RED));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}
