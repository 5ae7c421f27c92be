//! `compare.png` and `sweep.png`, in the style of the run figures (embedded DejaVu font,
//! the tab10 colours; a method keeps its colour in every figure).

use super::report::{MethodStats, PointStats};
use hawk_agent::safety::methods;
use hawk_output::plots::legend::{self, Entry, Swatch};
use hawk_output::plots::style::{uav_colour, CAPTION_PX, LABEL_PX, TITLE_PX};
use hawk_output::plots::{register_fonts, FONT};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

type DrawResult<T, DB> = Result<T, DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

const SIZE: (u32, u32) = (1400, 800);

/// The colour of a method, by its place in the registry ([`methods::all`]).
fn colour(method: &str) -> RGBColor {
    let all = methods::all();
    let i = all
        .iter()
        .position(|e| e.method.name() == method)
        .unwrap_or(all.len());
    uav_colour(i)
}

fn titled<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> DrawResult<DrawingArea<DB, Shift>, DB> {
    root.fill(&WHITE)?;
    root.titled(title, (FONT, TITLE_PX).into_font().style(FontStyle::Bold))
}

/// A vertical interval bar with caps at `x` (data coordinates), `cap` wide.
fn interval(x: f64, lo: f64, hi: f64, cap: f64, c: RGBColor) -> Vec<PathElement<(f64, f64)>> {
    let s = c.stroke_width(2);
    vec![
        PathElement::new(vec![(x, lo), (x, hi)], s),
        PathElement::new(vec![(x - cap, lo), (x + cap, lo)], s),
        PathElement::new(vec![(x - cap, hi), (x + cap, hi)], s),
    ]
}

/// Writes category names under the x axis of `chart` at x = 0, 1, … (drawn on `root` in
/// pixels, since plotters' numeric axis picks its own label positions).
fn category_labels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    chart: &ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    y0: f64,
    labels: &[String],
) -> DrawResult<(), DB> {
    let font = (FONT, LABEL_PX).into_text_style(root);
    for (i, l) in labels.iter().enumerate() {
        let (px, py) = chart.backend_coord(&(i as f64, y0));
        let (w, _) = root
            .estimate_text_size(l, &font)
            .unwrap_or((8 * l.len() as u32, 0));
        root.draw(&Text::new(
            l.clone(),
            (px - w as i32 / 2, py + 10),
            font.clone(),
        ))?;
    }
    Ok(())
}

/// One bar panel: a value per method, optionally with an interval.
fn bars<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    area: &DrawingArea<DB, Shift>,
    title: &str,
    y_desc: &str,
    methods: &[MethodStats],
    value: impl Fn(&MethodStats) -> Option<f64>,
    ci: impl Fn(&MethodStats) -> Option<[f64; 2]>,
) -> DrawResult<(), DB> {
    let n = methods.len().max(1) as f64;
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, CAPTION_PX))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(70)
        .build_cartesian_2d(-0.5..n - 0.5, 0.0..1.05)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .y_labels(12)
        .y_desc(y_desc)
        .label_style((FONT, LABEL_PX))
        .axis_desc_style((FONT, LABEL_PX))
        .light_line_style(BLACK.mix(0.05))
        .bold_line_style(BLACK.mix(0.15))
        .draw()?;
    for (i, m) in methods.iter().enumerate() {
        let x = i as f64;
        let c = colour(&m.method);
        if let Some(v) = value(m) {
            chart.draw_series([Rectangle::new(
                [(x - 0.3, 0.0), (x + 0.3, v)],
                c.mix(0.75).filled(),
            )])?;
            let font = (FONT, LABEL_PX).into_font();
            chart.draw_series([Text::new(
                format!("{v:.2}"),
                (x - 0.28, (v + 0.04).min(1.04)),
                font,
            )])?;
        }
        if let Some([lo, hi]) = ci(m) {
            chart.draw_series(interval(x, lo, hi, 0.08, RGBColor(30, 30, 30)))?;
        }
    }
    let labels: Vec<String> = methods.iter().map(|m| m.method.clone()).collect();
    category_labels(root, &chart, 0.0, &labels)
}

fn draw_compare<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    methods: &[MethodStats],
) -> DrawResult<(), DB> {
    let area = titled(root, title)?;
    let panels = area.split_evenly((1, 2));
    bars(
        root,
        &panels[0],
        "mission success (95% Wilson interval)",
        "success rate",
        methods,
        |m| m.success_rate,
        |m| (m.runs > 0).then_some(m.success_ci95),
    )?;
    bars(
        root,
        &panels[1],
        "UAV survival (not killed, not collided)",
        "fraction of UAVs",
        methods,
        |m| m.survival_rate,
        |_| None,
    )
}

/// Writes `compare.png`: success rate per method with interval bars, and survival.
pub fn compare_png(path: &Path, title: &str, methods: &[MethodStats]) -> anyhow::Result<()> {
    register_fonts()?;
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    draw_compare(&root, title, methods)
        .and_then(|()| root.present())
        .map_err(|e| anyhow::anyhow!("cannot draw {}: {e}", path.display()))
}

/// The x position of each swept value: the number itself when every value is a number,
/// else the value's index (categories, labelled by name).
fn positions(values: &[String]) -> (Vec<f64>, bool) {
    let nums: Option<Vec<f64>> = values
        .iter()
        .map(|v| v.parse::<f64>().ok().filter(|x| x.is_finite()))
        .collect();
    match nums {
        Some(n) if !n.is_empty() => (n, true),
        _ => ((0..values.len()).map(|i| i as f64).collect(), false),
    }
}

fn draw_sweep<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    key: &str,
    points: &[PointStats],
) -> DrawResult<(), DB> {
    let area = titled(root, title)?;
    let (w, _) = area.dim_in_pixel();
    let (main, strip) = area.split_horizontally(w.saturating_sub(legend::STRIP_PX + 40));
    let values: Vec<String> = points
        .iter()
        .map(|p| p.value.clone().unwrap_or_default())
        .collect();
    let (xs, numeric) = positions(&values);
    let (lo, hi) = xs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let (x0, x1) = if !lo.is_finite() {
        (-0.5, 0.5)
    } else if numeric {
        let pad = if hi > lo {
            0.06 * (hi - lo)
        } else {
            lo.abs().max(1.0) * 0.1
        };
        (lo - pad, hi + pad)
    } else {
        (-0.5, hi + 0.5)
    };
    let mut chart = ChartBuilder::on(&main)
        .caption(
            "mission success against the swept value (95% Wilson interval)",
            (FONT, CAPTION_PX),
        )
        .margin(16)
        .x_label_area_size(56)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, 0.0..1.05)?;
    let mut mesh = chart.configure_mesh();
    mesh.y_labels(12)
        .y_desc("success rate")
        .x_desc(key)
        .label_style((FONT, LABEL_PX))
        .axis_desc_style((FONT, LABEL_PX))
        .light_line_style(BLACK.mix(0.05))
        .bold_line_style(BLACK.mix(0.15));
    let plain = |v: &f64| format!("{}", (v * 1e6).round() / 1e6);
    if numeric {
        mesh.x_labels(10).x_label_formatter(&plain);
    } else {
        mesh.x_labels(0).disable_x_mesh();
    }
    mesh.draw()?;
    let n_methods = points.first().map_or(0, |p| p.methods.len());
    // Methods are nudged apart along x so their interval bars do not cover each other.
    let step = (x1 - x0) * 0.008;
    let mut entries = Vec::new();
    for mi in 0..n_methods {
        let name = points[0].methods[mi].method.clone();
        let c = colour(&name);
        let dx = (mi as f64 - (n_methods as f64 - 1.0) / 2.0) * step;
        let pts: Vec<(f64, f64, [f64; 2])> = points
            .iter()
            .zip(&xs)
            .filter_map(|(p, &x)| {
                let m = p.methods.get(mi)?;
                Some((x + dx, m.success_rate?, m.success_ci95))
            })
            .collect();
        chart.draw_series(LineSeries::new(
            pts.iter().map(|p| (p.0, p.1)),
            c.stroke_width(2),
        ))?;
        chart.draw_series(pts.iter().map(|p| Circle::new((p.0, p.1), 4, c.filled())))?;
        for p in &pts {
            chart.draw_series(interval(p.0, p.2[0], p.2[1], step * 0.8, c))?;
        }
        entries.push(Entry {
            label: name,
            swatch: Swatch::Line(c),
        });
    }
    if !numeric {
        category_labels(root, &chart, 0.0, &values)?;
    }
    legend::draw(&strip, &entries)
}

/// Writes `sweep.png`: success rate against the swept value, one line per method.
pub fn sweep_png(path: &Path, title: &str, key: &str, points: &[PointStats]) -> anyhow::Result<()> {
    register_fonts()?;
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    draw_sweep(&root, title, key, points)
        .and_then(|()| root.present())
        .map_err(|e| anyhow::anyhow!("cannot draw {}: {e}", path.display()))
}
