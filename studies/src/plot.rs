//! Driving figures: a top view of every policy's trajectory in one episode
//! (paper Fig. 7), the variances along the road (paper Fig. 6), and pictures
//! of one episode: stacked snapshots of the road at a few instants (as the
//! paper's driving snapshots) and an animated GIF.

use anyhow::{anyhow, bail, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use ualfd_controller::{Mode, TICK_S};
use ualfd_simulator::episode::{EpisodeResult, Step};
use ualfd_simulator::world::{lane_of, Vehicle, GOAL_X_M, LANES, LANE_WIDTH_M, ROAD_LENGTH_M, START_X_M};

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("plotting: {e}")
}

/// Top view: x along the road, y across (lane 1 at the top), one path per policy.
pub fn trajectories(path: &Path, episodes: &[EpisodeResult], names: &[&str]) -> Result<()> {
    let root = mdn_train::figure::canvas(path, (1400, 420))?;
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
    let root = mdn_train::figure::canvas(path, (1200, 420))?;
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

/// Colour of the ego and its path in learned mode.
const LEARNED: RGBColor = RGBColor(31, 119, 180);
/// Colour of the ego and its path in safe mode.
const SAFE: RGBColor = RGBColor(214, 39, 40);
/// Colour of the other vehicles.
const TRAFFIC: RGBColor = RGBColor(85, 85, 100);
/// Colour of the road surface.
const ROAD: RGBColor = RGBColor(205, 205, 205);

/// Road shown around the ego in an episode picture \[m\]: behind it, ahead of it.
const WINDOW_M: (f32, f32) = (40.0, 80.0);
/// Panels of [`episode_snapshots`].
const SNAPSHOTS: usize = 4;
/// Frame size of [`episode_gif`] [pixels]: encoding (a palette fitted to
/// every frame) costs in proportion to the pixels.
const GIF_SIZE: (u32, u32) = (760, 270);
/// Ticks per frame of [`episode_gif`] (shown in real time: 0.3 s a frame).
const GIF_TICKS: usize = 3;

fn mode_colour(mode: Mode) -> RGBColor {
    match mode {
        Mode::Learned => LEARNED,
        Mode::Safe => SAFE,
    }
}

fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::Learned => "learned",
        Mode::Safe => "safe",
    }
}

/// Time after step `i` \[s\] (each step is the state after its tick).
fn time_s(i: usize) -> f32 {
    (i + 1) as f32 * TICK_S
}

/// The checks both episode pictures need: a step for every traffic frame,
/// at least one, and finite positions.
fn check_episode(steps: &[Step], traffic: &[Vec<Vehicle>]) -> Result<()> {
    if steps.is_empty() {
        bail!("plotting: the episode has no steps");
    }
    if traffic.len() != steps.len() {
        bail!("plotting: {} steps but {} traffic frames (one per step needed)", steps.len(), traffic.len());
    }
    for (i, (s, cars)) in steps.iter().zip(traffic).enumerate() {
        let e = s.ego;
        if !(e.x_m.is_finite() && e.y_m.is_finite() && e.heading_deg.is_finite()) {
            bail!(
                "plotting: step {i}: the ego is not at a finite position ({}, {}, {} deg)",
                e.x_m,
                e.y_m,
                e.heading_deg
            );
        }
        if let Some(c) = cars.iter().find(|c| ![c.front_m, c.y_m, c.length_m, c.width_m].iter().all(|v| v.is_finite()))
        {
            bail!("plotting: step {i}: vehicle {} is not at a finite position", c.id);
        }
    }
    Ok(())
}

/// The title and, below it, `status` in a strip of `area`.
fn header<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, title: &str, status: &str) -> Result<()> {
    area.draw(&Text::new(title.to_string(), (10, 5), ("sans-serif", 18).into_font())).map_err(err)?;
    if !status.is_empty() {
        area.draw(&Text::new(status.to_string(), (10, 27), ("sans-serif", 15).into_font())).map_err(err)?;
    }
    Ok(())
}

/// The legend (path colours by mode, the ego, the traffic), right-aligned
/// in `area` with its middle at pixel row `y`; `short`: one-word labels.
/// Returns its left edge.
fn legend<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, y: i32, short: bool) -> Result<i32> {
    let items: [(&str, &str, RGBColor, bool); 4] = [
        ("learned mode", "learned", LEARNED, false),
        ("safe mode", "safe", SAFE, false),
        ("ego (mode colour)", "ego", LEARNED, true),
        ("traffic", "traffic", TRAFFIC, true),
    ];
    let font = TextStyle::from(("sans-serif", 14).into_font());
    let (swatch, gap) = (22, 16);
    let widths: Vec<i32> = items
        .iter()
        .map(|&(long, one, ..)| {
            let label = if short { one } else { long };
            area.estimate_text_size(label, &font).map(|(w, _)| swatch + 6 + w as i32 + gap).map_err(err)
        })
        .collect::<Result<_>>()?;
    let left = area.dim_in_pixel().0 as i32 - widths.iter().sum::<i32>() - 10 + gap;
    let mut x = left;
    for (&(long, one, colour, boxed), w) in items.iter().zip(widths) {
        if boxed && colour == LEARNED {
            // The ego takes the colour of its mode: half a swatch of each.
            area.draw(&Rectangle::new([(x, y - 5), (x + swatch / 2, y + 5)], LEARNED.filled())).map_err(err)?;
            area.draw(&Rectangle::new([(x + swatch / 2, y - 5), (x + swatch, y + 5)], SAFE.filled())).map_err(err)?;
        } else if boxed {
            area.draw(&Rectangle::new([(x, y - 5), (x + swatch, y + 5)], colour.filled())).map_err(err)?;
        } else {
            area.draw(&PathElement::new(vec![(x, y), (x + swatch, y)], colour.stroke_width(3))).map_err(err)?;
        }
        let label = if short { one } else { long };
        area.draw(&Text::new(label, (x + swatch + 6, y - 8), font.clone())).map_err(err)?;
        x += w;
    }
    Ok(left)
}

/// A top view of the road over `x0..x1` (lane 1 at the top) at step `i`:
/// lane markings, start and goal lines, the traffic of `cars`, the ego's
/// path so far coloured by mode, and the ego's rotated box.
fn road_view<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    steps: &[Step],
    cars: &[Vehicle],
    i: usize,
    (x0, x1): (f32, f32),
    caption: Option<&str>,
) -> Result<()> {
    let road = f32::from(LANES) * LANE_WIDTH_M;
    let mut builder = ChartBuilder::on(area);
    if let Some(c) = caption {
        builder.caption(c, ("sans-serif", 15));
    }
    let mut chart = builder
        .margin(6)
        .x_label_area_size(30)
        .y_label_area_size(45)
        .build_cartesian_2d(x0..x1, road + 0.8..-0.8f32)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x along the road [m]")
        .y_desc("y [m]")
        .x_labels(12)
        .y_labels(4)
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_label_formatter(&|y| format!("{y:.0}"))
        .draw()
        .map_err(err)?;
    chart.draw_series(std::iter::once(Rectangle::new([(x0, 0.0), (x1, road)], ROAD.filled()))).map_err(err)?;
    // Dashed lane markings (3 m dash, 9 m gap, fixed to the road so they move past the ego).
    // Counted, not walked until x1: far from the road, x + 12 may equal x in f32.
    let first = (x0 / 12.0).floor() * 12.0;
    let count = ((x1 - first) / 12.0).ceil().clamp(0.0, 100.0) as usize;
    let dashes = (1..LANES).flat_map(|l| {
        let y = f32::from(l) * LANE_WIDTH_M;
        (0..count).map(move |k| first + 12.0 * k as f32).filter_map(move |a| {
            let (a, b) = (a.max(x0), (a + 3.0).min(x1));
            (a < b).then(|| PathElement::new(vec![(a, y), (b, y)], WHITE.stroke_width(2)))
        })
    });
    chart.draw_series(dashes).map_err(err)?;
    for y in [0.0, road] {
        chart.draw_series(LineSeries::new([(x0, y), (x1, y)], BLACK.stroke_width(2))).map_err(err)?;
    }
    for (x, name, colour) in [
        (START_X_M, "start", GREEN),
        (GOAL_X_M, "goal", GREEN),
        (0.0, "road start", BLACK),
        (ROAD_LENGTH_M, "road end", BLACK),
    ] {
        if (x0..=x1).contains(&x) {
            chart.draw_series(LineSeries::new([(x, 0.0), (x, road)], colour.stroke_width(2))).map_err(err)?;
            chart
                .draw_series(std::iter::once(Text::new(name, (x + 0.5, 0.3), ("sans-serif", 12).into_font())))
                .map_err(err)?;
        }
    }
    let lanes = (1..=LANES).map(|l| {
        Text::new(format!("lane {l}"), (x0 + 0.4, (f32::from(l) - 0.85) * LANE_WIDTH_M), ("sans-serif", 11).into_font())
    });
    chart.draw_series(lanes).map_err(err)?;
    // Traffic, cut to the window.
    let visible = cars.iter().filter(|c| c.front_m > x0 && c.rear_m() < x1);
    let boxes =
        visible.map(|c| [(c.rear_m().max(x0), c.y_m - c.width_m / 2.0), (c.front_m.min(x1), c.y_m + c.width_m / 2.0)]);
    chart.draw_series(boxes.map(|b| Rectangle::new(b, TRAFFIC.filled()))).map_err(err)?;
    // The path so far, from its last point before the window, in runs of one mode.
    let clamp = |s: &Step| (s.ego.x_m.clamp(x0, x1), s.ego.y_m);
    let from = steps[..=i].iter().rposition(|s| s.ego.x_m < x0).unwrap_or(0);
    let mut run = vec![clamp(&steps[from])];
    let mut mode = steps[from].telemetry.mode;
    for s in &steps[from + 1..=i] {
        if s.telemetry.mode != mode {
            let last = *run.last().expect("a run holds its first point");
            chart
                .draw_series(LineSeries::new(
                    std::mem::replace(&mut run, vec![last]),
                    mode_colour(mode).stroke_width(3),
                ))
                .map_err(err)?;
            mode = s.telemetry.mode;
        }
        run.push(clamp(s));
    }
    chart.draw_series(LineSeries::new(run, mode_colour(mode).stroke_width(3))).map_err(err)?;
    // The ego's rotated box, in the colour of its mode at this instant.
    let ego = steps[i].ego;
    let corners: Vec<(f32, f32)> = ego.corners().iter().map(|&(x, y)| (x.clamp(x0, x1), y)).collect();
    chart
        .draw_series(std::iter::once(Polygon::new(corners.clone(), mode_colour(steps[i].telemetry.mode).filled())))
        .map_err(err)?;
    let mut outline = corners.clone();
    outline.push(corners[0]);
    chart.draw_series(std::iter::once(PathElement::new(outline, BLACK.stroke_width(1)))).map_err(err)?;
    Ok(())
}

/// "t = … s, x = … m, lane …, … mode, … of … ticks safe so far" for step `i`.
fn status(steps: &[Step], i: usize) -> String {
    let s = &steps[i];
    let safe = steps[..=i].iter().filter(|s| s.telemetry.mode == Mode::Safe).count();
    let lane = lane_of(s.ego.y_m).map_or("off the road".to_string(), |l| format!("lane {l}"));
    format!(
        "t = {:.1} s   ego x = {:.0} m, {lane}, heading {:+.1} deg   {} mode   ({safe} of {} ticks safe so far)",
        time_s(i),
        s.ego.x_m,
        // Rounded first, so that a heading of -0.01 deg reads +0.0.
        (s.ego.heading_deg * 10.0).round() / 10.0 + 0.0,
        mode_name(s.telemetry.mode),
        i + 1
    )
}

/// The GIF's shorter status line (text is most of a GIF frame's bytes):
/// "t = … s of … s, … mode, lane …, … safe ticks so far".
fn short_status(steps: &[Step], i: usize) -> String {
    let s = &steps[i];
    let safe = steps[..=i].iter().filter(|s| s.telemetry.mode == Mode::Safe).count();
    let lane = lane_of(s.ego.y_m).map_or("off the road".to_string(), |l| format!("lane {l}"));
    format!(
        "t = {:.1} s of {:.1} s   {} mode   {lane}   {safe} safe ticks so far",
        time_s(i),
        time_s(steps.len() - 1),
        mode_name(s.telemetry.mode)
    )
}

/// Snapshots of one episode, as the paper's driving snapshots: a PNG of
/// `SNAPSHOTS` stacked panels (fewer for a shorter episode), each a top
/// view of 120 m of road around the ego (x along the road, lane 1 at the
/// top) at an instant spread over the episode (at a quarter, half,
/// three quarters and the end): the traffic boxes at that instant, the ego's
/// rotated box, and its path so far coloured by mode, with the time, place
/// and mode in each panel's label.
///
/// `traffic[i]` are the vehicles at the time of `steps[i]` (as
/// `world::vehicles_without(rec, start + i + 1, None)`).
///
/// # Errors
/// No steps, `traffic.len() != steps.len()`, a non-finite position (nothing
/// is written then), or a drawing or I/O error.
pub fn episode_snapshots(path: &Path, steps: &[Step], traffic: &[Vec<Vehicle>], title: &str) -> Result<()> {
    check_episode(steps, traffic)?;
    let n = steps.len();
    let panels = SNAPSHOTS.min(n);
    let (head_px, panel_px) = (40, 215);
    let root = mdn_train::figure::canvas(path, (1400, head_px + panels as u32 * panel_px))?;
    root.fill(&WHITE).map_err(err)?;
    let (head, body) = root.split_vertically(head_px);
    header(&head, title, "")?;
    legend(&head, 16, false)?;
    for (k, area) in body.split_evenly((panels, 1)).iter().enumerate() {
        let i = ((k + 1) * n).div_ceil(panels) - 1;
        let x = steps[i].ego.x_m;
        road_view(area, steps, &traffic[i], i, (x - WINDOW_M.0, x + WINDOW_M.1), Some(&status(steps, i)))?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// An animated GIF of one episode: a 120 m window of road following the
/// ego (as in [`episode_snapshots`]), one frame every `GIF_TICKS` ticks
/// and the last tick, played in real time, with the time, place and mode
/// above and a timeline of the modes so far below.
///
/// A 60 s episode (201 frames of 760 x 270 pixels) is about 2.2 MB (test
/// `sixty_second_episode_pictures_stay_small`); its writing time is in
/// `cargo bench -p ualfd-studies --bench sim`, most of it plotters fitting a
/// palette to every frame.
///
/// # Errors
/// As [`episode_snapshots`].
pub fn episode_gif(path: &Path, steps: &[Step], traffic: &[Vec<Vehicle>], title: &str) -> Result<()> {
    check_episode(steps, traffic)?;
    let n = steps.len();
    let (w, h) = GIF_SIZE;
    let (head_px, bar_px) = (50, 22);
    let delay_ms = (GIF_TICKS as f32 * TICK_S * 1000.0).round() as u32;
    let root = BitMapBackend::gif(path, (w, h), delay_ms).map_err(err)?.into_drawing_area();
    let mut frames: Vec<usize> = (0..n).step_by(GIF_TICKS).collect();
    if frames.last() != Some(&(n - 1)) {
        frames.push(n - 1);
    }
    for i in frames {
        root.fill(&WHITE).map_err(err)?;
        let (head, rest) = root.split_vertically(head_px);
        let (view, bar) = rest.split_vertically(h - head_px - bar_px);
        header(&head, title, &short_status(steps, i))?;
        // Below the road: a timeline of the modes so far, and the legend.
        let bar_x0 = 55;
        let bar_w = legend(&bar, 10, true)? - 20 - bar_x0;
        let column = |i: usize| bar_x0 + (i as i64 * i64::from(bar_w) / n as i64) as i32;
        let x = steps[i].ego.x_m;
        road_view(&view, steps, &traffic[i], i, (x - WINDOW_M.0, x + WINDOW_M.1), None)?;
        bar.draw(&Rectangle::new([(bar_x0, 4), (bar_x0 + bar_w, 16)], RGBColor(230, 230, 230).filled()))
            .map_err(err)?;
        let mut start = 0;
        for j in 1..=i + 1 {
            if j == i + 1 || steps[j].telemetry.mode != steps[start].telemetry.mode {
                let colour = mode_colour(steps[start].telemetry.mode);
                bar.draw(&Rectangle::new(
                    [(column(start), 4), (column(j).max(column(start) + 1), 16)],
                    colour.filled(),
                ))
                .map_err(err)?;
                start = j;
            }
        }
        bar.draw(&Text::new("mode", (8, 3), ("sans-serif", 13).into_font())).map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ualfd_controller::{Command, Reason, Telemetry};
    use ualfd_simulator::world::{lane_centre_m, Ego, EGO_LENGTH_M};

    /// A straight drive at `v` m/s for `ticks` ticks in lane 3, a lane change
    /// to lane 2 from 2 s to 5 s with safe mode from 3 s to 4.5 s, among ten
    /// cars that keep their lanes at 0.8–1.1 times the ego's speed.
    // `..Ego::at_start()` fills the fields a test does not set (a speed is
    // being added to `Ego`); until then it updates nothing.
    #[allow(clippy::needless_update)]
    fn synthetic(ticks: usize, v: f32) -> (Vec<Step>, Vec<Vec<Vehicle>>) {
        // (id, front ahead of the start [m], lane, speed / ego speed, length [m])
        let cars = [
            (1, 40.0, 2, 0.85, 4.5),
            (2, 70.0, 3, 0.95, 4.8),
            (3, -5.0, 4, 0.9, 14.0),
            (4, 20.0, 1, 1.05, 4.2),
            (5, 10.0, 5, 0.8, 4.6),
            (6, 100.0, 1, 0.9, 4.4),
            (7, 55.0, 4, 1.0, 4.7),
            (8, -30.0, 3, 1.1, 4.5),
            (9, 120.0, 5, 0.95, 12.0),
            (10, 90.0, 2, 1.0, 4.3),
        ];
        let (from, to) = (lane_centre_m(3), lane_centre_m(2));
        (0..ticks)
            .map(|i| {
                let t = time_s(i);
                let u = ((t - 2.0) / 3.0).clamp(0.0, 1.0);
                let y = from + (to - from) * (3.0 - 2.0 * u) * u * u;
                let dy = if (0.0..1.0).contains(&u) { (to - from) * 6.0 * u * (1.0 - u) / 3.0 } else { 0.0 };
                let ego = Ego {
                    x_m: START_X_M + EGO_LENGTH_M / 2.0 + v * t,
                    y_m: y,
                    heading_deg: (-dy / v).atan().to_degrees(),
                    ..Ego::at_start()
                };
                let safe = (3.0..4.5).contains(&t);
                let telemetry = Telemetry {
                    mode: if safe { Mode::Safe } else { Mode::Learned },
                    reason: if safe { Reason::Uncertain } else { Reason::Confident },
                    variances: Some([0.1, 0.01, 0.11]),
                    command: Command { v_m_s: v, w_deg_s: 0.0 },
                    inference_error: None,
                };
                let traffic = cars
                    .iter()
                    .map(|&(id, x, lane, share, length)| Vehicle {
                        id,
                        front_m: START_X_M + x + share * v * t,
                        y_m: lane_centre_m(lane),
                        length_m: length,
                        width_m: if length > 10.0 { 2.5 } else { 1.8 },
                        speed_m_s: share * v,
                    })
                    .collect();
                (Step { frame: None, ego, telemetry }, traffic)
            })
            .unzip()
    }

    /// The number of images in a GIF, walking its blocks.
    fn gif_frames(b: &[u8]) -> usize {
        let table = |flags: u8| if flags & 0x80 != 0 { 3 << ((flags & 7) + 1) } else { 0 };
        let skip_sub_blocks = |mut at: usize| {
            while b[at] != 0 {
                at += 1 + b[at] as usize;
            }
            at + 1
        };
        let (mut at, mut images) = (13 + table(b[10]), 0);
        loop {
            match b[at] {
                0x21 => at = skip_sub_blocks(at + 2),
                0x2c => {
                    images += 1;
                    at = skip_sub_blocks(at + 10 + table(b[at + 9]) + 1);
                }
                0x3b => return images,
                other => panic!("byte {at}: block 0x{other:02x}"),
            }
        }
    }

    #[test]
    fn episode_pictures_are_written() {
        let tmp = tempfile::tempdir().unwrap();
        let out = |name: &str| tmp.path().join(name);
        let (steps, traffic) = synthetic(80, 15.0);
        assert!(steps.iter().any(|s| s.telemetry.mode == Mode::Safe) && lane_of(steps[79].ego.y_m) == Some(2));
        let png = out("snapshots.png");
        episode_snapshots(&png, &steps, &traffic, "synthetic: lane change with safe ticks").unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "not a PNG");
        let be = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap());
        assert_eq!((be(16), be(20)), (1400, 40 + 4 * 215), "IHDR size");
        assert!(bytes.len() > 20_000, "{} bytes", bytes.len());

        let gif = out("episode.gif");
        episode_gif(&gif, &steps, &traffic, "synthetic").unwrap();
        let bytes = std::fs::read(&gif).unwrap();
        assert!(bytes.starts_with(b"GIF89a"), "not a GIF");
        let le = |at: usize| u16::from_le_bytes([bytes[at], bytes[at + 1]]);
        assert_eq!((u32::from(le(6)), u32::from(le(8))), GIF_SIZE, "logical screen size");
        // 28 frames: every third of the 80 ticks (0, 3, …, 78) and the last.
        assert_eq!(gif_frames(&bytes), 28);
        assert!(bytes.len() > 28 * 2_000, "{} bytes", bytes.len());

        // Far from the road (where x + 12 m == x in f32) the pictures are still drawn.
        let mut far = steps[..2].to_vec();
        far.iter_mut().for_each(|s| s.ego.x_m = 1e12);
        let far_png = out("far.png");
        episode_snapshots(&far_png, &far, &traffic[..2], "far").unwrap();
        assert!(far_png.exists());
        // A one-step episode has one panel.
        let one = out("one.png");
        episode_snapshots(&one, &steps[..1], &traffic[..1], "one").unwrap();
        let bytes = std::fs::read(&one).unwrap();
        assert!(bytes.starts_with(b"\x89PNG"));
        assert_eq!(u32::from_be_bytes(bytes[20..24].try_into().unwrap()), 40 + 215, "one panel");
    }

    #[test]
    fn empty_mismatched_or_non_finite_episodes_are_errors() {
        let tmp = tempfile::tempdir().unwrap();
        let out = |name: &str| tmp.path().join(name);
        let (steps, traffic) = synthetic(10, 15.0);
        let png = out("bad.png");
        let gif = out("bad.gif");
        let mut nan = steps.clone();
        nan[4].ego.y_m = f32::NAN;
        let mut nan_car = traffic.clone();
        nan_car[2][1].front_m = f32::INFINITY;
        type Case<'a> = (&'a [Step], &'a [Vec<Vehicle>], &'a str);
        let cases: [Case; 5] = [
            (&[], &[], "no steps"),
            (&steps, &traffic[..9], "10 steps but 9 traffic frames"),
            (&steps[..3], &traffic, "3 steps but 10 traffic frames"),
            (&nan, &traffic, "step 4: the ego is not at a finite position"),
            (&steps, &nan_car, "step 2: vehicle 2 is not at a finite position"),
        ];
        for (s, t, why) in cases {
            for e in [episode_snapshots(&png, s, t, "bad"), episode_gif(&gif, s, t, "bad")] {
                let e = e.unwrap_err().to_string();
                assert!(e.contains(why), "{e}");
            }
            assert!(!png.exists() && !gif.exists(), "{why}: a file was written");
        }
    }

    /// A 60 s episode's GIF stays under 3 MB (its writing time is in
    /// `cargo bench -p ualfd-studies --bench sim`).
    #[test]
    fn sixty_second_episode_pictures_stay_small() {
        type Picture = fn(&Path, &[Step], &[Vec<Vehicle>], &str) -> Result<()>;
        let tmp = tempfile::tempdir().unwrap();
        let (steps, traffic) = synthetic(600, 7.0);
        for (name, f) in [("snapshots60.png", episode_snapshots as Picture), ("episode60.gif", episode_gif)] {
            let p = tmp.path().join(name);
            f(&p, &steps, &traffic, "synthetic 60 s episode").unwrap();
            let len = std::fs::metadata(&p).unwrap().len();
            assert!(len < 3_000_000, "{name}: {len} bytes");
        }
    }
}
