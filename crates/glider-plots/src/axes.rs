//! Axes as matplotlib draws them: scales (linear or log, either direction), autoscaled limits
//! with 5% margins, tick locations (`MaxNLocator`'s steps 1, 2, 2.5, 5, 10; decades on a log
//! axis), tick labels in plain numbers, and the frame, ticks, titles and labels around the axes.

use crate::canvas::{Canvas, HAlign, TextStyle, VAlign, BLACK_RGB};

/// matplotlib's default sizes, points.
pub(crate) const TITLE_PT: f64 = 12.0;
pub(crate) const LABEL_PT: f64 = 10.0;
pub(crate) const TICK_PT: f64 = 10.0;
const SPINE_PT: f64 = 0.8;
const MAJOR_LEN_PT: f64 = 3.5;
const MAJOR_W_PT: f64 = 0.8;
const MINOR_LEN_PT: f64 = 2.0;
const MINOR_W_PT: f64 = 0.6;
const TICK_PAD_PT: f64 = 3.5;
const LABEL_PAD_PT: f64 = 4.0;
const TITLE_PAD_PT: f64 = 6.0;
/// Autoscale margin, a fraction of the data range (axes.xmargin, axes.ymargin).
pub(crate) const MARGIN: f64 = 0.05;

/// Data to screen along one axis: `lo` maps to `p_lo` and `hi` to `p_hi` (pixels; an
/// inverted axis has them swapped).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Scale {
    pub lo: f64,
    pub hi: f64,
    pub log: bool,
    pub p_lo: f64,
    pub p_hi: f64,
}

impl Scale {
    /// The screen coordinate of `v` (NaN where it has none: non-finite, or <= 0 on a log
    /// axis).
    pub fn map(&self, v: f64) -> f64 {
        if !v.is_finite() || (self.log && v <= 0.0) {
            return f64::NAN;
        }
        let t = if self.log {
            (v.log10() - self.lo.log10()) / (self.hi.log10() - self.lo.log10())
        } else {
            (v - self.lo) / (self.hi - self.lo)
        };
        self.p_lo + t * (self.p_hi - self.p_lo)
    }

    /// The axis length, pixels.
    pub fn length(&self) -> f64 {
        (self.p_hi - self.p_lo).abs()
    }
}

/// The finite values' (positive ones' on a log axis) range, if any.
pub(crate) fn data_range(values: impl IntoIterator<Item = f64>, log: bool) -> Option<(f64, f64)> {
    let mut r: Option<(f64, f64)> = None;
    for v in values {
        if !v.is_finite() || (log && v <= 0.0) {
            continue;
        }
        r = Some(match r {
            None => (v, v),
            Some((a, b)) => (a.min(v), b.max(v)),
        });
    }
    r
}

/// View limits for a data range: widened when empty or a single value (matplotlib's
/// `nonsingular`), then `margin` of the range added each side (in decades on a log axis)
/// except at a sticky edge (bars' 0).
pub(crate) fn limits(
    range: Option<(f64, f64)>,
    log: bool,
    margin: f64,
    sticky: Option<f64>,
) -> (f64, f64) {
    let Some((lo, hi)) = range else {
        return if log { (1.0, 10.0) } else { (0.0, 1.0) };
    };
    if log {
        let (mut a, mut b) = (lo.log10(), hi.log10());
        if b - a < 1e-12 {
            a = a.floor();
            b = if b.ceil() > a { b.ceil() } else { a + 1.0 };
            if (lo.log10() - a).abs() < 1e-12 {
                a -= 1.0;
            }
        }
        let d = (b - a) * margin;
        return (10f64.powf(a - d), 10f64.powf(b + d));
    }
    let (mut a, mut b) = (lo, hi);
    if b - a <= 1e-12 * a.abs().max(b.abs()).max(1e-300) {
        if a == 0.0 {
            a = -0.05;
            b = 0.05;
        } else {
            a -= 0.05 * a.abs();
            b += 0.05 * b.abs();
        }
    }
    let d = (b - a) * margin;
    let mut out = (a - d, b + d);
    if let Some(s) = sticky {
        // margins do not cross a sticky edge that the data reach
        if a >= s && out.0 < s {
            out.0 = s;
        }
        if b <= s && out.1 > s {
            out.1 = s;
        }
    }
    out
}

/// Where an axis has ticks: labelled majors and unlabelled minors (data values).
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Ticks {
    pub major: Vec<(f64, String)>,
    pub minor: Vec<f64>,
}

/// How many ticks fit: the axis length over 3 (x) or 2 (y) label font sizes, at most 9
/// (`MaxNLocator(nbins="auto")`).
pub(crate) fn nbins(length_px: f64, dpi: f64, label_pt: f64, vertical: bool) -> usize {
    let length_pt = length_px / dpi * 72.0;
    let per = label_pt * if vertical { 2.0 } else { 3.0 };
    ((length_pt / per).floor() as usize).clamp(1, 9)
}

/// Ticks of an axis from `lo` to `hi` (either order).
pub(crate) fn ticks_for(s: &Scale, nbins: usize) -> Ticks {
    let (lo, hi) = (s.lo.min(s.hi), s.lo.max(s.hi));
    if s.log {
        log_ticks(lo, hi, nbins)
    } else {
        let t = linear_ticks(lo, hi, nbins);
        let labels = format_linear(&t);
        Ticks {
            major: t.into_iter().zip(labels).collect(),
            minor: Vec::new(),
        }
    }
}

fn within(v: f64, lo: f64, hi: f64) -> bool {
    let tol = 1e-10 * (hi - lo).abs().max(f64::MIN_POSITIVE);
    v >= lo - tol && v <= hi + tol
}

/// matplotlib's `MaxNLocator(nbins, steps=[1, 2, 2.5, 5, 10])`: the ticks inside [lo, hi].
pub(crate) fn linear_ticks(lo: f64, hi: f64, nbins: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return Vec::new();
    }
    let n = nbins.max(1) as f64;
    // scale_range
    let dv = hi - lo;
    let meanv = (hi + lo) / 2.0;
    let offset = if meanv.abs() / dv < 100.0 {
        0.0
    } else {
        10f64.powf(meanv.abs().log10().floor()).copysign(meanv)
    };
    let scale = 10f64.powf((dv / n).log10().floor());
    let (vmin, vmax) = (lo - offset, hi - offset);
    let raw_step = (vmax - vmin) / n;
    const STEPS: [f64; 10] = [0.1, 0.2, 0.25, 0.5, 1.0, 2.0, 2.5, 5.0, 10.0, 20.0];
    let steps: Vec<f64> = STEPS.iter().map(|s| s * scale).collect();
    let istep = steps
        .iter()
        .position(|&s| s >= raw_step)
        .unwrap_or(steps.len() - 1);
    let edge_tol = if offset != 0.0 {
        |step: f64, off: f64| (10f64.powf((off / step).log10() - 12.0)).clamp(1e-10, 0.4999)
    } else {
        |_step: f64, _off: f64| 1e-10
    };
    let mut ticks = Vec::new();
    for &step in steps[..=istep].iter().rev() {
        let tol = edge_tol(step, offset.abs());
        let best_vmin = (vmin / step).floor() * step;
        let le = |x: f64| {
            let d = (x / step).floor();
            let m = x - d * step;
            if (m / step - 1.0).abs() < tol {
                d + 1.0
            } else {
                d
            }
        };
        let ge = |x: f64| {
            let d = (x / step).floor();
            let m = x - d * step;
            if (m / step).abs() < tol {
                d
            } else {
                d + 1.0
            }
        };
        let low = le(vmin - best_vmin) as i64;
        let high = ge(vmax - best_vmin) as i64;
        ticks = (low..=high)
            .map(|i| i as f64 * step + best_vmin)
            .collect::<Vec<_>>();
        let count = ticks.iter().filter(|&&t| t >= vmin && t <= vmax).count();
        if count >= 2 {
            break;
        }
    }
    ticks
        .into_iter()
        .map(|t| t + offset)
        .filter(|&t| within(t, lo, hi))
        .collect()
}

/// Tick labels with as many decimals as the ticks need and all the same
/// (matplotlib's `ScalarFormatter`, without its offset and scientific notation), with a
/// typographic minus.
pub(crate) fn format_linear(ticks: &[f64]) -> Vec<String> {
    if ticks.is_empty() {
        return Vec::new();
    }
    let lo = ticks.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = ticks.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut range = hi - lo;
    if range == 0.0 {
        range = lo.abs();
    }
    if range == 0.0 {
        range = 1.0;
    }
    let oom = range.log10().floor() as i32;
    let thresh = 1e-3 * 10f64.powi(oom);
    let mut sigfigs = (3 - oom).max(0);
    while sigfigs >= 0 {
        let p = 10f64.powi(sigfigs);
        let worst = ticks
            .iter()
            .map(|t| (t - (t * p).round() / p).abs())
            .fold(0.0, f64::max);
        if worst < thresh {
            sigfigs -= 1;
        } else {
            break;
        }
    }
    let decimals = (sigfigs + 1).max(0) as usize;
    ticks.iter().map(|t| plain(*t, decimals)).collect()
}

/// `v` with `decimals` decimals, "−" for a minus, never "−0".
fn plain(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    let negative_zero = s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.');
    if negative_zero {
        s[1..].to_string()
    } else if let Some(rest) = s.strip_prefix('-') {
        format!("\u{2212}{rest}")
    } else {
        s
    }
}

/// `m * 10^k` written out (no exponent): 1, 20, 0.5, 0.003.
pub(crate) fn log_label(m: u32, k: i32) -> String {
    if k >= 0 {
        format!("{m}{}", "0".repeat(k as usize))
    } else {
        format!("0.{}{m}", "0".repeat((-k - 1) as usize))
    }
}

/// Log-axis ticks: the decades labelled (every n-th one if too many) and 2..9 of each decade
/// as minors; a range spanning fewer than two decades gets 1-2-5 (or 1..9) labelled instead.
pub(crate) fn log_ticks(lo: f64, hi: f64, max_major: usize) -> Ticks {
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return Ticks::default();
    }
    let k0 = lo.log10().floor() as i32 - 1;
    let k1 = hi.log10().ceil() as i32 + 1;
    // a tick is m * 10^k
    type Mk = (u32, i32);
    let at = |m: u32, k: i32| f64::from(m) * 10f64.powi(k);
    let candidates = |ms: &[u32]| -> Vec<Mk> {
        let mut out = Vec::new();
        for k in k0..=k1 {
            for &m in ms {
                if within(at(m, k).log10(), lo.log10(), hi.log10()) {
                    out.push((m, k));
                }
            }
        }
        out
    };
    let decades = candidates(&[1]);
    let all = candidates(&[1, 2, 3, 4, 5, 6, 7, 8, 9]);
    let (major, minor): (Vec<Mk>, Vec<Mk>) = if decades.len() >= 2 {
        let stride = decades.len().div_ceil(max_major.max(1)).max(1);
        let major: Vec<Mk> = decades
            .iter()
            .copied()
            .filter(|&(_, k)| k.rem_euclid(stride as i32) == 0)
            .collect();
        let minor = if stride == 1 {
            all.iter().copied().filter(|&(m, _)| m != 1).collect()
        } else {
            Vec::new()
        };
        (major, minor)
    } else {
        let one_two_five = candidates(&[1, 2, 5]);
        let major = if one_two_five.len() >= 2 {
            one_two_five
        } else {
            all.clone()
        };
        let minor = all.iter().copied().filter(|p| !major.contains(p)).collect();
        (major, minor)
    };
    if major.len() < 2 {
        // less than a ninth of a decade: plain linear ticks, drawn on the log scale
        let t = linear_ticks(lo, hi, max_major);
        let labels = format_linear(&t);
        return Ticks {
            major: t.into_iter().zip(labels).collect(),
            minor: Vec::new(),
        };
    }
    Ticks {
        major: major
            .into_iter()
            .map(|(m, k)| (at(m, k), log_label(m, k)))
            .collect(),
        minor: minor.into_iter().map(|(m, k)| at(m, k)).collect(),
    }
}

/// A rectangle of axes: its spines' centre lines (pixels) and its scales.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Axes {
    pub x0: f64,
    pub y0: f64,
    pub x1: f64,
    pub y1: f64,
    pub xs: Scale,
    pub ys: Scale,
}

/// A spine coordinate on a pixel centre (a 1 px line then covers one pixel exactly).
pub(crate) fn snap(v: f64) -> f64 {
    v.floor() + 0.5
}

impl Axes {
    /// Axes spanning (left, top) to (right, bottom) in pixels (snapped), with data limits.
    pub fn new(
        (left, top, right, bottom): (f64, f64, f64, f64),
        (xlo, xhi, xlog): (f64, f64, bool),
        (ylo, yhi, ylog, invert_y): (f64, f64, bool, bool),
    ) -> Self {
        let (x0, x1, y0, y1) = (snap(left), snap(right), snap(top), snap(bottom));
        let (p_lo, p_hi) = if invert_y { (y0, y1) } else { (y1, y0) };
        Self {
            x0,
            y0,
            x1,
            y1,
            xs: Scale {
                lo: xlo,
                hi: xhi,
                log: xlog,
                p_lo: x0,
                p_hi: x1,
            },
            ys: Scale {
                lo: ylo,
                hi: yhi,
                log: ylog,
                p_lo,
                p_hi,
            },
        }
    }

    /// The clip rectangle of the data drawn in these axes (x0, y0, x1, y1).
    pub fn clip(&self) -> (f64, f64, f64, f64) {
        (self.x0, self.y0, self.x1, self.y1)
    }

    pub fn contains(&self, x: f64, y: f64, tol: f64) -> bool {
        x >= self.x0 - tol && x <= self.x1 + tol && y >= self.y0 - tol && y <= self.y1 + tol
    }
}

/// The text around a set of axes.
pub(crate) struct Decor<'a> {
    pub title: &'a str,
    pub xlabel: &'a str,
    pub ylabel: &'a str,
    pub xtick_pt: f64,
    pub ytick_pt: f64,
}

/// The frame, ticks, tick labels, title and axis labels of `ax`.
pub(crate) fn draw_decor(c: &mut Canvas<'_>, ax: &Axes, xt: &Ticks, yt: &Ticks, d: &Decor<'_>) {
    let lw = c.pt(SPINE_PT);
    let h = lw / 2.0;
    for (xa, ya, xb, yb) in [
        (ax.x0 - h, ax.y0 - h, ax.x1 + h, ax.y0 + h),
        (ax.x0 - h, ax.y1 - h, ax.x1 + h, ax.y1 + h),
        (ax.x0 - h, ax.y0 - h, ax.x0 + h, ax.y1 + h),
        (ax.x1 - h, ax.y0 - h, ax.x1 + h, ax.y1 + h),
    ] {
        c.fill_rect(xa, ya, xb, yb, BLACK_RGB);
    }
    let tick_at = |v: f64, s: &Scale| {
        let p = s.map(v);
        if p.is_finite() {
            Some(snap(p))
        } else {
            None
        }
    };
    let (maj_len, maj_w) = (c.pt(MAJOR_LEN_PT), c.pt(MAJOR_W_PT));
    let (min_len, min_w) = (c.pt(MINOR_LEN_PT), c.pt(MINOR_W_PT));
    let in_x = |p: f64| p >= ax.x0 - 0.5 && p <= ax.x1 + 0.5;
    let in_y = |p: f64| p >= ax.y0 - 0.5 && p <= ax.y1 + 0.5;
    // x ticks (below) and their labels
    let label_top = ax.y1 + c.pt(MAJOR_LEN_PT + TICK_PAD_PT);
    let mut xlabel_h: f64 = 0.0;
    for &v in &xt.minor {
        if let Some(p) = tick_at(v, &ax.xs).filter(|&p| in_x(p)) {
            c.fill_rect(
                p - min_w / 2.0,
                ax.y1,
                p + min_w / 2.0,
                ax.y1 + min_len,
                BLACK_RGB,
            );
        }
    }
    for (v, label) in &xt.major {
        if let Some(p) = tick_at(*v, &ax.xs).filter(|&p| in_x(p)) {
            c.fill_rect(
                p - maj_w / 2.0,
                ax.y1,
                p + maj_w / 2.0,
                ax.y1 + maj_len,
                BLACK_RGB,
            );
            let style = TextStyle::new(d.xtick_pt);
            c.text(
                label,
                p,
                label_top,
                style,
                HAlign::Center,
                VAlign::Top,
                false,
            );
            xlabel_h = xlabel_h.max(c.text_size(label, d.xtick_pt).1);
        }
    }
    // y ticks (left) and their labels
    let label_right = ax.x0 - c.pt(MAJOR_LEN_PT + TICK_PAD_PT);
    let mut ylabel_w: f64 = 0.0;
    for &v in &yt.minor {
        if let Some(p) = tick_at(v, &ax.ys).filter(|&p| in_y(p)) {
            c.fill_rect(
                ax.x0 - min_len,
                p - min_w / 2.0,
                ax.x0,
                p + min_w / 2.0,
                BLACK_RGB,
            );
        }
    }
    for (v, label) in &yt.major {
        if let Some(p) = tick_at(*v, &ax.ys).filter(|&p| in_y(p)) {
            c.fill_rect(
                ax.x0 - maj_len,
                p - maj_w / 2.0,
                ax.x0,
                p + maj_w / 2.0,
                BLACK_RGB,
            );
            let style = TextStyle::new(d.ytick_pt);
            c.text(
                label,
                label_right,
                p,
                style,
                HAlign::Right,
                VAlign::CenterBaseline,
                false,
            );
            ylabel_w = ylabel_w.max(c.text_size(label, d.ytick_pt).0);
        }
    }
    let cx = (ax.x0 + ax.x1) / 2.0;
    let cy = (ax.y0 + ax.y1) / 2.0;
    c.text(
        d.title,
        cx,
        ax.y0 - c.pt(TITLE_PAD_PT),
        TextStyle::new(TITLE_PT),
        HAlign::Center,
        VAlign::Baseline,
        false,
    );
    let xl_top = if xlabel_h > 0.0 {
        label_top + xlabel_h + c.pt(LABEL_PAD_PT)
    } else {
        ax.y1 + c.pt(MAJOR_LEN_PT + LABEL_PAD_PT)
    };
    c.text(
        d.xlabel,
        cx,
        xl_top,
        TextStyle::new(LABEL_PT),
        HAlign::Center,
        VAlign::Top,
        false,
    );
    let yl_right = if ylabel_w > 0.0 {
        label_right - ylabel_w - c.pt(LABEL_PAD_PT)
    } else {
        ax.x0 - c.pt(MAJOR_LEN_PT + LABEL_PAD_PT)
    };
    c.text(
        d.ylabel,
        yl_right,
        cy,
        TextStyle::new(LABEL_PT),
        HAlign::Center,
        VAlign::Bottom,
        true,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(t: &Ticks) -> Vec<&str> {
        t.major.iter().map(|(_, s)| s.as_str()).collect()
    }

    #[test]
    fn linear_ticks_as_matplotlib() {
        // t from 0 to 600 s with 5% margins, a 454 px axis at 90 dpi: 0, 100, ..., 600
        let t = linear_ticks(-30.0, 630.0, nbins(454.0, 90.0, 10.0, false));
        assert_eq!(t, vec![0.0, 100.0, 200.0, 300.0, 400.0, 500.0, 600.0]);
        // the error panels' ±2 m on a 206 px axis: every 0.5 m
        let t = linear_ticks(-2.0, 2.0, nbins(206.0, 90.0, 10.0, true));
        assert_eq!(
            format_linear(&t),
            ["−2.0", "−1.5", "−1.0", "−0.5", "0.0", "0.5", "1.0", "1.5", "2.0"]
        );
        // depth 0..100 m with margins: 0, 20, ..., 100
        let t = linear_ticks(-5.0, 105.0, nbins(206.0, 90.0, 10.0, true));
        assert_eq!(format_linear(&t), ["0", "20", "40", "60", "80", "100"]);
        assert_eq!(format_linear(&[0.0, 0.25, 0.5]), ["0.00", "0.25", "0.50"]);
    }

    #[test]
    fn log_ticks_in_plain_numbers() {
        // the score figure's range: decades 1 and 10 labelled, 2..9 and 0.7..0.9 minor
        let t = log_ticks(0.697, 25.3, 9);
        assert_eq!(labels(&t), ["1", "10"]);
        assert!(t.minor.iter().any(|&m| (m - 0.7).abs() < 1e-12));
        assert!(t.minor.iter().any(|&m| (m - 20.0).abs() < 1e-12));
        assert_eq!(t.minor.len(), 3 + 8 + 1);
        // several decades
        assert_eq!(
            labels(&log_ticks(0.002, 150.0, 9)),
            ["0.01", "0.1", "1", "10", "100"]
        );
        // less than two decades in view: 1-2-5
        assert_eq!(labels(&log_ticks(0.3, 6.0, 9)), ["0.5", "1", "2", "5"]);
        assert_eq!(labels(&log_ticks(2.5, 4.5, 9)), ["3", "4"]);
        // too many decades: every other one
        assert_eq!(
            labels(&log_ticks(1e-3, 1e12, 9)),
            [
                "0.01",
                "1",
                "100",
                "10000",
                "1000000",
                "100000000",
                "10000000000",
                "1000000000000"
            ]
        );
        assert_eq!(log_label(5, -1), "0.5");
        assert_eq!(log_label(3, -3), "0.003");
        assert_eq!(log_label(2, 2), "200");
    }

    #[test]
    fn limits_with_margins() {
        assert_eq!(
            limits(Some((0.0, 600.0)), false, MARGIN, None),
            (-30.0, 630.0)
        );
        // bars: sticky at 0
        assert_eq!(
            limits(Some((0.0, 100.0)), false, MARGIN, Some(0.0)),
            (0.0, 105.0)
        );
        let (a, b) = limits(Some((1.0, 100.0)), true, MARGIN, None);
        assert!((a.log10() + 0.1).abs() < 1e-12 && (b.log10() - 2.1).abs() < 1e-12);
        assert_eq!(limits(None, false, MARGIN, None), (0.0, 1.0));
        let (a, b) = limits(Some((5.0, 5.0)), false, MARGIN, None);
        assert!(a < 5.0 && b > 5.0);
    }
}
