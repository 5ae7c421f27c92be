//! The top view of a run — UAV, threat and target trajectories seen from above — shared by
//! Figure 6 (beside its 3D view) and Figure 5 (one panel per safety method).
//!
//! The frame is z-down with x north and y east; the top view puts east to the right and north
//! up, so it is a view from above (the (x, y) plane drawn with x right and y up would be seen
//! from below).

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::data::{thin, RunData};
use super::legend::{Entry, Swatch};
use super::style::{label_counts, uav_colour, CAPTION_PX, LABEL_PX, TARGET, THREAT};
use super::FONT;

/// A 2D chart in km, (east, north).
pub(super) type TopChart<'a, DB> =
    ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Samples per drawn path. Trajectories are smooth; more samples only make sub-pixel
/// segments whose rounding shows as a ragged line.
pub(super) const PATH_POINTS: usize = 500;

/// (east, north, altitude) in km of a z-down position.
pub(super) fn enu_km(p: &[f64; 3]) -> (f64, f64, f64) {
    (p[1] / 1000.0, p[0] / 1000.0, -p[2] / 1000.0)
}

/// (east, north) in km of a z-down position: a point of the top view.
pub(super) fn en_km(p: &[f64; 3]) -> (f64, f64) {
    let (e, n, _) = enu_km(p);
    (e, n)
}

/// Every position of the run, in km.
pub(super) fn all_points<'a>(run: &'a RunData) -> impl Iterator<Item = (f64, f64, f64)> + 'a {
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

/// The legend entries of the trajectories [`top_view`] draws.
pub(super) fn entries(run: &RunData) -> Vec<Entry> {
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

/// Draws the top view of `run` on `area` over (`east`, `north`) km — widened to equal
/// scales on both axes — with `caption` above it, and returns the chart so that a caller can
/// mark events on it.
pub(super) fn top_view<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    run: &RunData,
    east: (f64, f64),
    north: (f64, f64),
    caption: &str,
) -> Result<TopChart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    let (label_x, label_y, margin) = (48u32, 70u32, 16u32);
    let (w, h) = area.dim_in_pixel();
    let plot_px = (
        w.saturating_sub(label_y + 2 * margin),
        h.saturating_sub(label_x + 2 * margin + CAPTION_PX + 10),
    );
    let (east, north) = equal_aspect(east, north, plot_px);
    let (nx, ny) = label_counts(plot_px.0, plot_px.1);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT, CAPTION_PX))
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

    let max = run.max_points.min(PATH_POINTS);
    for s in &run.targets {
        let rows = thin(s.rows.clone(), max);
        chart.draw_series(LineSeries::new(
            rows.iter().map(|r| en_km(&r.pos)),
            TARGET.mix(0.6).stroke_width(1),
        ))?;
    }
    for s in &run.threats {
        let rows = thin(s.rows.clone(), max);
        chart.draw_series(DashedLineSeries::new(
            rows.iter().map(|r| en_km(&r.pos)),
            8,
            5,
            THREAT.stroke_width(2),
        ))?;
        if let Some(r) = rows.first() {
            chart.draw_series([TriangleMarker::new(en_km(&r.pos), 6, THREAT.filled())])?;
        }
    }
    for (i, s) in run.uavs.iter().enumerate() {
        let c = uav_colour(i);
        let rows = thin(s.rows.clone(), max);
        chart.draw_series(LineSeries::new(
            rows.iter().map(|r| en_km(&r.pos)),
            c.stroke_width(2),
        ))?;
        if let Some(r) = rows.first() {
            chart.draw_series([Circle::new(en_km(&r.pos), 5, c.filled())])?;
        }
    }
    Ok(chart)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_aspect_gives_both_axes_one_scale() {
        // 10 km across 1000 px, 2 km up 500 px: the vertical range grows to 5 km.
        let (h, v) = equal_aspect((0.0, 10.0), (4.0, 6.0), (1000, 500));
        assert_eq!(h, (0.0, 10.0));
        assert!(
            (v.0 - 2.5).abs() < 1e-12 && (v.1 - 7.5).abs() < 1e-12,
            "{v:?}"
        );
        assert!(((h.1 - h.0) / 1000.0 - (v.1 - v.0) / 500.0).abs() < 1e-12);
    }

    #[test]
    fn the_top_view_is_seen_from_above() {
        // North (x) up, east (y) right, altitude is −z.
        assert_eq!(enu_km(&[2000.0, 1000.0, -500.0]), (1.0, 2.0, 0.5));
        assert_eq!(en_km(&[2000.0, 1000.0, -500.0]), (1.0, 2.0));
    }
}
