//! Colours and text sizes shared by the figures.

use plotters::style::{HSLColor, RGBColor};

/// Text size of a figure's title (px).
pub const TITLE_PX: u32 = 26;
/// Text size of a panel's caption (px).
pub const CAPTION_PX: u32 = 20;
/// Text size of the axis labels (px).
pub const LABEL_PX: u32 = 16;
/// Text size of a legend (px).
pub const LEGEND_PX: u32 = 15;

/// Ten well-separated colours (the "tab10" set) for the first UAVs.
const UAV_COLOURS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
    RGBColor(127, 127, 127),
    RGBColor(31, 31, 120),
];

/// The threats' colour.
pub const THREAT: RGBColor = RGBColor(214, 39, 40);
/// The targets' colour.
pub const TARGET: RGBColor = RGBColor(90, 90, 90);

/// Colour of the `i`-th UAV (by position in the run, not by id).
pub fn uav_colour(i: usize) -> RGBColor {
    if let Some(c) = UAV_COLOURS.get(i) {
        return *c;
    }
    // Golden-angle hue steps keep any number of further colours apart.
    let h = ((i as f64) * 0.618_033_988_75).fract();
    let (r, g, b) = hsl_to_rgb(HSLColor(h, 0.65, 0.45));
    RGBColor(r, g, b)
}

fn hsl_to_rgb(c: HSLColor) -> (u8, u8, u8) {
    use plotters::style::Color;
    c.rgb()
}

/// Tick-label counts that keep labels apart on an area of `w`×`h` px (one per ~110 px
/// across, ~32 px up).
pub fn label_counts(w: u32, h: u32) -> (usize, usize) {
    (
        (w as usize / 110).clamp(2, 12),
        (h as usize / 32).clamp(3, 10),
    )
}
