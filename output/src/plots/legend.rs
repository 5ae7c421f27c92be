//! A legend drawn in its own strip beside the panels, so it never hides a curve.

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::style::LEGEND_PX;
use super::FONT;

/// How an entry's sample is drawn.
#[derive(Clone, Copy)]
pub enum Swatch {
    /// A solid line.
    Line(RGBColor),
    /// A dashed line.
    Dashed(RGBColor),
    /// A filled dot.
    Dot(RGBColor),
    /// A triangle.
    Triangle(RGBColor),
    /// The markers of Figure 5's events: a cross,
    Cross(RGBColor),
    /// a ring,
    Ring(RGBColor),
    /// two rings,
    DoubleRing(RGBColor),
    /// a square,
    Square(RGBColor),
    /// a plus.
    Plus(RGBColor),
}

/// One line of a legend.
pub struct Entry {
    /// Its text.
    pub label: String,
    /// Its sample.
    pub swatch: Swatch,
}

/// Width of the strip (px).
pub const STRIP_PX: u32 = 140;

const ROW_PX: i32 = 26;

/// Draws the entries top-down; those that do not fit are summarised as "+k more".
pub fn draw<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[Entry],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (_, h) = area.dim_in_pixel();
    let top = 50;
    let fit = ((h as i32 - top - ROW_PX) / ROW_PX).max(0) as usize;
    let shown = if entries.len() > fit {
        fit.saturating_sub(1)
    } else {
        entries.len()
    };
    let font = (FONT, LEGEND_PX).into_font();
    for (k, e) in entries.iter().take(shown).enumerate() {
        let y = top + k as i32 * ROW_PX;
        let (x0, x1) = (10, 38);
        match e.swatch {
            Swatch::Line(c) => {
                area.draw(&PathElement::new(vec![(x0, y), (x1, y)], c.stroke_width(3)))?
            }
            Swatch::Dashed(c) => area.draw(&DashedPathElement::new(
                vec![(x0, y), (x1, y)],
                6,
                4,
                c.stroke_width(2),
            ))?,
            Swatch::Dot(c) => area.draw(&Circle::new(((x0 + x1) / 2, y), 4, c.filled()))?,
            Swatch::Triangle(c) => {
                area.draw(&TriangleMarker::new(((x0 + x1) / 2, y), 7, c.filled()))?
            }
            Swatch::Cross(c) => area.draw(&Cross::new(((x0 + x1) / 2, y), 6, c.stroke_width(3)))?,
            Swatch::Ring(c) => area.draw(&Circle::new(((x0 + x1) / 2, y), 6, c.stroke_width(2)))?,
            Swatch::DoubleRing(c) => {
                area.draw(&Circle::new(((x0 + x1) / 2, y), 4, c.stroke_width(2)))?;
                area.draw(&Circle::new(((x0 + x1) / 2, y), 9, c.stroke_width(2)))?
            }
            Swatch::Square(c) => {
                let (cx, s) = ((x0 + x1) / 2, 6);
                area.draw(&Rectangle::new(
                    [(cx - s, y - s), (cx + s, y + s)],
                    c.stroke_width(2),
                ))?
            }
            Swatch::Plus(c) => {
                let (cx, s) = ((x0 + x1) / 2, 7);
                area.draw(&PathElement::new(
                    vec![(cx - s, y), (cx + s, y)],
                    c.stroke_width(3),
                ))?;
                area.draw(&PathElement::new(
                    vec![(cx, y - s), (cx, y + s)],
                    c.stroke_width(3),
                ))?
            }
        }
        area.draw(&Text::new(
            e.label.as_str(),
            (x1 + 8, y - LEGEND_PX as i32 / 2),
            font.clone(),
        ))?;
    }
    if shown < entries.len() {
        let y = top + shown as i32 * ROW_PX;
        area.draw(&Text::new(
            format!("+{} more", entries.len() - shown),
            (10, y - LEGEND_PX as i32 / 2),
            font,
        ))?;
    }
    Ok(())
}
