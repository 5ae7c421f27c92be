//! Figure 6: trajectories of UAVs, threats and targets, in 3D and seen from above.
//!
//! The frame is z-down with x north and y east. plotters' 3D axes (X, Y up, Z) are
//! right-handed, so the 3D view plots (north, altitude = −z, east): a view from above, like
//! the top view ([`super::top`]), not a mirror image of it.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::data::{span, thin, RunData};
use super::legend;
use super::style::{uav_colour, CAPTION_PX, LABEL_PX, TARGET, THREAT, TITLE_PX};
use super::top::{self, all_points, enu_km, PATH_POINTS};
use super::FONT;

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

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
    legend::draw(&strip, &top::entries(run))?;
    let (w, _) = area.dim_in_pixel();
    let (left, right) = area.split_horizontally(w / 2);

    let east = span(all_points(run).map(|p| p.0), 0.05);
    let north = span(all_points(run).map(|p| p.1), 0.05);
    let alt = span(all_points(run).map(|p| p.2), 0.05);

    draw_3d(&left, run, east, north, alt)?;
    top::top_view(&right, run, east, north, "top view")?;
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
