//! A figure's pixels: plotters' `BitMapBackend` over an RGB buffer `SS` times the figure's
//! resolution each way (plotters draws lines and polygons without anti-aliasing; averaging
//! `SS` x `SS` samples per pixel smooths them, and places everything to a third of a pixel),
//! primitives in figure pixels (floats, y down), text laid out here and drawn by plotters with
//! the embedded DejaVu Sans, and the PNG encoding.

use std::sync::OnceLock;

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use plotters::prelude::*;
use plotters::style::{FontDesc, FontFamily, FontStyle, FontTransform};

use crate::spec::Rgb;
use crate::PlotError;

/// Samples per pixel each way.
pub(crate) const SS: u32 = 3;
const SSF: f64 = SS as f64;

/// The embedded font: DejaVu Sans, matplotlib's default (fonts/LICENSE-DejaVu.txt).
static FONT_BYTES: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");
/// The name it is registered under with plotters.
const FONT_NAME: &str = "DejaVu Sans";

pub(crate) const BLACK_RGB: Rgb = [0, 0, 0];
pub(crate) const WHITE_RGB: Rgb = [255, 255, 255];

/// The font's metrics that text layout needs, in ems.
struct FontInfo {
    font: FontRef<'static>,
    /// ab_glyph's pixel scale per em (its scale is the ascent-to-descent height).
    scale_per_em: f64,
    /// matplotlib's line metrics: the height of "l" above the baseline, the depth of "p"
    /// below it (a line is at least that tall, whatever its text).
    ascent: f64,
    descent: f64,
}

static FONT: OnceLock<Result<FontInfo, String>> = OnceLock::new();

fn font_info() -> Result<&'static FontInfo, PlotError> {
    FONT.get_or_init(|| {
        plotters::style::register_font(FONT_NAME, FontStyle::Normal, FONT_BYTES)
            .map_err(|_| "the embedded font could not be registered with plotters".to_string())?;
        let font = FontRef::try_from_slice(FONT_BYTES)
            .map_err(|e| format!("the embedded font could not be read: {e}"))?;
        let upem = f64::from(font.units_per_em().unwrap_or(2048.0));
        // (ab_glyph's outline bounds hold the top in `min.y` and the bottom in `max.y`, y up)
        let top = |c: char| {
            font.outline(font.glyph_id(c))
                .map(|o| f64::from(o.bounds.min.y))
        };
        let bottom = |c: char| {
            font.outline(font.glyph_id(c))
                .map(|o| f64::from(o.bounds.max.y))
        };
        let ascent = top('l').map_or(0.76, |t| t / upem);
        let descent = bottom('p').map_or(0.208, |b| -b / upem);
        Ok(FontInfo {
            scale_per_em: f64::from(font.height_unscaled()) / upem,
            font,
            ascent,
            descent,
        })
    })
    .as_ref()
    .map_err(|e| PlotError::new(e.clone()))
}

/// Make sure the font is registered (before drawing in parallel).
pub(crate) fn init_font() -> Result<(), PlotError> {
    font_info().map(|_| ())
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum HAlign {
    Left,
    Center,
    Right,
}

/// Vertical alignment of a text block, as matplotlib's: `Top`/`Bottom` the block's
/// extent, `Baseline` the last line's baseline, `CenterBaseline` halfway between the first
/// line's baseline and its top (tick labels).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum VAlign {
    Top,
    CenterBaseline,
    Baseline,
    Bottom,
}

/// A text's font size (points) and colour.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TextStyle {
    pub pt: f64,
    pub color: Rgb,
}

impl TextStyle {
    pub fn new(pt: f64) -> Self {
        Self {
            pt,
            color: BLACK_RGB,
        }
    }
}

/// How a polyline ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Cap {
    Butt,
    /// Extended by half the width (matplotlib's solid lines).
    Projecting,
}

pub(crate) struct Canvas<'a> {
    be: BitMapBackend<'a>,
    /// Figure size, pixels.
    pub w: f64,
    pub h: f64,
    pub dpi: f64,
    font: &'static FontInfo,
    /// The first drawing error (drawing goes on; `finish` reports it).
    err: Option<String>,
}

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// A figure-pixel coordinate as a sample index (sample `i` spans `[i, i + 1) / SS`).
fn si(v: f64) -> i32 {
    (v * SSF - 0.5).round() as i32
}

/// A figure-pixel coordinate as a sample edge (`v * SS`, rounded).
fn se(v: f64) -> i32 {
    (v * SSF).round() as i32
}

impl<'a> Canvas<'a> {
    /// A canvas of `w` x `h` pixels over `buf` (`sample_buffer_len(w, h)` bytes, its
    /// background already in it).
    pub fn new(buf: &'a mut [u8], w: u32, h: u32, dpi: f64) -> Result<Self, PlotError> {
        let font = font_info()?;
        let be = BitMapBackend::with_buffer(buf, (w * SS, h * SS));
        Ok(Self {
            be,
            w: f64::from(w),
            h: f64::from(h),
            dpi,
            font,
            err: None,
        })
    }

    pub fn sample_buffer_len(w: u32, h: u32) -> usize {
        (w * SS) as usize * (h * SS) as usize * 3
    }

    /// Points to pixels.
    pub fn pt(&self, points: f64) -> f64 {
        points * self.dpi / 72.0
    }

    fn note<E: std::fmt::Debug>(&mut self, r: Result<(), E>) {
        if let Err(e) = r {
            if self.err.is_none() {
                self.err = Some(format!("{e:?}"));
            }
        }
    }

    /// Fill the rectangle `[x0, x1) x [y0, y1)` (pixels; any corner order).
    pub fn fill_rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, color: Rgb) {
        let (ax, bx) = (se(x0.min(x1)), se(x0.max(x1)));
        let (ay, by) = (se(y0.min(y1)), se(y0.max(y1)));
        if ax >= bx || ay >= by {
            return;
        }
        let r = self.be.draw_rect((ax, ay), (bx, by), &rgb(color), true);
        self.note(r);
    }

    /// Blend `color` with `alpha` over the rectangle.
    pub fn blend_rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, color: Rgb, alpha: f64) {
        let (ax, bx) = (se(x0.min(x1)), se(x0.max(x1)));
        let (ay, by) = (se(y0.min(y1)), se(y0.max(y1)));
        if ax >= bx || ay >= by {
            return;
        }
        let style = rgb(color).mix(alpha);
        let r = self.be.draw_rect((ax, ay), (bx, by), &style, true);
        self.note(r);
    }

    /// Fill a polygon (pixels).
    pub fn fill_polygon(&mut self, pts: &[(f64, f64)], color: Rgb) {
        if pts.len() < 3 {
            return;
        }
        let v: Vec<(i32, i32)> = pts.iter().map(|&(x, y)| (si(x), si(y))).collect();
        let r = self.be.fill_polygon(v, &rgb(color));
        self.note(r);
    }

    /// A filled disc, or a ring of `stroke` pixels (pixels).
    pub fn circle(&mut self, cx: f64, cy: f64, r: f64, color: Rgb, fill: bool, stroke: f64) {
        let style = ShapeStyle {
            color: rgb(color).to_rgba(),
            filled: fill,
            stroke_width: ((stroke * SSF).round() as u32).max(1),
        };
        let radius = (r * SSF).round().max(1.0) as u32;
        let res = self.be.draw_circle((si(cx), si(cy)), radius, &style, fill);
        self.note(res);
    }

    /// A polyline (pixels) of `width` pixels, dashed by `pattern` (on, off, ... lengths in
    /// pixels; empty: solid), clipped to `clip` (x0, y0, x1, y1) if given.
    pub fn polyline(
        &mut self,
        pts: &[(f64, f64)],
        width: f64,
        color: Rgb,
        pattern: &[f64],
        cap: Cap,
        clip: Option<(f64, f64, f64, f64)>,
    ) {
        if pts.len() < 2 || width <= 0.0 {
            return;
        }
        // to samples, dropping repeats
        let mut s: Vec<(f64, f64)> = Vec::with_capacity(pts.len());
        for &(x, y) in pts {
            let p = (x * SSF, y * SSF);
            if s.last()
                .map_or(true, |q| (q.0 - p.0).abs() + (q.1 - p.1).abs() > 0.05)
            {
                s.push(p);
            }
        }
        let s = simplify(&s, 0.2);
        let w = width * SSF;
        let clip = clip.map(|(x0, y0, x1, y1)| {
            let m = w + 2.0;
            (x0 * SSF - m, y0 * SSF - m, x1 * SSF + m, y1 * SSF + m)
        });
        let mut pieces: Vec<Vec<(f64, f64)>> = Vec::new();
        if pattern.is_empty() || pattern.iter().sum::<f64>() <= 0.0 {
            pieces.push(s);
        } else {
            // (at least half a sample each: a hairline's dashes stay countable)
            let pat: Vec<f64> = pattern.iter().map(|v| (v * SSF).max(0.5)).collect();
            dash(&s, &pat, &mut pieces);
        }
        let cap = if pattern.is_empty() { cap } else { Cap::Butt };
        for piece in &pieces {
            match clip {
                Some(c) => {
                    for part in clip_polyline(piece, c) {
                        self.stroke_samples(&part, w, color, cap);
                    }
                }
                None => self.stroke_samples(piece, w, color, cap),
            }
        }
    }

    /// Stroke a polyline given in samples.
    fn stroke_samples(&mut self, s: &[(f64, f64)], w: f64, color: Rgb, cap: Cap) {
        if s.len() < 2 {
            return;
        }
        let c = rgb(color);
        if w < 1.5 {
            let style = ShapeStyle {
                color: c.to_rgba(),
                filled: true,
                stroke_width: 1,
            };
            let pts: Vec<(i32, i32)> = s
                .iter()
                .map(|&(x, y)| ((x - 0.5).round() as i32, (y - 0.5).round() as i32))
                .collect();
            let r = self.be.draw_path(pts, &style);
            self.note(r);
            return;
        }
        let half = w / 2.0;
        let n = s.len();
        let radius = half.round().max(1.0) as u32;
        let disc = ShapeStyle {
            color: c.to_rgba(),
            filled: true,
            stroke_width: 1,
        };
        let straight = |p: (f64, f64), q: (f64, f64)| p.0 == q.0 || p.1 == q.1;
        for i in 0..n - 1 {
            let (mut a, mut b) = (s[i], s[i + 1]);
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let len = (dx * dx + dy * dy).sqrt();
            if len < 1e-9 {
                continue;
            }
            let (ux, uy) = (dx / len, dy / len);
            if straight(a, b) {
                // horizontal or vertical: a rectangle of exactly the width (edges at sample
                // boundaries), extended by half the width over a joint, or by the cap
                let ext = |end: bool| {
                    if !end || cap == Cap::Projecting {
                        half
                    } else {
                        0.0
                    }
                };
                let (e0, e1) = (ext(i == 0), ext(i == n - 2));
                let (a, b) = (
                    (a.0 - ux * e0, a.1 - uy * e0),
                    (b.0 + ux * e1, b.1 + uy * e1),
                );
                let (x0, x1) = (
                    a.0.min(b.0) - half * uy.abs(),
                    a.0.max(b.0) + half * uy.abs(),
                );
                let (y0, y1) = (
                    a.1.min(b.1) - half * ux.abs(),
                    a.1.max(b.1) + half * ux.abs(),
                );
                let (x0, x1) = (x0.round() as i32, x1.round() as i32);
                let (y0, y1) = (y0.round() as i32, y1.round() as i32);
                if x0 < x1 && y0 < y1 {
                    let r = self.be.draw_rect((x0, y0), (x1, y1), &c, true);
                    self.note(r);
                }
                continue;
            }
            if cap == Cap::Projecting {
                if i == 0 {
                    a = (a.0 - ux * half, a.1 - uy * half);
                }
                if i == n - 2 {
                    b = (b.0 + ux * half, b.1 + uy * half);
                }
            }
            let (nx, ny) = (-uy * half, ux * half);
            let q = |x: f64, y: f64| ((x - 0.5).round() as i32, (y - 0.5).round() as i32);
            let quad = vec![
                q(a.0 + nx, a.1 + ny),
                q(b.0 + nx, b.1 + ny),
                q(b.0 - nx, b.1 - ny),
                q(a.0 - nx, a.1 - ny),
            ];
            let r = self.be.fill_polygon(quad, &c);
            self.note(r);
            // a round join where the direction turns enough to open a gap
            if i + 2 < n {
                let (ex, ey) = (s[i + 2].0 - s[i + 1].0, s[i + 2].1 - s[i + 1].1);
                let elen = (ex * ex + ey * ey).sqrt();
                if elen > 1e-9 {
                    let cross = (ux * ey - uy * ex) / elen;
                    let dot = (ux * ex + uy * ey) / elen;
                    let angle = cross.atan2(dot).abs();
                    if angle * half > 0.35 {
                        let centre = q(s[i + 1].0, s[i + 1].1);
                        let r = self.be.draw_circle(centre, radius, &disc, true);
                        self.note(r);
                    }
                }
            }
        }
    }

    /// The width of a line of text (pixels) at `pt` points.
    pub fn text_width(&self, text: &str, pt: f64) -> f64 {
        let em = self.pt(pt) * SSF;
        let scale = PxScale::from((em * self.font.scale_per_em) as f32);
        let sf = self.font.font.as_scaled(scale);
        let mut pen = 0.0f64;
        let mut prev = None;
        for c in text.chars() {
            let id = sf.glyph_id(c);
            if let Some(p) = prev {
                pen += f64::from(sf.kern(p, id));
            }
            pen += f64::from(sf.h_advance(id));
            prev = Some(id);
        }
        pen / SSF
    }

    /// Line metrics at `pt` points (pixels): ascent, descent, and the distance between the
    /// baselines of consecutive lines (matplotlib's layout with line spacing 1.2).
    pub fn line_metrics(&self, pt: f64) -> (f64, f64, f64) {
        let em = self.pt(pt);
        let (a, d) = (self.font.ascent * em, self.font.descent * em);
        (a, d, d + 1.2 * a)
    }

    /// A text block's size (pixels): the widest line and the height of the block.
    pub fn text_size(&self, text: &str, pt: f64) -> (f64, f64) {
        let (a, d, pitch) = self.line_metrics(pt);
        let lines: Vec<&str> = text.split('\n').collect();
        let w = lines
            .iter()
            .map(|l| self.text_width(l, pt))
            .fold(0.0, f64::max);
        (w, a + d + pitch * (lines.len() as f64 - 1.0))
    }

    /// Draw `text` (may hold "\n": lines aligned by `ha`) anchored at (x, y) pixels; `rotated`:
    /// turned 90 degrees counter-clockwise (reading upwards), the alignment in the text's
    /// own frame (matplotlib's `rotation_mode="anchor"`).
    #[allow(clippy::too_many_arguments)]
    pub fn text(
        &mut self,
        text: &str,
        x: f64,
        y: f64,
        style: TextStyle,
        ha: HAlign,
        va: VAlign,
        rotated: bool,
    ) {
        if text.is_empty() {
            return;
        }
        let (a, d, pitch) = self.line_metrics(style.pt);
        let lines: Vec<&str> = text.split('\n').collect();
        let n = lines.len() as f64;
        let block_h = a + d + pitch * (n - 1.0);
        // the first line's baseline, relative to the anchor, in the text's frame (v down)
        let first_baseline = match va {
            VAlign::Top => a,
            VAlign::Bottom => a - block_h,
            VAlign::CenterBaseline => a / 2.0,
            VAlign::Baseline => -pitch * (n - 1.0),
        };
        let widths: Vec<f64> = lines.iter().map(|l| self.text_width(l, style.pt)).collect();
        for (k, line) in lines.iter().enumerate() {
            let u = match ha {
                HAlign::Left => 0.0,
                HAlign::Center => -widths[k] / 2.0,
                HAlign::Right => -widths[k],
            };
            let v = first_baseline + pitch * k as f64;
            if rotated {
                // text frame u (along the text) is screen up, v (down the text) screen right
                self.draw_line_of_text(line, x + v, y - u, style, true);
            } else {
                self.draw_line_of_text(line, x + u, y + v, style, false);
            }
        }
    }

    /// One line of text: its start (x, y) on the baseline, pixels. Each glyph is drawn by
    /// plotters (`draw_text`, with `FontTransform::Rotate270` when rotated) at the position
    /// laid out here with the font's advances and kerning.
    fn draw_line_of_text(&mut self, line: &str, x: f64, y: f64, style: TextStyle, rotated: bool) {
        let em = self.pt(style.pt) * SSF;
        let size = em * self.font.scale_per_em;
        let scale = PxScale::from(size as f32);
        let font = &self.font.font;
        let sf = font.as_scaled(scale);
        let mut desc = FontDesc::new(FontFamily::Name(FONT_NAME), size, FontStyle::Normal);
        if rotated {
            desc = desc.transform(FontTransform::Rotate270);
        }
        let ts = desc.color(&rgb(style.color));
        // plotters puts a glyph's top row at `trunc(size / 2 + top)` below the position it is
        // given, and its left column at that position (its bearing dropped): undone here
        let half = (size as f32) / 2.0;
        let (bx, by) = (se(x), se(y));
        let mut pen = 0.0f64;
        let mut prev = None;
        let mut buf = [0u8; 4];
        for c in line.chars() {
            let id = sf.glyph_id(c);
            if let Some(p) = prev {
                pen += f64::from(sf.kern(p, id));
            }
            prev = Some(id);
            let glyph = id.with_scale(scale);
            if let Some(og) = font.outline_glyph(glyph) {
                let b = og.px_bounds();
                let top = b.min.y as i32;
                let left = b.min.x as i32;
                let shift = (half + b.min.y) as i32;
                let p = pen.round() as i32;
                let pos = if rotated {
                    (bx + top - shift, by - p - left)
                } else {
                    (bx + p + left, by + top - shift)
                };
                let r = self.be.draw_text(c.encode_utf8(&mut buf), &ts, pos);
                self.note(r);
            }
            pen += f64::from(sf.h_advance(id));
        }
    }

    /// The first drawing error, if any.
    pub fn take_error(&mut self) -> Option<String> {
        self.err.take()
    }
}

/// The PNG of a drawn sample buffer (samples averaged per pixel).
pub(crate) fn finish(buf: &[u8], w: u32, h: u32) -> Result<Vec<u8>, PlotError> {
    let rgb = downsample(buf, w, h);
    encode_png(&rgb, w, h)
}

/// Average `SS` x `SS` samples per pixel.
fn downsample(buf: &[u8], w: u32, h: u32) -> Vec<u8> {
    let (w, h, s) = (w as usize, h as usize, SS as usize);
    let row_len = w * s * 3;
    let mut out = vec![0u8; w * h * 3];
    // the rows of samples of one pixel row summed (vectorises), then each pixel's columns
    let mut acc = vec![0u16; row_len];
    let n = (s * s) as u32;
    for (y, dst) in out.chunks_exact_mut(w * 3).enumerate() {
        let rows = &buf[y * s * row_len..(y + 1) * s * row_len];
        acc.iter_mut()
            .zip(&rows[..row_len])
            .for_each(|(a, &v)| *a = u16::from(v));
        for row in rows.chunks_exact(row_len).skip(1) {
            acc.iter_mut()
                .zip(row)
                .for_each(|(a, &v)| *a += u16::from(v));
        }
        for (d, px) in dst.chunks_exact_mut(3).zip(acc.chunks_exact(3 * s)) {
            for c in 0..3 {
                let sum: u32 = (0..s).map(|k| u32::from(px[k * 3 + c])).sum();
                d[c] = ((sum + n / 2) / n) as u8;
            }
        }
    }
    out
}

fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, PlotError> {
    let mut out = Vec::with_capacity(rgb.len() / 8);
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Fast);
        let mut writer = enc
            .write_header()
            .map_err(|e| PlotError::new(format!("PNG encoding failed: {e}")))?;
        writer
            .write_image_data(rgb)
            .map_err(|e| PlotError::new(format!("PNG encoding failed: {e}")))?;
        writer
            .finish()
            .map_err(|e| PlotError::new(format!("PNG encoding failed: {e}")))?;
    }
    Ok(out)
}

/// Drop points that lie within `tol` (samples) of the line through their neighbours kept
/// (matplotlib simplifies its paths the same way, at a ninth of a pixel).
fn simplify(pts: &[(f64, f64)], tol: f64) -> Vec<(f64, f64)> {
    if pts.len() < 3 {
        return pts.to_vec();
    }
    const MAX_RUN: usize = 64;
    let mut out = Vec::with_capacity(pts.len());
    out.push(pts[0]);
    let mut anchor = 0;
    let mut i = 1;
    while i < pts.len() {
        // can the segment anchor -> i+1 replace the points anchor+1..=i?
        if i + 1 < pts.len() && i - anchor < MAX_RUN {
            let a = pts[anchor];
            let b = pts[i + 1];
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let len = (dx * dx + dy * dy).sqrt();
            let fits = len > 1e-9
                && pts[anchor + 1..=i].iter().all(|p| {
                    let along = ((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len;
                    let off = ((p.0 - a.0) * dy - (p.1 - a.1) * dx).abs() / len;
                    off <= tol && along >= -tol && along <= len + tol
                });
            if fits {
                i += 1;
                continue;
            }
        }
        out.push(pts[i]);
        anchor = i;
        i += 1;
    }
    out
}

/// Cut a polyline into its dashes (`pat`: on, off, ... lengths, samples).
fn dash(pts: &[(f64, f64)], pat: &[f64], out: &mut Vec<Vec<(f64, f64)>>) {
    let mut k = 0usize;
    let mut left = pat[0];
    let mut on = true;
    let mut cur: Vec<(f64, f64)> = vec![pts[0]];
    for seg in pts.windows(2) {
        let (mut a, b) = (seg[0], seg[1]);
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let mut len = (dx * dx + dy * dy).sqrt();
        if len <= 0.0 {
            continue;
        }
        let (ux, uy) = (dx / len, dy / len);
        while len > left {
            let p = (a.0 + ux * left, a.1 + uy * left);
            if on {
                cur.push(p);
                out.push(std::mem::take(&mut cur));
            } else {
                cur = vec![p];
            }
            len -= left;
            a = p;
            on = !on;
            k = (k + 1) % pat.len();
            left = pat[k];
            // a zero-length gap or dash
            while left <= 0.0 {
                on = !on;
                k = (k + 1) % pat.len();
                left = pat[k];
            }
        }
        left -= len;
        if on {
            cur.push(b);
        } else {
            cur = vec![b];
        }
    }
    if on && cur.len() > 1 {
        out.push(cur);
    }
}

/// The parts of a polyline inside the rectangle (x0, y0, x1, y1).
fn clip_polyline(pts: &[(f64, f64)], c: (f64, f64, f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let mut parts = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for seg in pts.windows(2) {
        match clip_segment(seg[0], seg[1], c) {
            Some((p, q, p_moved, q_moved)) => {
                if p_moved || cur.is_empty() {
                    if cur.len() > 1 {
                        parts.push(std::mem::take(&mut cur));
                    }
                    cur = vec![p];
                }
                cur.push(q);
                if q_moved {
                    parts.push(std::mem::take(&mut cur));
                }
            }
            None => {
                if cur.len() > 1 {
                    parts.push(std::mem::take(&mut cur));
                }
                cur.clear();
            }
        }
    }
    if cur.len() > 1 {
        parts.push(cur);
    }
    parts
}

/// Liang-Barsky: the part of a segment inside the rectangle, and whether each end was moved.
#[allow(clippy::type_complexity)]
fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    (x0, y0, x1, y1): (f64, f64, f64, f64),
) -> Option<((f64, f64), (f64, f64), bool, bool)> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let mut t0 = 0.0f64;
    let mut t1 = 1.0f64;
    for (p, q) in [
        (-dx, a.0 - x0),
        (dx, x1 - a.0),
        (-dy, a.1 - y0),
        (dy, y1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    let at = |t: f64| (a.0 + t * dx, a.1 + t * dy);
    Some((at(t0), at(t1), t0 > 0.0, t1 < 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dashes_split_by_length() {
        let mut out = Vec::new();
        dash(&[(0.0, 0.0), (10.0, 0.0)], &[2.0, 1.0], &mut out);
        let starts: Vec<f64> = out.iter().map(|p| p[0].0).collect();
        assert_eq!(starts, vec![0.0, 3.0, 6.0, 9.0]);
        assert!((out[3].last().unwrap().0 - 10.0).abs() < 1e-9);
    }

    #[test]
    fn clipping_keeps_the_inside() {
        let parts = clip_polyline(
            &[
                (-5.0, 5.0),
                (5.0, 5.0),
                (15.0, 5.0),
                (15.0, 20.0),
                (5.0, 8.0),
            ],
            (0.0, 0.0, 10.0, 10.0),
        );
        assert_eq!(parts.len(), 2);
        assert_eq!(parts[0], vec![(0.0, 5.0), (5.0, 5.0), (10.0, 5.0)]);
        assert!((parts[1].last().unwrap().0 - 5.0).abs() < 1e-9);
    }

    #[test]
    fn simplify_drops_collinear_points() {
        let pts: Vec<(f64, f64)> = (0..100).map(|i| (f64::from(i), 2.0)).collect();
        assert_eq!(
            simplify(&pts, 0.2),
            vec![(0.0, 2.0), (64.0, 2.0), (99.0, 2.0)]
        );
    }
}
