//! The three kinds of figure: bars and boxes (one axes each, fixed margins) and a grid of line
//! panels with a legend below, drawn on a `Canvas` in the layout matplotlib gives them.

use crate::axes::{
    data_range, draw_decor, limits, nbins, snap, ticks_for, Axes, Decor, Scale, Ticks, MARGIN,
    TICK_PT,
};
use crate::canvas::{Canvas, Cap, HAlign, TextStyle, VAlign, BLACK_RGB, WHITE_RGB};
use crate::spec::{
    BarsFigure, BoxesFigure, Dash, LegendItem, LegendKind, MarkerShape, Panel, PanelsFigure, Rgb,
};
use crate::stats::box_stats;

/// The one-axes figures' margins, inches: left (a two-line y label and its ticks), right,
/// bottom (two-line tick labels), top (the title).
const MARGINS_IN: (f64, f64, f64, f64) = (1.0, 0.15, 0.7, 0.4);
/// The panels' margins, inches (left, right, bottom at least, top), and the space between
/// them (fractions of a panel's width, height).
const PANEL_MARGINS_IN: (f64, f64, f64, f64) = (0.75, 0.15, 1.0, 0.8);
const WSPACE: f64 = 0.2;
const HSPACE: f64 = 0.4;
/// Font sizes, points: categorical tick labels and the texts above bars, the boxes' legend,
/// the panels' legend, suptitle and annotations.
const CAT_TICK_PT: f64 = 8.0;
const VALUE_PT: f64 = 8.0;
const BOX_LEGEND_PT: f64 = 7.0;
const PANEL_LEGEND_PT: f64 = 8.0;
const SUPTITLE_PT: f64 = 10.0;
const ANNOTATION_PT: f64 = 7.0;
/// Marker sizes, points (matplotlib's `markersize`): the boxes' outliers and means, the
/// panels' "X".
const BOX_MARKER_PT: f64 = 6.0;
const X_MARKER_PT: f64 = 8.0;
/// Line widths, points.
const BOX_LW_PT: f64 = 1.0;
const MARKER_EDGE_PT: f64 = 1.0;
const BARS_HLINE_PT: f64 = 0.8;
const PANEL_HLINE_PT: f64 = 0.6;
/// tab:orange and tab:green, the boxes' median and mean.
const MEDIAN_RGB: Rgb = [255, 127, 14];
const MEAN_RGB: Rgb = [44, 160, 44];
const LEGEND_EDGE_RGB: Rgb = [204, 204, 204];
/// How far outside the axes data drawing is wiped (pixels): strokes and markers are cut at
/// the axes edge.
const WIPE_PX: f64 = 16.0;

/// matplotlib's dash patterns (on, off, ... in line widths).
pub(crate) fn dash_pattern(d: Dash, width_px: f64) -> Vec<f64> {
    let base: &[f64] = match d {
        Dash::Solid => &[],
        Dash::Dashed => &[3.7, 1.6],
        Dash::Dashdot => &[6.4, 1.6, 1.0, 1.6],
        Dash::Dotted => &[1.0, 1.65],
    };
    base.iter().map(|v| v * width_px).collect()
}

fn one_axes_box(c: &Canvas<'_>) -> (f64, f64, f64, f64) {
    let (l, r, b, t) = MARGINS_IN;
    (l * c.dpi, t * c.dpi, c.w - r * c.dpi, c.h - b * c.dpi)
}

/// Wipe what was drawn just outside the axes (before their frame and labels are drawn).
fn wipe_outside(c: &mut Canvas<'_>, ax: &Axes) {
    let lw = c.pt(0.8) / 2.0;
    let (x0, y0, x1, y1) = (ax.x0 - lw, ax.y0 - lw, ax.x1 + lw, ax.y1 + lw);
    let m = WIPE_PX;
    c.fill_rect(x0 - m, y0 - m, x1 + m, y0, WHITE_RGB);
    c.fill_rect(x0 - m, y1, x1 + m, y1 + m, WHITE_RGB);
    c.fill_rect(x0 - m, y0, x0, y1, WHITE_RGB);
    c.fill_rect(x1, y0, x1 + m, y1, WHITE_RGB);
}

fn categorical_ticks(labels: &[String]) -> Ticks {
    Ticks {
        major: labels
            .iter()
            .enumerate()
            .map(|(i, s)| (i as f64, s.clone()))
            .collect(),
        minor: Vec::new(),
    }
}

fn y_ticks(c: &Canvas<'_>, s: &Scale) -> Ticks {
    ticks_for(s, nbins(s.length(), c.dpi, TICK_PT, true))
}

pub(crate) fn draw_bars(c: &mut Canvas<'_>, f: &BarsFigure) {
    let n = f.ticks.len();
    let log = f.log_y;
    let values: Vec<f64> = f
        .values
        .iter()
        .map(|v| {
            v.filter(|x| x.is_finite() && (!log || *x > 0.0))
                .unwrap_or(f64::NAN)
        })
        .collect();
    let span = (n.max(1) - 1) as f64 + 0.8;
    let (xlo, xhi) = (-0.4 - MARGIN * span, span - 0.4 + MARGIN * span);
    let mut ys: Vec<f64> = values.clone();
    ys.extend(f.hline);
    let (ylo, yhi) = if log {
        limits(data_range(ys, true), true, MARGIN, None)
    } else {
        ys.push(0.0);
        limits(data_range(ys, false), false, MARGIN, Some(0.0))
    };
    let ax = Axes::new(one_axes_box(c), (xlo, xhi, false), (ylo, yhi, log, false));
    for (i, &v) in values.iter().enumerate() {
        if !v.is_finite() {
            continue;
        }
        let (xa, xb) = (ax.xs.map(i as f64 - 0.4), ax.xs.map(i as f64 + 0.4));
        let base = if log { ax.y1 } else { ax.ys.map(0.0) };
        c.fill_rect(xa, base, xb, ax.ys.map(v), f.colors[i]);
    }
    if let Some(h) = f.hline {
        let y = ax.ys.map(h);
        if y.is_finite() {
            let w = c.pt(BARS_HLINE_PT);
            let y = snap(y);
            let pattern = dash_pattern(Dash::Dashed, w);
            c.polyline(
                &[(ax.x0, y), (ax.x1, y)],
                w,
                BLACK_RGB,
                &pattern,
                Cap::Butt,
                None,
            );
        }
    }
    categorical_frame(c, &ax, &f.title, &f.ylabel, &f.ticks);
    for (i, label) in f.value_labels.iter().enumerate() {
        let Some(label) = label else { continue };
        let v = values[i];
        let y = if v.is_finite() {
            ax.ys.map(v)
        } else if log {
            ax.y1
        } else {
            ax.ys.map(0.0)
        };
        let x = ax.xs.map(i as f64);
        let style = TextStyle::new(VALUE_PT);
        c.text(label, x, y, style, HAlign::Center, VAlign::Bottom, false);
    }
}

pub(crate) fn draw_boxes(c: &mut Canvas<'_>, f: &BoxesFigure) {
    let n = f.ticks.len();
    let log = f.log_y;
    let samples: Vec<Vec<f64>> = f
        .data
        .iter()
        .map(|d| {
            d.iter()
                .copied()
                .filter(|v| v.is_finite() && (!log || *v > 0.0))
                .collect()
        })
        .collect();
    let stats: Vec<_> = samples.iter().map(|s| box_stats(s)).collect();
    let (xlo, xhi) = (-0.5, n.max(1) as f64 - 0.5);
    let range = data_range(samples.iter().flatten().copied(), log);
    let (ylo, yhi) = limits(range, log, MARGIN, None);
    let ax = Axes::new(one_axes_box(c), (xlo, xhi, false), (ylo, yhi, log, false));
    let width = (0.15 * (n.max(1) - 1) as f64).clamp(0.15, 0.5);
    let lw = c.pt(BOX_LW_PT);
    let clip = Some(ax.clip());
    let stroke = |c: &mut Canvas<'_>, pts: &[(f64, f64)], color: Rgb| {
        if pts.iter().all(|p| p.0.is_finite() && p.1.is_finite()) {
            c.polyline(pts, lw, color, &[], Cap::Butt, clip);
        }
    };
    // what the legend should not cover: each box with its whiskers, its outliers
    let mut occupied: Vec<(f64, f64, f64, f64)> = Vec::new();
    for (i, st) in stats.iter().enumerate() {
        let Some(st) = st else { continue };
        // on pixel centres, as matplotlib snaps these horizontal and vertical lines
        let x = i as f64;
        let sx = |v: f64| snap(ax.xs.map(v));
        let (xm, xl, xr) = (sx(x), sx(x - width / 2.0), sx(x + width / 2.0));
        let (cl, cr) = (sx(x - width / 4.0), sx(x + width / 4.0));
        let y = |v: f64| snap(ax.ys.map(v));
        // whiskers, caps, box, median (matplotlib's drawing order)
        stroke(c, &[(xm, y(st.q1)), (xm, y(st.whislo))], BLACK_RGB);
        stroke(c, &[(xm, y(st.q3)), (xm, y(st.whishi))], BLACK_RGB);
        stroke(c, &[(cl, y(st.whislo)), (cr, y(st.whislo))], BLACK_RGB);
        stroke(c, &[(cl, y(st.whishi)), (cr, y(st.whishi))], BLACK_RGB);
        let (b, t) = (y(st.q1), y(st.q3));
        stroke(c, &[(xl, b), (xr, b), (xr, t), (xl, t), (xl, b)], BLACK_RGB);
        stroke(c, &[(xl, y(st.median)), (xr, y(st.median))], MEDIAN_RGB);
        let ms = c.pt(BOX_MARKER_PT);
        let (ya, yb) = (y(st.whishi), y(st.whislo));
        if ya.is_finite() && yb.is_finite() {
            occupied.push((xl, ya.min(yb), xr, ya.max(yb)));
        }
        for &v in &st.fliers {
            let yv = y(v);
            if yv.is_finite() {
                occupied.push((xm - ms / 2.0, yv - ms / 2.0, xm + ms / 2.0, yv + ms / 2.0));
            }
        }
        for &v in &st.fliers {
            draw_marker(c, MarkerShape::Circle, xm, y(v), ms, BLACK_RGB);
        }
        draw_marker(c, MarkerShape::Triangle, xm, y(st.mean), ms, MEAN_RGB);
    }
    categorical_frame(c, &ax, &f.title, &f.ylabel, &f.ticks);
    if !f.legend.is_empty() {
        let layout = LegendLayout::new(c, &f.legend, 1, BOX_LEGEND_PT);
        let pad = c.pt(0.5 * BOX_LEGEND_PT);
        let (w, h) = (layout.w, layout.h);
        // upper right, unless it covers a box and another corner covers fewer (matplotlib's
        // loc="best", which the original used, tries the corners in this order)
        let corners = [
            (ax.x1 - pad - w, ax.y0 + pad),
            (ax.x0 + pad, ax.y0 + pad),
            (ax.x0 + pad, ax.y1 - pad - h),
            (ax.x1 - pad - w, ax.y1 - pad - h),
        ];
        let m = c.pt(2.0); // touching counts as covering
        let covered = |&(x, y): &(f64, f64)| {
            occupied
                .iter()
                .filter(|r| r.0 - m < x + w && r.2 + m > x && r.1 - m < y + h && r.3 + m > y)
                .count()
        };
        let mut best = corners[0];
        let mut best_n = covered(&best);
        for corner in &corners[1..] {
            let n = covered(corner);
            if n < best_n {
                best = *corner;
                best_n = n;
            }
        }
        layout.draw(c, &f.legend, best.0, best.1, true);
    }
}

/// A marker of `size` pixels centred at (x, y): a filled triangle, a hollow circle, or a
/// filled "X" with a black edge.
pub(crate) fn draw_marker(
    c: &mut Canvas<'_>,
    shape: MarkerShape,
    x: f64,
    y: f64,
    size: f64,
    color: Rgb,
) {
    if !(x.is_finite() && y.is_finite()) {
        return;
    }
    let edge = c.pt(MARKER_EDGE_PT);
    let h = size / 2.0;
    match shape {
        MarkerShape::Triangle => {
            let pts = [(x, y - h), (x - h, y + h), (x + h, y + h)];
            c.fill_polygon(&pts, color);
            let mut ring = pts.to_vec();
            ring.extend([pts[0], pts[1]]);
            c.polyline(&ring, edge, color, &[], Cap::Butt, None);
        }
        MarkerShape::Circle => c.circle(x, y, h, color, false, edge),
        MarkerShape::X => {
            // matplotlib's filled plus (arms a third of the size wide), turned 45 degrees
            const PLUS: [(f64, f64); 12] = [
                (-1.0, -3.0),
                (1.0, -3.0),
                (1.0, -1.0),
                (3.0, -1.0),
                (3.0, 1.0),
                (1.0, 1.0),
                (1.0, 3.0),
                (-1.0, 3.0),
                (-1.0, 1.0),
                (-3.0, 1.0),
                (-3.0, -1.0),
                (-1.0, -1.0),
            ];
            let r = std::f64::consts::FRAC_1_SQRT_2;
            let pts: Vec<(f64, f64)> = PLUS
                .iter()
                .map(|&(u, v)| {
                    let (u, v) = (u * size / 6.0, v * size / 6.0);
                    (x + (u - v) * r, y + (u + v) * r)
                })
                .collect();
            c.fill_polygon(&pts, color);
            let mut ring = pts.clone();
            ring.extend([pts[0], pts[1]]);
            c.polyline(&ring, edge, BLACK_RGB, &[], Cap::Butt, None);
        }
    }
}

/// Where a legend's entries go (matplotlib's: entries down the columns, the first columns one
/// longer when they do not divide evenly; sizes in ems of its font).
struct LegendLayout {
    pt: f64,
    /// Entry indices per column.
    columns: Vec<Vec<usize>>,
    col_w: Vec<f64>,
    row_h: f64,
    w: f64,
    h: f64,
}

impl LegendLayout {
    fn new(c: &Canvas<'_>, items: &[LegendItem], ncols: usize, pt: f64) -> Self {
        let em = c.pt(pt);
        let n = items.len();
        let ncols = ncols.clamp(1, n.max(1));
        let (rows, large) = (n / ncols, n % ncols);
        let mut columns = Vec::with_capacity(ncols);
        let mut next = 0;
        for k in 0..ncols {
            let len = rows + usize::from(k < large);
            columns.push((next..next + len).collect::<Vec<_>>());
            next += len;
        }
        let (a, d, _) = c.line_metrics(pt);
        let row_h = items
            .iter()
            .map(|it| c.text_size(&it.label, pt).1)
            .fold(a + d, f64::max)
            .max(0.7 * em);
        let col_w: Vec<f64> = columns
            .iter()
            .map(|col| {
                let text = col
                    .iter()
                    .map(|&i| c.text_size(&items[i].label, pt).0)
                    .fold(0.0, f64::max);
                2.0 * em + 0.8 * em + text
            })
            .collect();
        let max_rows = columns.iter().map(Vec::len).max().unwrap_or(0) as f64;
        let w = 0.8 * em + col_w.iter().sum::<f64>() + 2.0 * em * (ncols as f64 - 1.0);
        let h = 0.8 * em + max_rows * row_h + 0.5 * em * (max_rows - 1.0).max(0.0);
        Self {
            pt,
            columns,
            col_w,
            row_h,
            w,
            h,
        }
    }

    /// Draw with the top-left corner at (x, y) pixels.
    fn draw(&self, c: &mut Canvas<'_>, items: &[LegendItem], x: f64, y: f64, frame: bool) {
        let em = c.pt(self.pt);
        if frame {
            c.blend_rect(x, y, x + self.w, y + self.h, WHITE_RGB, 0.8);
            let e = c.pt(MARKER_EDGE_PT).min(1.0);
            let (xa, ya, xb, yb) = (snap(x), snap(y), snap(x + self.w), snap(y + self.h));
            let ring = [(xa, ya), (xb, ya), (xb, yb), (xa, yb), (xa, ya), (xb, ya)];
            c.polyline(&ring, e, LEGEND_EDGE_RGB, &[], Cap::Butt, None);
        }
        let (a, _, _) = c.line_metrics(self.pt);
        let mut cx = x + 0.4 * em;
        for (col, &cw) in self.columns.iter().zip(&self.col_w) {
            for (r, &i) in col.iter().enumerate() {
                let it = &items[i];
                let top = y + 0.4 * em + r as f64 * (self.row_h + 0.5 * em);
                let baseline = top + a;
                let mid = baseline - 0.35 * em;
                let (hx0, hx1) = (cx, cx + 2.0 * em);
                match it.kind {
                    LegendKind::Line => {
                        let w = it.width.unwrap_or(c.pt(1.5));
                        let pattern = dash_pattern(it.dash, w);
                        let cap = if it.dash == Dash::Solid {
                            Cap::Projecting
                        } else {
                            Cap::Butt
                        };
                        c.polyline(&[(hx0, mid), (hx1, mid)], w, it.color, &pattern, cap, None);
                    }
                    LegendKind::Marker => {
                        let shape = it.marker.unwrap_or(MarkerShape::Circle);
                        let size = c.pt(match shape {
                            MarkerShape::X => X_MARKER_PT,
                            _ => BOX_MARKER_PT,
                        });
                        draw_marker(c, shape, cx + em, mid, size, it.color);
                    }
                    LegendKind::Patch => {
                        c.fill_rect(hx0, baseline - 0.7 * em, hx1, baseline, it.color);
                    }
                }
                let style = TextStyle::new(self.pt);
                let tx = cx + 2.8 * em;
                c.text(&it.label, tx, top, style, HAlign::Left, VAlign::Top, false);
            }
            cx += cw + 2.0 * em;
        }
    }
}

pub(crate) fn draw_panels(c: &mut Canvas<'_>, f: &PanelsFigure) {
    let (rows, cols) = (f.rows as f64, f.cols as f64);
    let (l, r, b_min, t) = PANEL_MARGINS_IN;
    let legend = (!f.legend.is_empty())
        .then(|| LegendLayout::new(c, &f.legend, f.legend_cols, PANEL_LEGEND_PT));
    // room below the last row: its tick labels and x label, then the legend
    let (a, d, _) = c.line_metrics(TICK_PT);
    let (la, ld, _) = c.line_metrics(crate::axes::LABEL_PT);
    let below_axes = c.pt(3.5 + 3.5) + a + d + c.pt(4.0) + la + ld;
    let legend_h = legend
        .as_ref()
        .map_or(0.0, |lg| lg.h + c.pt(0.5 * PANEL_LEGEND_PT));
    let bottom = (b_min * c.dpi).max(below_axes + legend_h + c.pt(6.0));
    let (left, right, top) = (l * c.dpi, c.w - r * c.dpi, t * c.dpi);
    let pw = (right - left) / (cols + WSPACE * (cols - 1.0));
    let ph = (c.h - bottom - top) / (rows + HSPACE * (rows - 1.0));
    let mut placed = Vec::with_capacity(f.panels.len());
    for (k, p) in f.panels.iter().enumerate() {
        let (row, col) = ((k / f.cols) as f64, (k % f.cols) as f64);
        let x0 = left + col * pw * (1.0 + WSPACE);
        let y0 = top + row * ph * (1.0 + HSPACE);
        let ax = panel_axes(p, (x0, y0, x0 + pw, y0 + ph));
        draw_panel_data(c, p, &ax);
        placed.push(ax);
    }
    for ax in &placed {
        wipe_outside(c, ax);
    }
    for (p, ax) in f.panels.iter().zip(&placed) {
        let xt = ticks_for(&ax.xs, nbins(ax.xs.length(), c.dpi, TICK_PT, false));
        let yt = y_ticks(c, &ax.ys);
        let decor = Decor {
            title: &p.title,
            xlabel: &p.xlabel,
            ylabel: &p.ylabel,
            xtick_pt: TICK_PT,
            ytick_pt: TICK_PT,
        };
        draw_decor(c, ax, &xt, &yt, &decor);
        for an in &p.annotations {
            let (x, y) = (ax.xs.map(an.x), ax.ys.map(an.y));
            // matplotlib draws an annotation only while its point is inside the axes
            if !(x.is_finite() && y.is_finite() && ax.contains(x, y, 1.0)) {
                continue;
            }
            let style = TextStyle {
                pt: ANNOTATION_PT,
                color: an.color,
            };
            let (tx, ty) = (x + an.offset_px[0], y - an.offset_px[1]);
            c.text(
                &an.text,
                tx,
                ty,
                style,
                HAlign::Left,
                VAlign::Baseline,
                false,
            );
        }
    }
    let style = TextStyle::new(SUPTITLE_PT);
    c.text(
        &f.suptitle,
        c.w / 2.0,
        0.02 * c.h,
        style,
        HAlign::Center,
        VAlign::Top,
        false,
    );
    if let Some(lg) = legend {
        let x = (c.w - lg.w) / 2.0;
        let y = c.h - c.pt(0.5 * PANEL_LEGEND_PT) - lg.h;
        lg.draw(c, &f.legend, x, y, false);
    }
}

fn panel_axes(p: &Panel, rect: (f64, f64, f64, f64)) -> Axes {
    let finite_pairs = |l: &crate::spec::Line| {
        l.x.iter()
            .zip(&l.y)
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(|(&x, &y)| (x, y))
            .collect::<Vec<_>>()
    };
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    for l in &p.lines {
        for (x, y) in finite_pairs(l) {
            xs.push(x);
            ys.push(y);
        }
    }
    for m in &p.markers {
        xs.push(m.x);
        ys.push(m.y);
    }
    let (xlo, xhi) = limits(data_range(xs, false), false, MARGIN, None);
    let (ylo, yhi) = match p.ylim {
        Some([lo, hi]) => (lo.min(hi), lo.max(hi)),
        None => {
            ys.extend(p.hline);
            if let Some([a, b]) = p.band {
                ys.extend([a, b]);
            }
            limits(data_range(ys, false), false, MARGIN, None)
        }
    };
    // ylim given high-to-low flips the axis, as matplotlib's set_ylim does
    let flipped = matches!(p.ylim, Some([lo, hi]) if lo > hi);
    Axes::new(
        rect,
        (xlo, xhi, false),
        (ylo, yhi, false, p.invert_y != flipped),
    )
}

fn draw_panel_data(c: &mut Canvas<'_>, p: &Panel, ax: &Axes) {
    let clip = Some(ax.clip());
    if let Some([a, b]) = p.band {
        let (ya, yb) = (ax.ys.map(a), ax.ys.map(b));
        let (ya, yb) = (ya.clamp(ax.y0, ax.y1), yb.clamp(ax.y0, ax.y1));
        c.fill_rect(ax.x0, ya, ax.x1, yb, [230, 230, 230]);
    }
    let mut run: Vec<(f64, f64)> = Vec::new();
    for l in &p.lines {
        let pattern = dash_pattern(l.dash, l.width);
        for (&x, &y) in l.x.iter().zip(&l.y) {
            let (sx, sy) = (ax.xs.map(x), ax.ys.map(y));
            if sx.is_finite() && sy.is_finite() {
                run.push((sx, sy));
            } else {
                c.polyline(&run, l.width, l.color, &pattern, Cap::Projecting, clip);
                run.clear();
            }
        }
        c.polyline(&run, l.width, l.color, &pattern, Cap::Projecting, clip);
        run.clear();
    }
    let ms = c.pt(X_MARKER_PT);
    for m in &p.markers {
        draw_marker(
            c,
            MarkerShape::X,
            ax.xs.map(m.x),
            ax.ys.map(m.y),
            ms,
            m.color,
        );
    }
    // over the lines, as matplotlib's axhline added after them
    if let Some(h) = p.hline {
        let y = ax.ys.map(h);
        if y.is_finite() && y >= ax.y0 && y <= ax.y1 {
            // on a pixel row, at least one pixel (as matplotlib snaps it)
            let (w, y) = (c.pt(PANEL_HLINE_PT).max(1.0), snap(y));
            c.fill_rect(ax.x0, y - w / 2.0, ax.x1, y + w / 2.0, BLACK_RGB);
        }
    }
}

/// The frame of a one-axes figure with a category per tick (bars, boxes): data outside the
/// axes wiped, the title, the y label and ticks, the category names under the x axis.
fn categorical_frame(c: &mut Canvas<'_>, ax: &Axes, title: &str, ylabel: &str, ticks: &[String]) {
    wipe_outside(c, ax);
    let yt = y_ticks(c, &ax.ys);
    let decor = Decor {
        title,
        xlabel: "",
        ylabel,
        xtick_pt: CAT_TICK_PT,
        ytick_pt: TICK_PT,
    };
    draw_decor(c, ax, &categorical_ticks(ticks), &yt, &decor);
}
