//! The leaderboard's PNG figures, drawn with plotters (bitmap backend, the embedded DejaVu
//! Sans through its ab_glyph text) from a [`PlotSpec`], in the look of the matplotlib
//! originals: score bars, per-track cost boxes (`boxplot(showmeans=True)`), and panels of
//! depth and tracking-error traces.
//!
//! ```no_run
//! let spec = std::fs::read_to_string("spec.json").unwrap();
//! for (name, png) in glider_plots::render_json(&spec).unwrap() {
//!     std::fs::write(name, png).unwrap();
//! }
//! ```
//!
//! The same spec gives the same bytes (no clock, no randomness, no system fonts); the figures
//! are drawn in parallel (rayon) and returned in the spec's order.

mod axes;
mod canvas;
mod figures;
mod spec;
mod stats;

use std::sync::Mutex;

pub use spec::{
    pixel_size, Annotation, BarsFigure, BoxesFigure, Dash, Figure, LegendItem, LegendKind, Line,
    Marker, MarkerShape, Panel, PanelsFigure, PlotSpec, Rgb, FIGURE_KINDS, MAX_SIDE_PX,
};
pub use stats::{box_stats, quantile_sorted, BoxStats};

/// What was wrong with a spec (naming the figure, by index from 0 and name, and the field), or
/// a drawing failure.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct PlotError(String);

impl PlotError {
    pub(crate) fn new(msg: impl Into<String>) -> Self {
        Self(msg.into())
    }

    pub fn message(&self) -> &str {
        &self.0
    }
}

/// The PNG of each figure of `spec`, `(name, bytes)` in the spec's order.
pub fn render(spec: &PlotSpec) -> Result<Vec<(String, Vec<u8>)>, PlotError> {
    spec::validate(spec)?;
    canvas::init_font()?;
    let n = spec.figures.len();
    // the most work first, each figure taken by the next free thread: the two large trace
    // figures start at once on two cores, the small ones fill in around them
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(work(&spec.figures[i], spec.dpi)));
    type Slot = Mutex<Option<Result<Vec<u8>, PlotError>>>;
    let slots: Vec<Slot> = (0..n).map(|_| Mutex::new(None)).collect();
    rayon::scope_fifo(|s| {
        for &i in &order {
            let slot = &slots[i];
            let fig = &spec.figures[i];
            s.spawn_fifo(move |_| {
                let png = render_figure(fig, spec.dpi);
                *slot.lock().unwrap_or_else(|e| e.into_inner()) = Some(png);
            });
        }
    });
    slots
        .into_iter()
        .zip(&spec.figures)
        .enumerate()
        .map(|(i, (slot, fig))| {
            let png = slot
                .into_inner()
                .unwrap_or_else(|e| e.into_inner())
                .unwrap_or_else(|| Err(PlotError::new("not drawn")));
            png.map(|png| (fig.name().to_string(), png))
                .map_err(|e| PlotError::new(format!("figure {i} ({}): {e}", fig.name())))
        })
        .collect()
}

/// A figure's drawing work, roughly: its pixels plus its line points (a point costs about as
/// much as 16 pixels).
fn work(fig: &Figure, dpi: f64) -> u64 {
    let (w, h) = pixel_size(fig.size_in(), dpi);
    let points: usize = match fig {
        Figure::Panels(p) => p
            .panels
            .iter()
            .flat_map(|panel| &panel.lines)
            .map(|l| l.x.len())
            .sum(),
        Figure::Boxes(b) => b.data.iter().map(Vec::len).sum(),
        Figure::Bars(_) => 0,
    };
    u64::from(w) * u64::from(h) + 16 * points as u64
}

/// [`render`] of a spec in JSON (unknown fields refused).
pub fn render_json(spec_json: &str) -> Result<Vec<(String, Vec<u8>)>, PlotError> {
    render(&spec::parse_json(spec_json)?)
}

/// Parse (and validate) a spec in JSON without drawing it.
pub fn parse_spec(spec_json: &str) -> Result<PlotSpec, PlotError> {
    let spec = spec::parse_json(spec_json)?;
    spec::validate(&spec)?;
    Ok(spec)
}

fn render_figure(fig: &Figure, dpi: f64) -> Result<Vec<u8>, PlotError> {
    let (w, h) = pixel_size(fig.size_in(), dpi);
    // white
    let mut buf = vec![255u8; canvas::Canvas::sample_buffer_len(w, h)];
    let mut c = canvas::Canvas::new(&mut buf, w, h, dpi)?;
    match fig {
        Figure::Bars(f) => figures::draw_bars(&mut c, f),
        Figure::Boxes(f) => figures::draw_boxes(&mut c, f),
        Figure::Panels(f) => figures::draw_panels(&mut c, f),
    }
    let err = c.take_error();
    drop(c);
    if let Some(e) = err {
        return Err(PlotError::new(format!("drawing failed: {e}")));
    }
    canvas::finish(&buf, w, h)
}
