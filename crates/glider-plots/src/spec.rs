//! The plot spec: what each figure draws (deserialised from JSON with serde, unknown fields
//! refused), its validation, and the JSON parse that names the figure and field an error is in.

use serde::de::{Deserializer, SeqAccess, Visitor};
use serde::{Deserialize, Serialize};
use std::fmt;

use crate::PlotError;

/// A colour, 0-255 per channel.
pub type Rgb = [u8; 3];

/// Largest figure side, pixels (a spec asking for more is refused rather than allocated).
pub const MAX_SIDE_PX: u32 = 8000;

/// The figures to draw and their resolution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlotSpec {
    /// Pixels per inch: a figure of `size_in` `[w, h]` is `round(w * dpi)` x `round(h * dpi)` px.
    pub dpi: f64,
    pub figures: Vec<Figure>,
}

/// One figure, by its `kind`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Figure {
    Bars(BarsFigure),
    Boxes(BoxesFigure),
    Panels(PanelsFigure),
}

/// The valid values of a figure's `kind`.
pub const FIGURE_KINDS: [&str; 3] = ["bars", "boxes", "panels"];

impl Figure {
    /// The file name the figure is returned under.
    pub fn name(&self) -> &str {
        match self {
            Figure::Bars(f) => &f.name,
            Figure::Boxes(f) => &f.name,
            Figure::Panels(f) => &f.name,
        }
    }

    /// The figure's size, inches.
    pub fn size_in(&self) -> [f64; 2] {
        match self {
            Figure::Bars(f) => f.size_in,
            Figure::Boxes(f) => f.size_in,
            Figure::Panels(f) => f.size_in,
        }
    }
}

/// One bar per tick, on one axes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BarsFigure {
    pub name: String,
    pub size_in: [f64; 2],
    pub title: String,
    pub ylabel: String,
    /// One per bar; may contain "\n" (lines centred).
    pub ticks: Vec<String>,
    /// Bar heights; null (or non-finite): no bar.
    pub values: Vec<Option<f64>>,
    pub colors: Vec<Rgb>,
    /// Text just above each bar (null: none).
    pub value_labels: Vec<Option<String>>,
    /// A dashed black horizontal line.
    #[serde(default)]
    pub hline: Option<f64>,
    /// A log-scale y axis labelled in plain numbers.
    pub log_y: bool,
}

/// One box per tick (matplotlib's `boxplot(showmeans=True)`), on one axes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxesFigure {
    pub name: String,
    pub size_in: [f64; 2],
    pub title: String,
    pub ylabel: String,
    pub ticks: Vec<String>,
    /// One sample per box; null or non-finite values are ignored.
    #[serde(deserialize_with = "nullable_f64_rows")]
    pub data: Vec<Vec<f64>>,
    pub log_y: bool,
    /// Drawn inside the axes, upper right, with a frame.
    pub legend: Vec<LegendItem>,
}

/// A grid of line panels with a legend below them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PanelsFigure {
    pub name: String,
    pub size_in: [f64; 2],
    pub suptitle: String,
    pub rows: usize,
    pub cols: usize,
    /// Row-major; fewer than `rows * cols` leaves the rest blank.
    pub panels: Vec<Panel>,
    /// Below all panels, centred, no frame.
    pub legend: Vec<LegendItem>,
    pub legend_cols: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Panel {
    pub title: String,
    pub xlabel: String,
    pub ylabel: String,
    pub invert_y: bool,
    /// The y range (`[lo, hi]`, data outside it clipped); null: the data's range plus a margin.
    #[serde(default)]
    pub ylim: Option<[f64; 2]>,
    /// A light grey horizontal span behind everything.
    #[serde(default)]
    pub band: Option<[f64; 2]>,
    /// A thin black horizontal line.
    #[serde(default)]
    pub hline: Option<f64>,
    pub lines: Vec<Line>,
    pub markers: Vec<Marker>,
    pub annotations: Vec<Annotation>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Line {
    /// Non-finite (null) points break the line.
    #[serde(deserialize_with = "nullable_f64s")]
    pub x: Vec<f64>,
    #[serde(deserialize_with = "nullable_f64s")]
    pub y: Vec<f64>,
    pub color: Rgb,
    pub dash: Dash,
    /// Pixels.
    pub width: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Dash {
    #[default]
    Solid,
    Dashed,
    Dashdot,
    Dotted,
}

/// An "X" marker with a black edge.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Marker {
    pub x: f64,
    pub y: f64,
    pub color: Rgb,
}

/// Small text at a data point plus an offset (pixels, `dy` positive: up).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Annotation {
    pub x: f64,
    pub y: f64,
    pub text: String,
    pub color: Rgb,
    pub offset_px: [f64; 2],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LegendItem {
    pub label: String,
    pub kind: LegendKind,
    pub color: Rgb,
    /// For a "line".
    #[serde(default)]
    pub dash: Dash,
    /// For a "line": pixels (default 1.5).
    #[serde(default)]
    pub width: Option<f64>,
    /// For a "marker".
    #[serde(default)]
    pub marker: Option<MarkerShape>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LegendKind {
    Line,
    Marker,
    Patch,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MarkerShape {
    /// Filled (the boxes' mean marker).
    Triangle,
    /// Hollow (the boxes' outliers).
    Circle,
    /// A filled "X" with a black edge (the panels' markers).
    X,
}

/// `[number|null, ...]` as f64s, null read as NaN.
fn nullable_f64s<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    struct V;
    impl<'de> Visitor<'de> for V {
        type Value = Vec<f64>;
        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("an array of numbers or nulls")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<f64>, A::Error> {
            let mut out = Vec::with_capacity(seq.size_hint().unwrap_or(0));
            while let Some(v) = seq.next_element::<Option<f64>>()? {
                out.push(v.unwrap_or(f64::NAN));
            }
            Ok(out)
        }
    }
    d.deserialize_seq(V)
}

/// `[[number|null, ...], ...]`, null read as NaN.
fn nullable_f64_rows<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Vec<f64>>, D::Error> {
    #[derive(Deserialize)]
    #[serde(transparent)]
    struct Row(#[serde(deserialize_with = "nullable_f64s")] Vec<f64>);
    let rows = Vec::<Row>::deserialize(d)?;
    Ok(rows.into_iter().map(|r| r.0).collect())
}

// ---------------------------------------------------------------------------------------------
// parsing with errors that say where

/// Parse a spec, refusing unknown fields; an error names the figure (index from 0, and name)
/// and the path of the field inside it.
/// Python's `json.dumps` writes NaN and infinities as the (non-JSON) tokens `NaN`,
/// `Infinity` and `-Infinity`: they are read as null (a missing value).
pub(crate) fn parse_json(json: &str) -> Result<PlotSpec, PlotError> {
    match serde_json::from_str::<PlotSpec>(json) {
        Ok(spec) => Ok(spec),
        Err(e) => match non_finite_tokens_to_null(json) {
            Some(fixed) => parse_json(&fixed),
            None => Err(diagnose(json, e)),
        },
    }
}

/// `json` with the tokens `NaN`, `Infinity` and `-Infinity` outside strings replaced by
/// `null`, or None if it has none.
fn non_finite_tokens_to_null(json: &str) -> Option<String> {
    let b = json.as_bytes();
    let mut out = String::with_capacity(json.len());
    let (mut start, mut i, mut in_string, mut changed) = (0, 0, false, false);
    while i < b.len() {
        let c = b[i];
        if in_string {
            match c {
                b'\\' => i += 1,
                b'"' => in_string = false,
                _ => {}
            }
            i += 1;
            continue;
        }
        if c == b'"' {
            in_string = true;
            i += 1;
            continue;
        }
        let token = [&b"-Infinity"[..], b"Infinity", b"NaN"]
            .into_iter()
            .find(|t| b[i..].starts_with(t));
        if let Some(t) = token {
            out.push_str(&json[start..i]);
            out.push_str("null");
            i += t.len();
            start = i;
            changed = true;
            continue;
        }
        i += 1;
    }
    if !changed {
        return None;
    }
    out.push_str(&json[start..]);
    Some(out)
}

/// The fast parse failed with `e`: find which figure and field it was (slow, errors only).
fn diagnose(json: &str, e: serde_json::Error) -> PlotError {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Top<'a> {
        #[allow(dead_code)]
        dpi: f64,
        #[serde(borrow)]
        figures: Vec<&'a serde_json::value::RawValue>,
    }
    let top: Top<'_> = match serde_json::from_str(json) {
        Ok(t) => t,
        Err(e2) if e2.is_syntax() || e2.is_eof() => {
            return PlotError::new(format!("spec: invalid JSON: {e2}"))
        }
        Err(e2) => return PlotError::new(format!("spec: {e2}")),
    };
    for (i, raw) in top.figures.iter().enumerate() {
        let mut value: serde_json::Value = match serde_json::from_str(raw.get()) {
            Ok(v) => v,
            Err(e2) => return PlotError::new(format!("figure {i}: {e2}")),
        };
        let Some(obj) = value.as_object_mut() else {
            return PlotError::new(format!("figure {i}: expected an object, got {}", raw.get()));
        };
        let name = match obj.get("name") {
            Some(serde_json::Value::String(s)) => s.clone(),
            _ => "?".to_string(),
        };
        let kinds = FIGURE_KINDS.join(", ");
        let kind = match obj.remove("kind") {
            Some(serde_json::Value::String(k)) => k,
            Some(other) => {
                return PlotError::new(format!(
                    "figure {i} ({name}): kind must be a string, got {other} (valid kinds: {kinds})"
                ))
            }
            None => {
                return PlotError::new(format!(
                    "figure {i} ({name}): missing field `kind` (valid kinds: {kinds})"
                ))
            }
        };
        let result = match kind.as_str() {
            "bars" => typed::<BarsFigure>(value),
            "boxes" => typed::<BoxesFigure>(value),
            "panels" => typed::<PanelsFigure>(value),
            _ => Err(format!("unknown kind {kind:?} (valid kinds: {kinds})")),
        };
        if let Err(msg) = result {
            return PlotError::new(format!("figure {i} ({name}): {msg}"));
        }
    }
    PlotError::new(format!("spec: {e}"))
}

fn typed<T: for<'de> Deserialize<'de>>(value: serde_json::Value) -> Result<(), String> {
    match serde_path_to_error::deserialize::<_, T>(value) {
        Ok(_) => Ok(()),
        Err(e) => {
            let path = e.path().to_string();
            let inner = e.into_inner();
            if path == "." {
                Err(inner.to_string())
            } else {
                Err(format!("{path}: {inner}"))
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// validation

/// Refuse what cannot be drawn, naming where it is ("figure 3 (cost_x.png): panel 2: line 1:
/// ...", indices from 0).
pub(crate) fn validate(spec: &PlotSpec) -> Result<(), PlotError> {
    if !(spec.dpi.is_finite() && spec.dpi > 0.0 && spec.dpi <= 2400.0) {
        return Err(PlotError::new(format!(
            "spec: dpi must be a number in (0, 2400], got {}",
            spec.dpi
        )));
    }
    for (i, fig) in spec.figures.iter().enumerate() {
        validate_figure(fig, spec.dpi)
            .map_err(|m| PlotError::new(format!("figure {i} ({}): {m}", fig.name())))?;
    }
    Ok(())
}

/// The pixel size of a figure: `round(size_in * dpi)`.
pub fn pixel_size(size_in: [f64; 2], dpi: f64) -> (u32, u32) {
    let side = |v: f64| (v * dpi).round().clamp(1.0, f64::from(MAX_SIDE_PX)) as u32;
    (side(size_in[0]), side(size_in[1]))
}

fn validate_figure(fig: &Figure, dpi: f64) -> Result<(), String> {
    if fig.name().is_empty() {
        return Err("name is empty".into());
    }
    let [w, h] = fig.size_in();
    let max_in = f64::from(MAX_SIDE_PX) / dpi;
    for (what, v) in [("width", w), ("height", h)] {
        if !(v.is_finite() && v * dpi >= 16.0 && v <= max_in) {
            return Err(format!(
                "size_in: {what} must be a number from {:.3} to {max_in:.3} in (16 to \
                 {MAX_SIDE_PX} px at dpi {dpi}), got {v}",
                16.0 / dpi
            ));
        }
    }
    match fig {
        Figure::Bars(b) => {
            let n = b.ticks.len();
            for (what, len) in [
                ("values", b.values.len()),
                ("colors", b.colors.len()),
                ("value_labels", b.value_labels.len()),
            ] {
                if len != n {
                    return Err(format!(
                        "{what} has {len} entries but ticks has {n} (one per bar)"
                    ));
                }
            }
            finite_opt("hline", b.hline)?;
        }
        Figure::Boxes(b) => {
            if b.data.len() != b.ticks.len() {
                return Err(format!(
                    "data has {} samples but ticks has {} (one per box)",
                    b.data.len(),
                    b.ticks.len()
                ));
            }
            validate_legend(&b.legend)?;
        }
        Figure::Panels(p) => {
            if p.rows == 0 || p.cols == 0 || p.rows > 50 || p.cols > 50 {
                return Err(format!(
                    "rows and cols must be from 1 to 50, got rows {} cols {}",
                    p.rows, p.cols
                ));
            }
            if p.panels.len() > p.rows * p.cols {
                return Err(format!(
                    "{} panels do not fit in rows {} x cols {}",
                    p.panels.len(),
                    p.rows,
                    p.cols
                ));
            }
            if p.legend_cols == 0 && !p.legend.is_empty() {
                return Err("legend_cols must be at least 1".into());
            }
            validate_legend(&p.legend)?;
            for (k, panel) in p.panels.iter().enumerate() {
                validate_panel(panel).map_err(|m| format!("panel {k}: {m}"))?;
            }
        }
    }
    Ok(())
}

fn finite_opt(what: &str, v: Option<f64>) -> Result<(), String> {
    match v {
        Some(x) if !x.is_finite() => Err(format!("{what} must be finite or null, got {x}")),
        _ => Ok(()),
    }
}

fn validate_range(what: &str, r: Option<[f64; 2]>, distinct: bool) -> Result<(), String> {
    if let Some([lo, hi]) = r {
        if !(lo.is_finite() && hi.is_finite()) || (distinct && lo == hi) {
            return Err(format!(
                "{what} must be [lo, hi] with finite{} values, got [{lo}, {hi}]",
                if distinct { ", different" } else { "" }
            ));
        }
    }
    Ok(())
}

fn validate_panel(p: &Panel) -> Result<(), String> {
    validate_range("ylim", p.ylim, true)?;
    validate_range("band", p.band, false)?;
    finite_opt("hline", p.hline)?;
    for (j, l) in p.lines.iter().enumerate() {
        if l.x.len() != l.y.len() {
            return Err(format!(
                "line {j}: x and y have different lengths ({}, {})",
                l.x.len(),
                l.y.len()
            ));
        }
        if !(l.width.is_finite() && (0.0..=100.0).contains(&l.width)) {
            return Err(format!(
                "line {j}: width must be from 0 to 100 px, got {}",
                l.width
            ));
        }
    }
    for (j, m) in p.markers.iter().enumerate() {
        if !(m.x.is_finite() && m.y.is_finite()) {
            return Err(format!(
                "marker {j}: x and y must be finite, got ({}, {})",
                m.x, m.y
            ));
        }
    }
    for (j, a) in p.annotations.iter().enumerate() {
        let finite = [a.x, a.y, a.offset_px[0], a.offset_px[1]]
            .iter()
            .all(|v| v.is_finite());
        if !finite {
            return Err(format!(
                "annotation {j}: x, y and offset_px must be finite, got ({}, {}) offset {:?}",
                a.x, a.y, a.offset_px
            ));
        }
    }
    Ok(())
}

fn validate_legend(items: &[LegendItem]) -> Result<(), String> {
    for (j, it) in items.iter().enumerate() {
        if it.kind == LegendKind::Marker && it.marker.is_none() {
            return Err(format!(
                "legend item {j} ({}): kind \"marker\" needs marker: \"triangle\", \"circle\" or \"x\"",
                it.label
            ));
        }
        if let Some(w) = it.width {
            if !(w.is_finite() && (0.0..=100.0).contains(&w)) {
                return Err(format!(
                    "legend item {j} ({}): width must be from 0 to 100 px, got {w}",
                    it.label
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn python_non_finite_tokens_read_as_null() {
        let s = r#"{"a": [NaN, -Infinity, 1, Infinity], "b": "NaN \"Infinity\"", "c":NaN}"#;
        assert_eq!(
            non_finite_tokens_to_null(s).unwrap(),
            r#"{"a": [null, null, 1, null], "b": "NaN \"Infinity\"", "c":null}"#
        );
        assert_eq!(non_finite_tokens_to_null(r#"{"b": "NaN"}"#), None);
    }
}
