//! Figure 6: trajectories of UAVs, threats and targets, in 3D and seen from above.
//!
//! The frame is z-down with x north and y east. plotters' 3D axes (X, Y up, Z) are
//! right-handed, so the 3D view plots (north, altitude = −z, east); the top view puts east to
//! the right and north up. Both are then views from above, not mirror images (the (x, y) plane
//! drawn with x right and y up would be seen from below).

use plotters::coord::Shift;
use plotters::prelude::*;

use super::data::{span, thin, RunData};
use super::legend::{self, Entry, Swatch};
use super::style::{label_counts, uav_colour, CAPTION_PX, LABEL_PX, TARGET, THREAT, TITLE_PX};
use super::FONT;

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// Samples per drawn path. Trajectories are smooth; more samples only make sub-pixel
/// segments whose rounding shows as a ragged line.
const PATH_POINTS: usize = 500;

/// (east, north, altitude) in km of a z-down position.
fn enu_km(p: &[f64; 3]) -> (f64, f64, f64) {
    (p[1] / 1000.0, p[0] / 1000.0, -p[2] / 1000.0)
}

/// Every position of the run, in km.
fn all_points<'a>(run: &'a RunData) -> impl Iterator<Item = (f64, f64, f64)> + 'a {
    let uav = run
        .uavs
        .iter()
        .flat_map(|s| s.rows.iter().map(|r| enu_km(&r.pos)));
    let obj = run
        .threats
        .iter()
        .chain(&run.targets)
        .flat_map(|s| s.rows.iter().map(|r| enu_km(&r.pos)));
    uav.chain(obj)
}

/// Widens the shorter of two ranges so that one km spans as many pixels on both axes.
fn equal_aspect(h: (f64, f64), v: (f64, f64), px: (u32, u32)) -> ((f64, f64), (f64, f64)) {
    let (pw, ph) = (f64::from(px.0.max(1)), f64::from(px.1.max(1)));
    let (hw, vw) = (h.1 - h.0, v.1 - v.0);
    let scale = (hw / pw).max(vw / ph);
    let grow = |r: (f64, f64), want: f64| {
        let extra = (want - (r.1 - r.0)).max(0.0) / 2.0;
        (r.0 - extra, r.1 + extra)
    };
    (grow(h, scale * pw), grow(v, scale * ph))
}

pub(super) fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    run: &RunData,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let area = root.titled(
        "Figure 6 - trajectories of UAVs, threats and targets",
        (FONT, TITLE_PX).into_font().style(FontStyle::Bold),
    )?;
    let (w, _) = area.dim_in_pixel();
    let (area, strip) = area.split_horizontally(w.saturating_sub(legend::STRIP_PX));
    legend::draw(&strip, &entries(run))?;
    let (w, _) = area.dim_in_pixel();
    let (left, right) = area.split_horizontally(w / 2);

    let east = span(all_points(run).map(|p| p.0), 0.05);
    let north = span(all_points(run).map(|p| p.1), 0.05);
    let alt = span(all_points(run).map(|p| p.2), 0.05);

    draw_3d(&left, run, east, north, alt)?;
    draw_top(&right, run, east, north)?;
    if run.is_empty() {
        let (w, h) = area.dim_in_pixel();
        area.draw(&Text::new(
            "no telemetry",
            (w as i32 / 2 - 60, h as i32 - 2 * CAPTION_PX as i32),
            (FONT, CAPTION_PX),
        ))?;
    }
    Ok(())
}

fn entries(run: &RunData) -> Vec<Entry> {
    let mut out: Vec<Entry> = run
        .uavs
        .iter()
        .enumerate()
        .map(|(i, s)| Entry {
            label: format!("UAV {}", s.id),
            swatch: Swatch::Line(uav_colour(i)),
        })
        .collect();
    if !run.uavs.is_empty() {
        out.push(Entry {
            label: "UAV start".into(),
            swatch: Swatch::Dot(BLACK),
        });
    }
    if !run.threats.is_empty() {
        out.push(Entry {
            label: "threat".into(),
            swatch: Swatch::Dashed(THREAT),
        });
        out.push(Entry {
            label: "threat start".into(),
            swatch: Swatch::Triangle(THREAT),
        });
    }
    if !run.targets.is_empty() {
        out.push(Entry {
            label: "target".into(),
            swatch: Swatch::Line(TARGET),
        });
    }
    out
}

fn draw_3d<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    run: &RunData,
    east: (f64, f64),
    north: (f64, f64),
    alt: (f64, f64),
) -> DrawResult<DB> {
    let mut chart = ChartBuilder::on(area)
        .caption("3D view", (FONT, CAPTION_PX))
        .margin(24)
        .build_cartesian_3d(north.0..north.1, alt.0..alt.1, east.0..east.1)?;
    chart.with_projection(|mut p| {
        p.yaw = 0.7;
        p.pitch = 0.45;
        p.scale = 0.8;
        p.into_matrix()
    });
    chart
        .configure_axes()
        .label_style((FONT, LABEL_PX - 2))
        .light_grid_style(BLACK.mix(0.06))
        .bold_grid_style(BLACK.mix(0.15))
        .max_light_lines(2)
        .draw()?;

    // plotters' 3D axes have tick labels but no axis names: place them beyond the ticks.
    let label = (FONT, LABEL_PX).into_font().color(&BLACK);
    let (dn, de, da) = (north.1 - north.0, east.1 - east.0, alt.1 - alt.0);
    chart.draw_series([
        Text::new(
            "north x (km)",
            ((north.0 + north.1) / 2.0, alt.0, east.1 + 0.25 * de),
            label.clone(),
        ),
        Text::new(
            "east y (km)",
            (north.1 + 0.2 * dn, alt.0, (east.0 + east.1) / 2.0),
            label.clone(),
        ),
        Text::new("altitude (km)", (north.0, alt.1 + 0.08 * da, east.1), label),
    ])?;

    let xyz = |p: &[f64; 3]| {
        let (e, n, a) = enu_km(p);
        (n, a, e)
    };
    let max = run.max_points.min(PATH_POINTS);
    for s in &run.targets {
        let rows = thin(s.rows.clone(), max);
        chart.draw_series(LineSeries::new(
            rows.iter().map(|r| xyz(&r.pos)),
            TARGET.mix(0.6).stroke_width(1),
        ))?;
    }
    for s in &run.threats {
        let rows = thin(s.rows.clone(), max);
        chart.draw_series(DashedLineSeries::new(
            rows.iter().map(|r| xyz(&r.pos)),
            8,
            5,
            THREAT.stroke_width(2),
        ))?;
        if let Some(r) = rows.first() {
            chart.draw_series([TriangleMarker::new(xyz(&r.pos), 6, THREAT.filled())])?;
        }
    }
    for (i, s) in run.uavs.iter().enumerate() {
        let c = uav_colour(i);
        let rows = thin(s.rows.clone(), max);
        chart.draw_series(LineSeries::new(
            rows.iter().map(|r| xyz(&r.pos)),
            c.stroke_width(2),
        ))?;
        if let Some(r) = rows.first() {
            chart.draw_series([Circle::new(xyz(&r.pos), 5, c.filled())])?;
        }
    }
    Ok(())
}

fn draw_top<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    run: &RunData,
    east: (f64, f64),
    north: (f64, f64),
) -> DrawResult<DB> {
    let (label_x, label_y, margin) = (48u32, 70u32, 16u32);
    let (w, h) = area.dim_in_pixel();
    let plot_px = (
        w.saturating_sub(label_y + 2 * margin),
        h.saturating_sub(label_x + 2 * margin + CAPTION_PX + 10),
    );
    let (east, north) = equal_aspect(east, north, plot_px);
    let (nx, ny) = label_counts(plot_px.0, plot_px.1);
    let mut chart = ChartBuilder::on(area)
        .caption("top view", (FONT, CAPTION_PX))
        .margin(margin)
        .x_label_area_size(label_x)
        .y_label_area_size(label_y)
        .build_cartesian_2d(east.0..east.1, north.0..north.1)?;
    chart
        .configure_mesh()
        .x_desc("east y (km)")
        .y_desc("north x (km)")
        .x_labels(nx)
        .y_labels(ny)
        .label_style((FONT, LABEL_PX))
        .axis_desc_style((FONT, LABEL_PX))
        .light_line_style(BLACK.mix(0.04))
        .bold_line_style(BLACK.mix(0.12))
        .draw()?;

    let en = |p: &[f64; 3]| {
        let (e, n, _) = enu_km(p);
        (e, n)
    };
    let max = run.max_points.min(PATH_POINTS);
    for s in &run.targets {
        let rows = thin(s.rows.clone(), max);
        chart.draw_series(LineSeries::new(
            rows.iter().map(|r| en(&r.pos)),
            TARGET.mix(0.6).stroke_width(1),
        ))?;
    }
    for s in &run.threats {
        let rows = thin(s.rows.clone(), max);
        chart.draw_series(DashedLineSeries::new(
            rows.iter().map(|r| en(&r.pos)),
            8,
            5,
            THREAT.stroke_width(2),
        ))?;
        if let Some(r) = rows.first() {
            chart.draw_series([TriangleMarker::new(en(&r.pos), 6, THREAT.filled())])?;
        }
    }
    for (i, s) in run.uavs.iter().enumerate() {
        let c = uav_colour(i);
        let rows = thin(s.rows.clone(), max);
        chart.draw_series(LineSeries::new(
            rows.iter().map(|r| en(&r.pos)),
            c.stroke_width(2),
        ))?;
        if let Some(r) = rows.first() {
            chart.draw_series([Circle::new(en(&r.pos), 5, c.filled())])?;
        }
    }
    Ok(())
}
