//! Figures 7–9: quantities against time, one line per UAV.

use hawk_model::msg::Telemetry;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::data::{envelope, span, unwrap_angles, RunData};
use super::legend::{self, Entry, Swatch};
use super::style::{label_counts, uav_colour, CAPTION_PX, LABEL_PX, TITLE_PX};
use super::FONT;

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// One UAV's curve in a panel, possibly broken into pieces where the quantity is undefined.
struct Curve {
    colour: RGBColor,
    pieces: Vec<Vec<(f64, f64)>>,
}

/// One curve per UAV of `f(row)`; `None` breaks the line.
fn curves(run: &RunData, f: impl Fn(&Telemetry) -> Option<f64>) -> Vec<Curve> {
    run.uavs
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let mut pieces: Vec<Vec<(f64, f64)>> = Vec::new();
            let mut open = false;
            for r in &s.rows {
                match (f(r).filter(|v| v.is_finite()), pieces.last_mut()) {
                    (Some(v), Some(p)) if open => p.push((r.t, v)),
                    (Some(v), _) => {
                        pieces.push(vec![(r.t, v)]);
                        open = true;
                    }
                    (None, _) => open = false,
                }
            }
            Curve {
                colour: uav_colour(i),
                pieces,
            }
        })
        .collect()
}

/// Like [`curves`] for an angle (rad), drawn unwrapped in degrees.
fn angle_curves(run: &RunData, f: impl Fn(&Telemetry) -> f64) -> Vec<Curve> {
    run.uavs
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let deg = unwrap_angles(s.rows.iter().map(|r| f(r)))
                .into_iter()
                .map(f64::to_degrees);
            let pts: Vec<(f64, f64)> = s
                .rows
                .iter()
                .zip(deg)
                .filter(|(_, d)| d.is_finite())
                .map(|(r, d)| (r.t, d))
                .collect();
            Curve {
                colour: uav_colour(i),
                pieces: vec![pts],
            }
        })
        .collect()
}

fn norm(v: &[f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    norm(&[a[0] - b[0], a[1] - b[1], a[2] - b[2]])
}

/// Draws one panel: `curves` against time, thinned to what the panel's width can show.
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    run: &RunData,
    title: &str,
    y_desc: &str,
    curves: &[Curve],
) -> DrawResult<DB> {
    let y = span(
        curves
            .iter()
            .flat_map(|c| c.pieces.iter().flatten().map(|p| p.1)),
        0.05,
    );
    let (t0, t1) = run.t_range;
    let (w, h) = area.dim_in_pixel();
    let (nx, ny) = label_counts(w.saturating_sub(100), h.saturating_sub(110));
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, CAPTION_PX))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(78)
        .build_cartesian_2d(t0..t1, y.0..y.1)?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc(y_desc)
        .x_labels(nx)
        .y_labels(ny)
        .label_style((FONT, LABEL_PX))
        .axis_desc_style((FONT, LABEL_PX))
        .light_line_style(BLACK.mix(0.05))
        .bold_line_style(BLACK.mix(0.15))
        .draw()?;
    if run.uavs.is_empty() {
        let (w, h) = area.dim_in_pixel();
        area.draw(&Text::new(
            "no telemetry",
            (w as i32 / 2 - 50, h as i32 / 2),
            (FONT, LABEL_PX),
        ))?;
    }
    // About one bucket per 3 px: finer only redraws the same pixels, coarser shows steps.
    let plot_w = chart.plotting_area().dim_in_pixel().0 as usize;
    let buckets = (plot_w / 3).clamp(1, run.max_points / 4);
    for c in curves {
        let style = c.colour.stroke_width(2);
        for piece in &c.pieces {
            if let [p] = piece.as_slice() {
                // A lone sample draws no line; mark it so a one-tick run still shows.
                chart.draw_series([Circle::new(*p, 3, c.colour.filled())])?;
            } else {
                chart.draw_series(LineSeries::new(
                    envelope(piece, run.t_range, buckets),
                    style,
                ))?;
            }
        }
    }
    Ok(())
}

/// One legend entry per UAV, in the colours of [`curves`].
fn uav_entries(run: &RunData) -> Vec<Entry> {
    run.uavs
        .iter()
        .enumerate()
        .map(|(i, s)| Entry {
            label: format!("UAV {}", s.id),
            swatch: Swatch::Line(uav_colour(i)),
        })
        .collect()
}

/// Fills the image, draws the title and the UAV legend strip, and returns the panel area.
fn frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    run: &RunData,
    title: &str,
) -> Result<DrawingArea<DB, Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
    let area = titled(root, title)?;
    let (w, _) = area.dim_in_pixel();
    let (main, strip) = area.split_horizontally(w.saturating_sub(legend::STRIP_PX));
    legend::draw(&strip, &uav_entries(run))?;
    Ok(main)
}

fn titled<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    root.titled(title, (FONT, TITLE_PX).into_font().style(FontStyle::Bold))
}

/// Figure 7: speed V, heading χ and path angle γ of every UAV against time.
pub(super) fn fig7<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    run: &RunData,
) -> DrawResult<DB> {
    let area = frame(root, run, "Figure 7 - UAV states")?;
    let panels = area.split_evenly((3, 1));
    panel(
        &panels[0],
        run,
        "speed",
        "V (m/s)",
        &curves(run, |r| Some(r.speed)),
    )?;
    panel(
        &panels[1],
        run,
        "heading (unwrapped)",
        "χ (deg)",
        &angle_curves(run, |r| r.chi),
    )?;
    panel(
        &panels[2],
        run,
        "flight-path angle",
        "γ (deg)",
        &curves(run, |r| Some(r.gamma.to_degrees())),
    )
}

/// Figure 8: the commanded acceleration u (components and magnitude), the loads n_x, n_f,
/// bank μ they map to through (4)–(5), and the size of the safety correction u_safe (19).
pub(super) fn fig8<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    run: &RunData,
) -> DrawResult<DB> {
    let area = frame(root, run, "Figure 8 - acceleration and control inputs")?;
    let p = area.split_evenly((2, 4));
    let axis = ["x", "y", "z"];
    for (k, name) in axis.iter().enumerate() {
        panel(
            &p[k],
            run,
            &format!("u_{name}"),
            &format!("u_{name} (m/s²)"),
            &curves(run, |r| Some(r.u[k])),
        )?;
    }
    panel(
        &p[3],
        run,
        "|u|",
        "|u| (m/s²)",
        &curves(run, |r| Some(norm(&r.u))),
    )?;
    panel(
        &p[4],
        run,
        "tangential load",
        "n_x (g)",
        &curves(run, |r| Some(r.n_x)),
    )?;
    panel(
        &p[5],
        run,
        "normal load",
        "n_f (g)",
        &curves(run, |r| Some(r.n_f)),
    )?;
    panel(
        &p[6],
        run,
        "bank angle",
        "μ (deg)",
        &curves(run, |r| Some(r.mu.to_degrees())),
    )?;
    panel(
        &p[7],
        run,
        "safety correction",
        "|u_safe| (m/s²)",
        &curves(run, |r| Some(norm(&r.u_safe))),
    )
}

/// Figure 9: (a) distance from each UAV to the target it pursues (as it observes it; no
/// line while it has none), (b) its time-to-go t_go (40).
pub(super) fn fig9<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    run: &RunData,
) -> DrawResult<DB> {
    let area = frame(root, run, "Figure 9 - spatio-temporal synchronisation")?;
    let p = area.split_evenly((2, 1));
    panel(
        &p[0],
        run,
        "(a) distance from UAV to its target",
        "distance (km)",
        &curves(run, |r| {
            (r.target >= 0).then(|| dist(&r.pos, &r.target_pos) / 1000.0)
        }),
    )?;
    panel(
        &p[1],
        run,
        "(b) time-to-go",
        "t_go (s)",
        &curves(run, |r| Some(r.t_go)),
    )
}
