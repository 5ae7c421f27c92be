//! Figure 5 of the paper (§4.2): the same scenario and seed flown with each safety method,
//! one top view per method side by side, so one sees where the baselines fail and the
//! proposed method gets through. Each panel is Figure 6's top view ([`super::top`]) with the
//! run's events marked: arrivals (a ring; two rings for an arrival on a target another UAV
//! also reached), kills by a threat (a cross) and UAV–UAV collisions (a square), each at the
//! UAV's position when it happened, and the end of a UAV that never arrived (a plus).
//!
//! Each panel is scaled to its own run (equal scales on both axes): one method's threats
//! chasing on for a minute after its UAVs are done would otherwise shrink every other panel.
//! The runs start from the same states, and a UAV keeps its colour in every panel.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use hawk_model::msg::{Telemetry, WorldRow};

use super::data::{span, RunData};
use super::legend::{self, Entry, Swatch};
use super::style::TITLE_PX;
use super::top::{self, all_points, en_km, TopChart};
use super::{register_fonts, PlotError, PlotOptions, FONT};

/// What happened to a UAV, marked where it happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarkKind {
    /// Arrived at a target of its own.
    Arrived,
    /// Arrived at a target another UAV also arrived at.
    DuplicateArrival,
    /// Killed by a threat.
    Killed,
    /// Collided with another UAV.
    Collided,
    /// Where a UAV that never arrived was at the end (flying or lost).
    Missed,
}

impl MarkKind {
    const ALL: [MarkKind; 5] = [
        MarkKind::Arrived,
        MarkKind::DuplicateArrival,
        MarkKind::Killed,
        MarkKind::Collided,
        MarkKind::Missed,
    ];

    fn label(self) -> &'static str {
        match self {
            MarkKind::Arrived => "arrived",
            MarkKind::DuplicateArrival => "shared target",
            MarkKind::Killed => "killed",
            MarkKind::Collided => "collided",
            MarkKind::Missed => "missed (end)",
        }
    }

    fn swatch(self) -> Swatch {
        match self {
            MarkKind::Arrived => Swatch::Ring(BLACK),
            MarkKind::DuplicateArrival => Swatch::DoubleRing(BLACK),
            MarkKind::Killed => Swatch::Cross(BLACK),
            MarkKind::Collided => Swatch::Square(BLACK),
            MarkKind::Missed => Swatch::Plus(BLACK),
        }
    }
}

/// An event of a run at a z-down position (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mark {
    /// What happened.
    pub kind: MarkKind,
    /// Where: the UAV's position then (m, z down).
    pub pos: [f64; 3],
}

/// One panel: the run of one method.
#[derive(Debug, Clone, Default)]
pub struct Fig5Panel {
    /// Shown above the panel: the method and the outcome.
    pub title: String,
    /// The run's telemetry and ground-truth rows (any order; they may be thinned).
    pub agents: Vec<Telemetry>,
    /// The ground-truth rows (targets and threats).
    pub world: Vec<WorldRow>,
    /// The run's events, marked on the top view.
    pub marks: Vec<Mark>,
}

/// Size of one panel (px).
const PANEL_PX: (u32, u32) = (760, 700);
/// Height of the figure's title band (px).
const TITLE_BAND_PX: u32 = 50;

/// Panels per row and rows for `n` panels: one row up to three, then two rows (the paper's
/// four methods make its 2 × 2).
fn grid(n: usize) -> (usize, usize) {
    let n = n.max(1);
    let cols = if n <= 3 { n } else { n.div_ceil(2) };
    (cols, n.div_ceil(cols))
}

/// The image size (px) of a Figure 5 with `panels` panels.
pub fn fig5_size(panels: usize) -> (u32, u32) {
    let (cols, rows) = grid(panels);
    (
        cols as u32 * PANEL_PX.0 + legend::STRIP_PX,
        rows as u32 * PANEL_PX.1 + TITLE_BAND_PX,
    )
}

/// Draws Figure 5 into the PNG file `path` (size [`fig5_size`]).
pub fn render_fig5(
    path: &Path,
    title: &str,
    panels: &[Fig5Panel],
    opts: &PlotOptions,
) -> Result<(), PlotError> {
    register_fonts()?;
    let runs: Vec<RunData> = panels
        .iter()
        .map(|p| RunData::new(&p.agents, &p.world, opts.max_points))
        .collect();
    let root = BitMapBackend::new(path, fig5_size(panels.len())).into_drawing_area();
    draw(&root, title, panels, &runs)
        .and_then(|()| root.present())
        .map_err(|e| PlotError::Draw {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    panels: &[Fig5Panel],
    runs: &[RunData],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let area = root.titled(title, (FONT, TITLE_PX).into_font().style(FontStyle::Bold))?;
    let (w, _) = area.dim_in_pixel();
    let (area, strip) = area.split_horizontally(w.saturating_sub(legend::STRIP_PX));

    // Same methods, same seed: the UAVs, threats and targets are those of every panel.
    let mut entries = runs.first().map(top::entries).unwrap_or_default();
    entries.extend(MarkKind::ALL.iter().map(|k| Entry {
        label: k.label().into(),
        swatch: k.swatch(),
    }));
    legend::draw(&strip, &entries)?;

    let (cols, rows) = grid(panels.len());
    let cells = area.split_evenly((rows, cols));
    for ((cell, panel), run) in cells.iter().zip(panels).zip(runs) {
        let points = || {
            all_points(run)
                .map(|(e, n, _)| (e, n))
                .chain(panel.marks.iter().map(|m| en_km(&m.pos)))
        };
        let east = span(points().map(|p| p.0), 0.05);
        let north = span(points().map(|p| p.1), 0.05);
        let chart = top::top_view(cell, run, east, north, &panel.title)?;
        mark(chart, &panel.marks)?;
    }
    Ok(())
}

fn mark<DB: DrawingBackend>(
    mut chart: TopChart<'_, DB>,
    marks: &[Mark],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    for m in marks {
        let c = en_km(&m.pos);
        match m.kind {
            MarkKind::Arrived => {
                chart.draw_series([Circle::new(c, 7, BLACK.stroke_width(2))])?;
            }
            MarkKind::DuplicateArrival => {
                chart.draw_series([
                    Circle::new(c, 5, BLACK.stroke_width(2)),
                    Circle::new(c, 11, BLACK.stroke_width(2)),
                ])?;
            }
            MarkKind::Killed => {
                chart.draw_series([Cross::new(c, 8, BLACK.stroke_width(3))])?;
            }
            MarkKind::Collided => {
                chart
                    .draw_series([EmptyElement::at(c)
                        + Rectangle::new([(-7, -7), (7, 7)], BLACK.stroke_width(2))])?;
            }
            MarkKind::Missed => {
                let s = BLACK.stroke_width(3);
                chart.draw_series([EmptyElement::at(c)
                    + PathElement::new([(-8, 0), (8, 0)], s)
                    + PathElement::new([(0, -8), (0, 8)], s)])?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_s_four_methods_make_a_two_by_two() {
        assert_eq!(grid(1), (1, 1));
        assert_eq!(grid(3), (3, 1));
        assert_eq!(grid(4), (2, 2));
        assert_eq!(grid(5), (3, 2));
        assert_eq!(
            fig5_size(4),
            (2 * PANEL_PX.0 + legend::STRIP_PX, 2 * PANEL_PX.1 + 50)
        );
    }
}
