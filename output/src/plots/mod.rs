//! The run's figures, after the paper's Figures 6–9, as PNG files; and Figure 5 (one run per
//! safety method, side by side) for `hawk compare --figure`.
//!
//! Text is drawn with DejaVu Sans compiled into the binary (the `dejavu` crate through
//! plotters' `ab_glyph` feature), so rendering needs no system font packages.

mod data;
mod fig5;
mod fig6;
mod latency;
pub mod legend;
pub mod style;
mod timeseries;
mod top;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use hawk_model::msg::{Telemetry, WorldRow};
use plotters::prelude::*;
use plotters::style::register_font;

use data::RunData;
pub use fig5::{fig5_size, render_fig5, Fig5Panel, Mark, MarkKind};
pub use latency::{render_latency, LATENCY_FILE};

/// File names [`render_all`] writes, in order.
pub const FIGURE_FILES: [&str; 4] = [
    "fig6_trajectories.png",
    "fig7_states.png",
    "fig8_controls.png",
    "fig9_sync.png",
];

/// How the figures are drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotOptions {
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// Longest series drawn; longer ones are thinned to every k-th sample (always keeping the
    /// last), which a line at this resolution cannot tell apart from the full series.
    pub max_points: usize,
}

impl Default for PlotOptions {
    fn default() -> Self {
        PlotOptions {
            width: 1600,
            height: 1000,
            max_points: 2000,
        }
    }
}

/// Why a figure could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The plot folder could not be created.
    #[error("cannot create plot folder {path}: {source}")]
    Dir {
        /// The folder.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// plotters rejected the embedded DejaVu font.
    #[error("the embedded DejaVu font was rejected by plotters")]
    Font,
    /// plotters failed to draw a figure.
    #[error("cannot draw {path}: {message}")]
    Draw {
        /// The figure's file.
        path: PathBuf,
        /// What plotters said.
        message: String,
    },
    /// The plot size is below 400 × 300 px.
    #[error("plot size {width}x{height} is too small (at least 400x300)")]
    Size {
        /// The requested width (px).
        width: u32,
        /// The requested height (px).
        height: u32,
    },
}

/// Font family name the figures ask for; bound to DejaVu Sans once per process.
pub const FONT: &str = "sans-serif";

/// plotters keeps its ab_glyph fonts in a process-wide table, so registration is global by
/// necessity; doing it once keeps repeated calls cheap and idempotent.
pub fn register_fonts() -> Result<(), PlotError> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
            && register_font(FONT, FontStyle::Bold, dejavu::sans::bold()).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font)
    }
}

/// Renders Figures 6–9 of the run into `dir` (created if missing) and returns the paths
/// written, in the order of [`FIGURE_FILES`].
///
/// `agents` and `world` may be in any order and may be empty (the figures then say so).
pub fn render_all(
    dir: &Path,
    agents: &[Telemetry],
    world: &[WorldRow],
    opts: &PlotOptions,
) -> Result<Vec<PathBuf>, PlotError> {
    if opts.width < 400 || opts.height < 300 {
        return Err(PlotError::Size {
            width: opts.width,
            height: opts.height,
        });
    }
    register_fonts()?;
    std::fs::create_dir_all(dir).map_err(|source| PlotError::Dir {
        path: dir.to_path_buf(),
        source,
    })?;
    let run = RunData::new(agents, world, opts.max_points);
    let size = (opts.width, opts.height);

    let mut written = Vec::with_capacity(FIGURE_FILES.len());
    for (i, name) in FIGURE_FILES.iter().enumerate() {
        let path = dir.join(name);
        let drawn = {
            let root = BitMapBackend::new(&path, size).into_drawing_area();
            match i {
                0 => fig6::draw(&root, &run),
                1 => timeseries::fig7(&root, &run),
                2 => timeseries::fig8(&root, &run),
                _ => timeseries::fig9(&root, &run),
            }
            .and_then(|()| root.present())
            .map_err(|e| e.to_string())
        };
        drawn.map_err(|message| PlotError::Draw {
            path: path.clone(),
            message,
        })?;
        written.push(path);
    }
    Ok(written)
}
