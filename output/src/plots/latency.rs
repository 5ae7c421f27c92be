//! `latency.png`: per agent, the distribution of the decision time — on the wall clock and
//! in the agent thread's CPU time, which preemption does not inflate — and of the
//! observation → publish span, as percentile bars on a log axis (a thick bar p50–p99, a thin
//! whisker to the maximum, ticks at p90 and p99.9).

use std::path::{Path, PathBuf};

use hawk_model::msg::LatencyStats;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::style::{uav_colour, CAPTION_PX, LABEL_PX, TITLE_PX};
use super::{register_fonts, PlotError, FONT};
use crate::summary::LatencySection;

/// File name of the figure.
pub const LATENCY_FILE: &str = "latency.png";

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// Smallest value on the log axis (µs): below a nanosecond-clock's resolution anyway.
const FLOOR_US: f64 = 0.01;

fn clamp(x: f64) -> f64 {
    if x.is_finite() {
        x.max(FLOOR_US)
    } else {
        FLOOR_US
    }
}

/// The log axis that shows every bar of `panels` (one shared axis makes panels comparable).
fn axis(panels: &[&[(u32, LatencyStats)]]) -> (f64, f64) {
    let rows = || panels.iter().flat_map(|p| p.iter());
    let lo = rows()
        .filter(|(_, s)| s.count > 0)
        .map(|(_, s)| clamp(s.p50))
        .fold(f64::INFINITY, f64::min);
    let hi = rows().map(|(_, s)| clamp(s.max)).fold(FLOOR_US, f64::max);
    let lo = if lo.is_finite() { lo / 2.0 } else { FLOOR_US };
    (lo, (hi * 2.0).max(lo * 10.0))
}

/// One panel: a percentile bar per agent, on the log axis `lo..hi`.
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    rows: &[(u32, LatencyStats)],
    (lo, hi): (f64, f64),
) -> DrawResult<DB> {
    let n = rows.len().max(1) as f64;
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, CAPTION_PX))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(78)
        .build_cartesian_2d(-0.5..(n - 0.5), (lo..hi).log_scale())?;
    let ids: Vec<u32> = rows.iter().map(|(id, _)| *id).collect();
    chart
        .configure_mesh()
        .x_desc("UAV")
        .y_desc("µs (log)")
        .x_labels(rows.len().clamp(1, 32))
        .x_label_formatter(&|x| {
            let i = x.round();
            if (x - i).abs() < 0.01 && i >= 0.0 {
                ids.get(i as usize)
                    .map_or(String::new(), |id| id.to_string())
            } else {
                String::new()
            }
        })
        .y_label_formatter(&|y| {
            if *y >= 1.0 {
                format!("{y:.0}")
            } else {
                format!("{y:.2}")
            }
        })
        .label_style((FONT, LABEL_PX))
        .axis_desc_style((FONT, LABEL_PX))
        .light_line_style(BLACK.mix(0.05))
        .bold_line_style(BLACK.mix(0.15))
        .draw()?;
    for (i, (_, s)) in rows.iter().enumerate() {
        if s.count == 0 {
            continue;
        }
        let x = i as f64;
        let c = uav_colour(i);
        let w = 0.3;
        chart.draw_series([PathElement::new(
            vec![(x, clamp(s.p50)), (x, clamp(s.max))],
            c.stroke_width(1),
        )])?;
        chart.draw_series([Rectangle::new(
            [(x - w, clamp(s.p50)), (x + w, clamp(s.p99))],
            c.mix(0.6).filled(),
        )])?;
        for (q, width) in [(s.p50, 3), (s.p90, 1), (s.p999, 1), (s.max, 1)] {
            chart.draw_series([PathElement::new(
                vec![(x - w, clamp(q)), (x + w, clamp(q))],
                BLACK.stroke_width(width),
            )])?;
        }
    }
    Ok(())
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, lat: &LatencySection) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let area = root.titled(
        "Decision latency per UAV: bar p50–p99, marks p90 / p99.9 / max",
        (FONT, TITLE_PX).into_font().style(FontStyle::Bold),
    )?;
    let panels = area.split_evenly((1, 3));
    let of = |f: fn(&crate::summary::AgentLatency) -> LatencyStats| -> Vec<(u32, LatencyStats)> {
        lat.agents.iter().map(|a| (a.id, f(a))).collect()
    };
    let (wall, cpu, o2p) = (
        of(|a| a.timings.decide),
        of(|a| a.timings.decide_cpu),
        of(|a| a.timings.observe_to_publish),
    );
    // The two clocks of the same decisions on one axis.
    let decide_axis = axis(&[&wall, &cpu]);
    panel(
        &panels[0],
        "decide, wall clock (all layers + own dynamics)",
        &wall,
        decide_axis,
    )?;
    // Empty (no bars) where the platform has no thread CPU clock.
    panel(
        &panels[1],
        "decide, thread CPU time (no preemption)",
        &cpu,
        decide_axis,
    )?;
    panel(
        &panels[2],
        "observation → state published",
        &o2p,
        axis(&[&o2p]),
    )
}

/// Renders `latency.png` into `dir`; returns its path.
pub fn render_latency(
    dir: &Path,
    lat: &LatencySection,
    size: (u32, u32),
) -> Result<PathBuf, PlotError> {
    register_fonts()?;
    let path = dir.join(LATENCY_FILE);
    let drawn = {
        let root = BitMapBackend::new(&path, size).into_drawing_area();
        draw(&root, lat)
            .and_then(|()| root.present())
            .map_err(|e| e.to_string())
    };
    drawn.map_err(|message| PlotError::Draw {
        path: path.clone(),
        message,
    })?;
    Ok(path)
}
