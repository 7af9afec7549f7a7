//! The vertical-plane model of the paper's equation (5) and a fixed-step RK4 integrator.

use nalgebra::Vector6;

use crate::model::{Drag, FloatingSurface};
use crate::params::GliderParams;

/// State (x, z, θ, q, u, w): horizontal position (m), depth (m, positive down), pitch (rad),
/// pitch rate (rad/s), surge and heave velocities in the body frame (m/s).
pub type State = Vector6<f64>;

pub const X: usize = 0;
pub const Z: usize = 1;
pub const THETA: usize = 2;
pub const Q: usize = 3;
pub const U: usize = 4;
pub const W: usize = 5;

/// Names of the state components, in order.
pub const STATE_NAMES: [&str; 6] = ["x", "z", "theta", "q", "u", "w"];

/// A right-hand side ẏ = f(t, y) that writes into a caller's buffer (no allocation).
pub trait Dynamics {
    fn rhs(&self, t: f64, y: &State, dy: &mut State);
}

/// Eq. (5)'s right-hand side (ẋ, ż, θ̇, q̇, u̇, ẇ) at pitch rate `q` and body velocities
/// `u`, `w`, given sin θ and cos θ, the net buoyancy `m_b` (U1, the disturbance and the floating
/// surface's share) and the moving-mass offset `r_p1` = U2: the one formula both the single
/// RK4 step and the lanes evaluate.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn eq5<const SIGNED: bool>(
    p: &GliderParams,
    q: f64,
    u: f64,
    w: f64,
    s: f64,
    c: f64,
    m_b: f64,
    r_p1: f64,
) -> [f64; 6] {
    let uw = u * w;
    let uu = u * u;
    // Drag and lift: eq. (5)'s u² and u·w, or odd in u (u|u|, |u|·w) with signed drag;
    // for u ≥ 0 the two are the same numbers. The Munk moment (u·w) and the pitch
    // damping (q·u²) already have the right sign both ways.
    let ua = if SIGNED { u.abs() } else { u };
    let u_ua = u * ua;
    let ua_w = ua * w;
    [
        u * c + w * s,
        w * c - u * s,
        q,
        ((p.m_f3 - p.m_f1 + p.k_m) * uw
            - m_b * p.r_b1 * p.g * c
            - p.m_p * p.g * (r_p1 * c + p.r_p * s)
            + p.k_m0 * u_ua
            + p.k_q * q * uu)
            / p.i_f2,
        (-p.k_d0 * u_ua + p.k_l0 * ua_w - m_b * p.g * s) / p.m_f1,
        (-p.k_l0 * u_ua - (p.k_l + p.k_d0) * ua_w + m_b * p.g * c) / p.m_f3,
    ]
}

/// Below this |δ| an RK4 stage's sin/cos of θ + δ come from θ's by [`sin_cos_shifted`].
const STAGE_TAYLOR_MAX: f64 = 1e-3;

/// sin(θ + δ), cos(θ + δ) from s0 = sin θ, c0 = cos θ by the addition formulas with Taylor
/// series of sin δ and cos δ (truncation below 1e-22 for |δ| ≤ [`STAGE_TAYLOR_MAX`]).
#[inline(always)]
fn sin_cos_shifted(s0: f64, c0: f64, d: f64) -> (f64, f64) {
    let d2 = d * d;
    let sd = d * (1.0 - d2 * (1.0 / 6.0) * (1.0 - d2 * (1.0 / 20.0)));
    let cd = 1.0 - d2 * 0.5 * (1.0 - d2 * (1.0 / 12.0) * (1.0 - d2 * (1.0 / 30.0)));
    (s0 * cd + c0 * sd, c0 * cd - s0 * sd)
}

/// Eq. (5) with its inputs held over one integration step: the applied net buoyancy U1 (kg),
/// the moving-mass offset U2 = r_p1 (m), and the disturbance d(t) added to m_b; with the model
/// options of docs/model.md (`drag`, and the floating surface when it is on).
pub struct Glider<'a, D: Fn(f64) -> f64> {
    pub params: &'a GliderParams,
    pub u1: f64,
    pub u2: f64,
    pub disturbance: D,
    pub drag: Drag,
    pub surface: Option<FloatingSurface>,
}

impl<D: Fn(f64) -> f64> Glider<'_, D> {
    /// Eq. (5) at (t, y) given sin θ and cos θ, for the model options as compile-time
    /// constants (`SIGNED`: signed drag; `FLOAT`: the floating surface, `self.surface` set), so
    /// that the hot loop has no branch on them ([`Self::rk4_step`] picks the variant once).
    #[inline(always)]
    fn rhs_model<const SIGNED: bool, const FLOAT: bool>(
        &self,
        t: f64,
        y: &State,
        s: f64,
        c: f64,
        dy: &mut State,
    ) {
        let p = self.params;
        let (q, u, w) = (y[Q], y[U], y[W]);
        let zdot = w * c - u * s;
        // eq. (5): m_b = U1 + d(t), r_p1 = U2; the floating surface adds the emerged weight
        // and its damping to m_b within a hull diameter of the surface (docs/model.md).
        let mut m_b = self.u1 + (self.disturbance)(t);
        if FLOAT {
            if let Some(f) = &self.surface {
                if y[Z] < f.zone_bottom_m() {
                    m_b += f.added_mass_kg(y[Z], zdot, p.g);
                }
            }
        }
        let d = eq5::<SIGNED>(p, q, u, w, s, c, m_b, self.u2);
        for (i, v) in d.into_iter().enumerate() {
            dy[i] = v;
        }
    }

    /// One RK4 step of eq. (5), the same arithmetic as [`rk4_step`] except that the stages'
    /// sin/cos of θ + δ come from θ's by the addition formulas with Taylor series of sin δ and
    /// cos δ when |δ| ≤ 1e-3 (truncation below 1e-22, i.e. at rounding level): one sin_cos per
    /// step instead of four. Larger δ falls back to sin_cos.
    #[inline(always)]
    pub fn rk4_step(&self, t: f64, y: &mut State, h: f64) {
        let (s0, c0) = y[THETA].sin_cos();
        self.rk4_step_trig(t, y, h, s0, c0);
    }

    /// [`Self::rk4_step`] given `(s0, c0) = y[THETA].sin_cos()` (a caller that already has
    /// them, e.g. from the observation of the same state, saves that call; the result is the
    /// same bit for bit).
    #[inline(always)]
    pub fn rk4_step_trig(&self, t: f64, y: &mut State, h: f64, s0: f64, c0: f64) {
        match (self.drag, self.surface.is_some()) {
            (Drag::Paper, false) => self.rk4_model::<false, false>(t, y, h, s0, c0),
            (Drag::Paper, true) => self.rk4_model::<false, true>(t, y, h, s0, c0),
            (Drag::Signed, false) => self.rk4_model::<true, false>(t, y, h, s0, c0),
            (Drag::Signed, true) => self.rk4_model::<true, true>(t, y, h, s0, c0),
        }
    }

    #[inline(always)]
    fn rk4_model<const SIGNED: bool, const FLOAT: bool>(
        &self,
        t: f64,
        y: &mut State,
        h: f64,
        s0: f64,
        c0: f64,
    ) {
        let theta = y[THETA];
        let sc = |th: f64| -> (f64, f64) {
            let d = th - theta;
            if d.abs() <= STAGE_TAYLOR_MAX {
                sin_cos_shifted(s0, c0, d)
            } else {
                th.sin_cos()
            }
        };
        let mut k1 = State::zeros();
        let mut k2 = State::zeros();
        let mut k3 = State::zeros();
        let mut k4 = State::zeros();
        self.rhs_model::<SIGNED, FLOAT>(t, y, s0, c0, &mut k1);
        let y2 = *y + k1 * (0.5 * h);
        let (s, c) = sc(y2[THETA]);
        self.rhs_model::<SIGNED, FLOAT>(t + 0.5 * h, &y2, s, c, &mut k2);
        let y3 = *y + k2 * (0.5 * h);
        let (s, c) = sc(y3[THETA]);
        self.rhs_model::<SIGNED, FLOAT>(t + 0.5 * h, &y3, s, c, &mut k3);
        let y4 = *y + k3 * h;
        let (s, c) = sc(y4[THETA]);
        self.rhs_model::<SIGNED, FLOAT>(t + h, &y4, s, c, &mut k4);
        *y += (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0);
    }
}

/// Episodes integrated together by [`rk4_lanes`]: the native rollouts step this many episodes
/// in lock-step so that the RK4 arithmetic runs on all of them at once (the compiler keeps the
/// lanes in SIMD registers); each lane's numbers are those of [`Glider::rk4_step`], bit for bit.
pub const LANES: usize = 8;

/// One value per lane.
pub type Lane = [f64; LANES];

/// Eq. (5)'s parameters of [`LANES`] episodes, one array per parameter (each world has its own:
/// model uncertainty scales the hydrodynamic coefficients per seed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneParams {
    pub m_f1: Lane,
    pub m_f3: Lane,
    pub i_f2: Lane,
    pub k_m: Lane,
    pub k_m0: Lane,
    pub k_q: Lane,
    pub k_d0: Lane,
    pub k_l0: Lane,
    pub k_l: Lane,
    pub m_p: Lane,
    pub r_p: Lane,
    pub r_b1: Lane,
    pub g: Lane,
}

impl LaneParams {
    /// Lane `l`'s parameters.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> GliderParams {
        GliderParams {
            m_f1: self.m_f1[l],
            m_f3: self.m_f3[l],
            i_f2: self.i_f2[l],
            k_m: self.k_m[l],
            k_m0: self.k_m0[l],
            k_q: self.k_q[l],
            k_d0: self.k_d0[l],
            k_l0: self.k_l0[l],
            k_l: self.k_l[l],
            m_p: self.m_p[l],
            r_p: self.r_p[l],
            r_b1: self.r_b1[l],
            g: self.g[l],
        }
    }

    /// Lane `l` gets `params(l)`.
    pub fn from_fn(params: impl Fn(usize) -> GliderParams) -> Self {
        let ps: [GliderParams; LANES] = std::array::from_fn(params);
        let col = |f: fn(&GliderParams) -> f64| -> Lane { std::array::from_fn(|l| f(&ps[l])) };
        LaneParams {
            m_f1: col(|p| p.m_f1),
            m_f3: col(|p| p.m_f3),
            i_f2: col(|p| p.i_f2),
            k_m: col(|p| p.k_m),
            k_m0: col(|p| p.k_m0),
            k_q: col(|p| p.k_q),
            k_d0: col(|p| p.k_d0),
            k_l0: col(|p| p.k_l0),
            k_l: col(|p| p.k_l),
            m_p: col(|p| p.m_p),
            r_p: col(|p| p.r_p),
            r_b1: col(|p| p.r_b1),
            g: col(|p| p.g),
        }
    }
}

/// The inputs and state of one RK4 step of [`LANES`] episodes: per lane the state (`y[i]` is
/// component i, in [`State`]'s order), the applied U1 and U2, the disturbance at the step's
/// three stage times t, t + h/2 and t + h (0 where no burst is active, as the scalar step
/// integrates those substeps), and sin θ, cos θ of the state.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LaneStep {
    pub y: [Lane; 6],
    pub u1: Lane,
    pub u2: Lane,
    pub d: [Lane; 3],
    pub s0: Lane,
    pub c0: Lane,
}

/// Working memory of [`rk4_lanes`] (the stages' slopes and states), kept by the caller so that
/// a step neither zeroes nor copies it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LaneWork {
    k: [[Lane; 6]; 4],
    y_stage: [Lane; 6],
}

/// One RK4 step of size `h` of eq. (5) for every lane of `st`, in place: lane by lane the same
/// operations in the same order as [`Glider::rk4_step`] (a test checks the bits).
#[inline(always)]
pub fn rk4_lanes(
    p: &LaneParams,
    drag: Drag,
    surface: Option<FloatingSurface>,
    st: &mut LaneStep,
    work: &mut LaneWork,
    h: f64,
) {
    match drag {
        Drag::Paper => rk4_lanes_model::<false>(p, surface, st, work, h),
        Drag::Signed => rk4_lanes_model::<true>(p, surface, st, work, h),
    }
}

/// The inputs of one RK4 stage in every lane: d(t) at the stage time, the stage state, and
/// its sin θ, cos θ.
struct LaneStage<'a> {
    d: &'a Lane,
    y: &'a [Lane; 6],
    s: &'a Lane,
    c: &'a Lane,
}

/// Eq. (5) in every lane ([`eq5`] lane by lane), with the floating surface only when some lane
/// is within its zone (below it the surface adds nothing: the same numbers, and the loop
/// without it is cheaper).
#[inline(always)]
fn rhs_lanes<const SIGNED: bool>(
    p: &LaneParams,
    surface: Option<FloatingSurface>,
    st: &LaneStep,
    at: LaneStage<'_>,
    dy: &mut [Lane; 6],
) {
    let near = surface.filter(|f| {
        let zone = f.zone_bottom_m();
        at.y[Z].iter().fold(false, |any, &z| any | (z < zone))
    });
    match near {
        Some(f) => rhs_lanes_loop::<SIGNED, true>(p, Some(f), st, at, dy),
        None => rhs_lanes_loop::<SIGNED, false>(p, None, st, at, dy),
    }
}

#[inline(always)]
fn rhs_lanes_loop<const SIGNED: bool, const FLOAT: bool>(
    p: &LaneParams,
    surface: Option<FloatingSurface>,
    st: &LaneStep,
    at: LaneStage<'_>,
    dy: &mut [Lane; 6],
) {
    let LaneStage { d, y, s, c } = at;
    for l in 0..LANES {
        let pl = p.lane(l);
        let (q, u, w) = (y[Q][l], y[U][l], y[W][l]);
        let (s, c) = (s[l], c[l]);
        let mut m_b = st.u1[l] + d[l];
        if FLOAT {
            if let Some(f) = &surface {
                // computed in every lane and selected, so that the loop has no branch
                let added = m_b + f.added_mass_kg(y[Z][l], w * c - u * s, pl.g);
                m_b = if y[Z][l] < f.zone_bottom_m() {
                    added
                } else {
                    m_b
                };
            }
        }
        let k = eq5::<SIGNED>(&pl, q, u, w, s, c, m_b, st.u2[l]);
        for (i, v) in k.into_iter().enumerate() {
            dy[i][l] = v;
        }
    }
}

/// out = y + k·a, lane by lane (nalgebra's `y + k * a` for each lane).
#[inline(always)]
fn lanes_axpy(y: &[Lane; 6], k: &[Lane; 6], a: f64, out: &mut [Lane; 6]) {
    for i in 0..6 {
        for l in 0..LANES {
            out[i][l] = y[i][l] + k[i][l] * a;
        }
    }
}

/// sin, cos of the stage angle `th` from θ's (the scalar step's `sc`: Taylor series of δ when
/// |δ| ≤ 1e-3, else `sin_cos`).
#[inline(always)]
fn lanes_stage_trig(theta: &Lane, s0: &Lane, c0: &Lane, th: &Lane) -> (Lane, Lane) {
    let (mut s, mut c) = ([0.0; LANES], [0.0; LANES]);
    let mut slow = false;
    for l in 0..LANES {
        let d = th[l] - theta[l];
        let fast = d.abs() <= STAGE_TAYLOR_MAX;
        slow |= !fast;
        (s[l], c[l]) = sin_cos_shifted(s0[l], c0[l], d);
    }
    if slow {
        for l in 0..LANES {
            // "not ≤" rather than ">": a NaN δ takes sin_cos, as in the scalar step
            let fast = (th[l] - theta[l]).abs() <= STAGE_TAYLOR_MAX;
            if !fast {
                (s[l], c[l]) = th[l].sin_cos();
            }
        }
    }
    (s, c)
}

#[inline(always)]
fn rk4_lanes_model<const SIGNED: bool>(
    p: &LaneParams,
    surface: Option<FloatingSurface>,
    st: &mut LaneStep,
    work: &mut LaneWork,
    h: f64,
) {
    let LaneWork { k, y_stage: ys } = work;
    let theta = st.y[THETA];
    let at = LaneStage {
        d: &st.d[0],
        y: &st.y,
        s: &st.s0,
        c: &st.c0,
    };
    rhs_lanes::<SIGNED>(p, surface, st, at, &mut k[0]);
    // stages 2, 3, 4: y + a·k_{i−1}, at the time whose d(t) is st.d[di]
    for (i, (a, di)) in [(0.5 * h, 1), (0.5 * h, 1), (h, 2)].into_iter().enumerate() {
        let (done, next) = k.split_at_mut(i + 1);
        lanes_axpy(&st.y, &done[i], a, ys);
        let (s, c) = lanes_stage_trig(&theta, &st.s0, &st.c0, &ys[THETA]);
        let at = LaneStage {
            d: &st.d[di],
            y: ys,
            s: &s,
            c: &c,
        };
        rhs_lanes::<SIGNED>(p, surface, st, at, &mut next[0]);
    }
    let h6 = h / 6.0;
    let [k1, k2, k3, k4] = &*k;
    for i in 0..6 {
        for l in 0..LANES {
            // nalgebra's `y += (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0)`, element by element
            st.y[i][l] += (k1[i][l] + (k2[i][l] + k3[i][l]) * 2.0 + k4[i][l]) * h6;
        }
    }
}

impl<D: Fn(f64) -> f64> Dynamics for Glider<'_, D> {
    #[inline(always)]
    fn rhs(&self, t: f64, y: &State, dy: &mut State) {
        let (s, c) = y[THETA].sin_cos();
        match (self.drag, self.surface.is_some()) {
            (Drag::Paper, false) => self.rhs_model::<false, false>(t, y, s, c, dy),
            (Drag::Paper, true) => self.rhs_model::<false, true>(t, y, s, c, dy),
            (Drag::Signed, false) => self.rhs_model::<true, false>(t, y, s, c, dy),
            (Drag::Signed, true) => self.rhs_model::<true, true>(t, y, s, c, dy),
        }
    }
}

/// One classical fourth-order Runge–Kutta step of size `h` from (t, y), in place.
#[inline(always)]
pub fn rk4_step<F: Dynamics>(f: &F, t: f64, y: &mut State, h: f64) {
    let mut k1 = State::zeros();
    let mut k2 = State::zeros();
    let mut k3 = State::zeros();
    let mut k4 = State::zeros();
    f.rhs(t, y, &mut k1);
    f.rhs(t + 0.5 * h, &(*y + k1 * (0.5 * h)), &mut k2);
    f.rhs(t + 0.5 * h, &(*y + k2 * (0.5 * h)), &mut k3);
    f.rhs(t + h, &(*y + k3 * h), &mut k4);
    *y += (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0);
}

/// Steady glide of eq. (5) at pitch θ with net buoyancy m_b (u̇ = ẇ = 0), by Newton's method
/// on (u, w) from the small-angle guess; returns (u, w) or None if it does not converge.
pub fn steady_glide(p: &GliderParams, theta: f64, m_b: f64) -> Option<(f64, f64)> {
    let (s, c) = theta.sin_cos();
    let guess_u = (-(m_b * p.g * s) / p.k_d0).abs().sqrt();
    let mut u = if guess_u > 0.0 { guess_u } else { 0.1 };
    let mut w = 0.0;
    for _ in 0..100 {
        let f1 = -p.k_d0 * u * u + p.k_l0 * u * w - m_b * p.g * s;
        let f2 = -p.k_l0 * u * u - (p.k_l + p.k_d0) * u * w + m_b * p.g * c;
        let (a, b) = (-2.0 * p.k_d0 * u + p.k_l0 * w, p.k_l0 * u);
        let (cc, d) = (
            -2.0 * p.k_l0 * u - (p.k_l + p.k_d0) * w,
            -(p.k_l + p.k_d0) * u,
        );
        let det = a * d - b * cc;
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let du = (f1 * d - f2 * b) / det;
        let dw = (a * f2 - cc * f1) / det;
        u -= du;
        w -= dw;
        if du.abs() < 1e-14 && dw.abs() < 1e-14 {
            return Some((u, w));
        }
    }
    None
}

/// Moving-mass offset U2 that zeroes q̇ in the steady glide (u, w) at pitch θ.
pub fn glide_trim_u2(p: &GliderParams, theta: f64, m_b: f64, u: f64, w: f64) -> f64 {
    let (s, c) = theta.sin_cos();
    ((p.m_f3 - p.m_f1 + p.k_m) * u * w - m_b * p.r_b1 * p.g * c + p.k_m0 * u * u)
        / (p.m_p * p.g * c)
        - p.r_p * s / c
}

#[cfg(test)]
mod tests {
    use super::*;

    fn glide(p: &GliderParams, u1: f64, u2: f64) -> Glider<'_, impl Fn(f64) -> f64> {
        Glider {
            params: p,
            u1,
            u2,
            disturbance: |_t: f64| 0.0,
            drag: Drag::Paper,
            surface: None,
        }
    }

    /// docs/model.md's checked steady glide: θ = −1 rad, m_b = +0.5 kg.
    #[test]
    fn steady_glide_matches_model_md() {
        for p in [GliderParams::literal(), GliderParams::rigid_body()] {
            let (u, w) = steady_glide(&p, -1.0, 0.5).unwrap();
            let rel = |a: f64, b: f64| ((a - b) / b).abs();
            assert!(rel(u, 0.7574) < 0.005, "u = {u}");
            assert!(rel(w, 0.0084) < 0.005, "w = {w}");
            let zdot = w * (-1f64).cos() - u * (-1f64).sin();
            assert!(rel(zdot, 0.642) < 0.005, "zdot = {zdot}");
            let trim = glide_trim_u2(&p, -1.0, 0.5, u, w);
            assert!((trim - 0.0244).abs() < 0.0001, "trim = {trim}");

            // Integrate from near the glide with the trim held and pitch fixed at -1: converges.
            let f = glide(&p, 0.5, trim);
            let mut y = State::from_column_slice(&[0.0, 0.0, -1.0, 0.0, 0.7, 0.0]);
            let mut t = 0.0;
            for _ in 0..20_000 {
                rk4_step(&f, t, &mut y, 0.01);
                t += 0.01;
            }
            assert!(rel(y[U], 0.7574) < 0.005, "u(t) = {}", y[U]);
            assert!(rel(y[W], 0.0084) < 0.005, "w(t) = {}", y[W]);
            assert!((y[THETA] + 1.0).abs() < 1e-3, "theta = {}", y[THETA]);
        }
    }

    /// Time from rest to 100 m with trim held (docs/model.md: 155.95 s literal, 162.37 s rigid-body).
    #[test]
    fn time_to_100m_from_rest() {
        for (p, expected) in [
            (GliderParams::literal(), 155.95),
            (GliderParams::rigid_body(), 162.37),
        ] {
            let (u, w) = steady_glide(&p, -1.0, 0.5).unwrap();
            let trim = glide_trim_u2(&p, -1.0, 0.5, u, w);
            let f = glide(&p, 0.5, trim);
            let mut y = State::from_column_slice(&[0.0, 0.0, -1.0, 0.0, 0.0, 0.0]);
            let (mut t, h) = (0.0, 0.01);
            while y[Z] < 100.0 {
                let prev = y;
                rk4_step(&f, t, &mut y, h);
                if y[Z] >= 100.0 {
                    t += h * (100.0 - prev[Z]) / (y[Z] - prev[Z]);
                    break;
                }
                t += h;
            }
            assert!((t - expected).abs() < 0.05, "t = {t}, expected {expected}");
        }
    }

    /// The one-sin_cos RK4 of `Glider` agrees with the generic RK4 to rounding level.
    #[test]
    fn fast_trig_rk4_matches_generic() {
        let p = GliderParams::literal();
        let f = glide(&p, 0.5, 0.02);
        let mut a = State::from_column_slice(&[0.0, 0.0, -0.3, 0.05, 0.2, 0.01]);
        let mut b = a;
        let mut t = 0.0;
        for _ in 0..100_000 {
            rk4_step(&f, t, &mut a, 0.01);
            f.rk4_step(t, &mut b, 0.01);
            t += 0.01;
        }
        assert!((a - b).amax() < 1e-9, "{}", (a - b).amax());
        // a fast rotation (|δ| > 1e-3) takes the sin_cos path and is identical
        let mut a = State::from_column_slice(&[0.0, 0.0, -0.3, 2.0, 0.2, 0.01]);
        let mut b = a;
        rk4_step(&f, 0.0, &mut a, 0.01);
        f.rk4_step(0.0, &mut b, 0.01);
        assert!((a - b).amax() < 1e-15);
    }

    /// RK4 is fourth order: halving h divides the error by about 16.
    #[test]
    fn rk4_order_of_convergence() {
        let p = GliderParams::literal();
        let f = glide(&p, 0.5, 0.0);
        let run = |h: f64| {
            let mut y = State::from_column_slice(&[0.0, 0.0, -0.5, 0.0, 0.1, 0.0]);
            let n = (4.0 / h).round() as usize;
            let mut t = 0.0;
            for _ in 0..n {
                rk4_step(&f, t, &mut y, h);
                t += h;
            }
            y
        };
        let reference = run(0.0005);
        let e1 = (run(0.04) - reference).norm();
        let e2 = (run(0.02) - reference).norm();
        let e3 = (run(0.01) - reference).norm();
        let order1 = (e1 / e2).log2();
        let order2 = (e2 / e3).log2();
        assert!(
            (order1 - 4.0).abs() < 0.3,
            "order {order1} ({e1:e}, {e2:e})"
        );
        assert!(
            (order2 - 4.0).abs() < 0.3,
            "order {order2} ({e2:e}, {e3:e})"
        );
    }
}
