//! Mamdani fuzzy tuner of the paper's Section 3.2.2: from the depth error e and its rate ec
//! to the LSEF gains α1, α2 by the rule Tables 1 and 2.
//!
//! The paper gives the rule tables and the set names only. The rest follows common
//! fuzzy-adaptive practice (MODEL.md, "Controller equations, cleaned up"):
//!
//! * inputs quantised onto the universe [−3, 3] by `e·Ke`, `ec·Kec` and clamped to it;
//!   seven evenly spaced triangular sets NB, NM, NS, ZO, PS, PM, PB centred at −3, …, 3
//!   with half-width 1 (NB and PB are shoulders: full membership beyond the ends);
//! * AND = min, implication = min (clipping), aggregation = max;
//! * output universe [0, 3] with sets ZO, PS, PM, PB centred at 0, 1, 2, 3 (half-width 1,
//!   truncated to the universe, so ZO is the falling half-triangle on [0, 1] and PB the rising
//!   half on [2, 3]); centroid defuzzification;
//! * the centroid mapped linearly onto a parameter range `[lo, hi]` so that the extreme
//!   attainable centroids — ZO alone (1/3) and PB alone (8/3) — map to `lo` and `hi`.
//!   With the paper's output sets α1, α2 only grow from a base value, so `lo` plays the role
//!   of Table 4's "initial" gains.
//!
//! The centroid is computed exactly and without allocation: each input has at most two
//! non-zero sets, so at most four rules fire, and on each unit segment [k, k+1] of the
//! output universe only the falling side of set k and the rising side of set k+1 are
//! non-zero, so the aggregated membership is integrated in closed form segment by segment
//! ([`centroid`]). [`brute_force_centroid`] is the slow numerical reference it is tested
//! against.

use serde::{Deserialize, Serialize};

use crate::error::{positive, ControllerError};

/// Half-width of the input universe [−3, 3].
pub const INPUT_UNIVERSE: f64 = 3.0;
/// Upper end of the output universe [0, 3].
pub const OUTPUT_UNIVERSE: f64 = 3.0;
/// Centroid of ZO alone at full strength (the right half-triangle on [0, 1]): the smallest
/// attainable centroid.
pub const CENTROID_MIN: f64 = 1.0 / 3.0;
/// Centroid of PB alone at full strength (the left half-triangle on [2, 3]): the largest.
pub const CENTROID_MAX: f64 = 8.0 / 3.0;

// Calibrated once on paper-case2/case3 with the literal preset (docs/reproduction.md): a grid
// over e_max ∈ {2, 5, 10, 30} m, ec_max ∈ {0.2, 0.5, 1} m/s, α1_hi ∈ {0.5, 1, 2},
// α2_hi ∈ {1.5, 3, 6}; this point beats LADRC on overshoot and settling in both cases.
/// Error range: |e| = 2 m maps to the edge of the universe (Ke = 3/2).
pub const DEFAULT_E_MAX: f64 = 2.0;
/// Error-rate range: |ec| = 1 m/s maps to the edge (Kec = 3/1).
pub const DEFAULT_EC_MAX: f64 = 1.0;
/// α1 range; `lo` is Table 4's initial α1 = 0.25.
pub const DEFAULT_ALPHA1_RANGE: [f64; 2] = [0.25, 2.0];
/// Provisional α2 range; `lo` is Table 4's initial α2 = 0.75.
pub const DEFAULT_ALPHA2_RANGE: [f64; 2] = [0.75, 3.0];

/// Names of the input sets, index 0..7 = centre −3..3.
pub const INPUT_SET_NAMES: [&str; 7] = ["NB", "NM", "NS", "ZO", "PS", "PM", "PB"];

/// An output fuzzy set; the discriminant is its centre on [0, 3].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum OutputSet {
    ZO = 0,
    PS = 1,
    PM = 2,
    PB = 3,
}

impl OutputSet {
    pub const fn index(self) -> usize {
        self as usize
    }
    /// Centroid of this set alone at full strength.
    pub const fn centroid(self) -> f64 {
        match self {
            OutputSet::ZO => CENTROID_MIN,
            OutputSet::PS => 1.0,
            OutputSet::PM => 2.0,
            OutputSet::PB => CENTROID_MAX,
        }
    }
}

/// A rule table: `table[e][ec]`, rows e = NB..PB, columns ec = NB..PB.
pub type RuleTable = [[OutputSet; 7]; 7];

/// Table 1 (rules of α1), exactly as printed: rows e = NB..PB, columns ec = NB..PB.
pub const ALPHA1_RULES: RuleTable = {
    use OutputSet::*;
    [
        [PB, PB, PM, PM, PS, ZO, ZO], // e = NB
        [PB, PB, PM, PS, PS, ZO, PS], // e = NM
        [PM, PM, PM, PS, ZO, PS, PS], // e = NS
        [PM, PM, PS, ZO, PS, PM, PM], // e = ZO
        [PS, PS, ZO, PS, PS, PM, PM], // e = PS
        [PS, ZO, PS, PM, PM, PM, PB], // e = PM
        [ZO, ZO, PM, PM, PM, PB, PB], // e = PB
    ]
};

/// Table 2 (rules of α2), exactly as printed: rows e = NB..PB, columns ec = NB..PB.
pub const ALPHA2_RULES: RuleTable = {
    use OutputSet::*;
    [
        [PS, PS, PB, PB, PB, PM, PS], // e = NB
        [PS, PS, PB, PM, PM, PS, ZO], // e = NM
        [ZO, PS, PM, PM, PS, PS, ZO], // e = NS
        [ZO, PS, PS, PS, PS, PS, ZO], // e = ZO
        [ZO, PS, PS, ZO, PS, PS, ZO], // e = PS
        [PS, PM, PS, PS, PS, PM, PS], // e = PM
        [PB, PM, PM, PM, PS, PS, PB], // e = PB
    ]
};

/// A quantised input: it belongs to set `lo` with membership `1 − frac` and to set `lo + 1`
/// with membership `frac` (`lo` ∈ 0..=5, `frac` ∈ [0, 1]); all other sets are 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fuzzified {
    pub lo: usize,
    pub frac: f64,
}

/// Fuzzify a quantised input `x` (already multiplied by its scale factor). Values beyond the
/// universe are clamped onto it (the shoulder sets), and NaN is treated as 0 (ZO) so the
/// gains stay finite: a NaN measurement still propagates through the LADRC itself.
#[inline]
pub fn fuzzify(x: f64) -> Fuzzified {
    let u = if x.is_nan() {
        0.0
    } else {
        x.clamp(-INPUT_UNIVERSE, INPUT_UNIVERSE)
    };
    let s = u + INPUT_UNIVERSE; // ∈ [0, 6]
                                // Truncation is floor for s ≥ 0, and avoids a libm `floor` call on baseline x86-64.
                                // At s = 6 take lo = 5, frac = 1, so lo + 1 stays a valid set.
    let lo = (s as usize).min(5);
    Fuzzified {
        lo,
        frac: s - lo as f64,
    }
}

/// Aggregated firing strength of each output set (index = [`OutputSet::index`]): the max over
/// the (at most four) rules with a non-zero premise of `min(μ_e, μ_ec)`.
#[inline]
pub fn output_weights(table: &RuleTable, e: Fuzzified, ec: Fuzzified) -> [f64; 4] {
    // Plain comparisons instead of `f64::min`/`max`, whose NaN handling costs two more
    // instructions each: every membership here is a number in [0, 1] (`fuzzify` never
    // returns NaN), where both give the same value.
    let min = |a: f64, b: f64| if b < a { b } else { a };
    let max = |a: f64, b: f64| if b > a { b } else { a };
    let (e0, e1) = (1.0 - e.frac, e.frac);
    let (c0, c1) = (1.0 - ec.frac, ec.frac);
    // the four rules that can fire: (output set, strength)
    let rules = [
        (table[e.lo][ec.lo], min(e0, c0)),
        (table[e.lo][ec.lo + 1], min(e0, c1)),
        (table[e.lo + 1][ec.lo], min(e1, c0)),
        (table[e.lo + 1][ec.lo + 1], min(e1, c1)),
    ];
    // Each set's strength from the rules that name it, in registers: writing `w[k]` at a
    // data-dependent k and reading `w` back whole stalled on the store forwarding. Max over
    // numbers ≥ +0 is exact and does not depend on the order.
    let mut w = [0.0_f64; 4];
    for (k, wk) in w.iter_mut().enumerate() {
        for &(set, strength) in &rules {
            *wk = max(*wk, if set.index() == k { strength } else { 0.0 });
        }
    }
    w
}

/// Exact centroid of the aggregated output membership `μ(x) = max_k min(w_k, tri_k(x))` on
/// [0, 3], for set strengths `w` ∈ [0, 1]⁴ (not all zero).
///
/// On segment [k, k+1], with t = x − k, only `F(t) = min(a, 1 − t)` (falling side of set k,
/// strength a) and `R(t) = min(b, t)` (rising side of set k+1, strength b) are non-zero, and
/// `max(F, R) = F + R − min(F, R)` where `min(F, R) = min(c, t, 1 − t)`, c = min(a, b), is a
/// clipped tent symmetric about t = 1/2. Each piece integrates in closed form:
///
/// ```text
/// ∫F  = a − a²/2          ∫t·F = a/2 − a²/2 + a³/6
/// ∫R  = b − b²/2          ∫t·R = b/2 − b³/6
/// ∫min = c' − c'²         ∫t·min = (c' − c'²)/2,   c' = min(c, 1/2)
/// ```
///
/// Summed per set rather than per segment (x = k + t): with S(w) = w − w²/2, a full-width
/// set j ∈ {PS, PM} clipped at w contributes area 2·S(w) and moment 2j·S(w) (it is
/// symmetric about j); ZO contributes S(w0) and w0/2 − w0²/2 + w0³/6; PB contributes
/// S(w3) and 2·S(w3) + w3/2 − w3³/6; the overlap on segment k subtracts area c' − c'² and
/// moment (k + 1/2)·(c' − c'²).
#[inline]
pub fn centroid(w: &[f64; 4]) -> f64 {
    // Products by constants instead of divisions: a division costs as much as the rest.
    const SIXTH: f64 = 1.0 / 6.0;
    let s = |x: f64| x - 0.5 * x * x;
    // (weights are numbers in [0, 1]: a comparison is `f64::min` without its NaN handling)
    let min = |a: f64, b: f64| if b < a { b } else { a };
    let overlap = |a: f64, b: f64| {
        let c = min(min(a, b), 0.5);
        c - c * c
    };
    let [w0, w1, w2, w3] = *w;
    let (s0, s1, s2, s3) = (s(w0), s(w1), s(w2), s(w3));
    let (o0, o1, o2) = (overlap(w0, w1), overlap(w1, w2), overlap(w2, w3));
    let area = s0 + 2.0 * (s1 + s2) + s3 - (o0 + o1 + o2);
    let moment = (0.5 * w0 - 0.5 * w0 * w0 + w0 * w0 * w0 * SIXTH)
        + 2.0 * s1
        + 4.0 * s2
        + (2.0 * s3 + 0.5 * w3 - w3 * w3 * w3 * SIXTH)
        - (0.5 * o0 + 1.5 * o1 + 2.5 * o2);
    moment / area
}

/// Numerical reference for the centroid, slow and independent of the shortcuts above: all
/// 49 rules are evaluated with triangular memberships (shoulders at the ends), and the
/// aggregated output is integrated by the midpoint rule on `n` cells of [0, 3].
/// `e_q`, `ec_q` are quantised inputs (not clamped: the shoulders handle the ends).
pub fn brute_force_centroid(table: &RuleTable, e_q: f64, ec_q: f64, n: usize) -> f64 {
    fn input_membership(i: usize, u: f64) -> f64 {
        let c = i as f64 - INPUT_UNIVERSE;
        if (i == 0 && u <= c) || (i == 6 && u >= c) {
            1.0
        } else {
            (1.0 - (u - c).abs()).max(0.0)
        }
    }
    let mut w = [0.0_f64; 4];
    for (i, row) in table.iter().enumerate() {
        for (j, set) in row.iter().enumerate() {
            let s = input_membership(i, e_q).min(input_membership(j, ec_q));
            w[set.index()] = w[set.index()].max(s);
        }
    }
    let dx = OUTPUT_UNIVERSE / n as f64;
    let (mut area, mut moment) = (0.0, 0.0);
    for m in 0..n {
        let x = (m as f64 + 0.5) * dx;
        let mu = (0..4)
            .map(|k| w[k].min((1.0 - (x - k as f64).abs()).max(0.0)))
            .fold(0.0_f64, f64::max);
        area += mu * dx;
        moment += x * mu * dx;
    }
    moment / area
}

/// Map a centroid `y` ∈ [1/3, 8/3] linearly onto `[lo, hi]` (clamped against rounding).
#[inline]
pub fn map_to_range(y: f64, range: [f64; 2]) -> f64 {
    let [lo, hi] = range;
    // 1/(8/3 − 1/3) = 3/7, as a product (a constant divisor would still be a division).
    const INV_SPAN: f64 = 3.0 / 7.0;
    let t = (y - CENTROID_MIN) * INV_SPAN;
    (lo + t * (hi - lo)).clamp(lo, hi)
}

/// Scale factors and output ranges of the fuzzy tuner. Provisional defaults (the paper does
/// not publish them): see [`DEFAULT_E_MAX`], [`DEFAULT_EC_MAX`], [`DEFAULT_ALPHA1_RANGE`],
/// [`DEFAULT_ALPHA2_RANGE`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FuzzyConfig {
    /// Ke: the error e (m) is quantised as `e·Ke` onto [−3, 3].
    pub e_scale: f64,
    /// Kec: the error rate ec (m/s) is quantised as `ec·Kec` onto [−3, 3].
    pub ec_scale: f64,
    /// `[lo, hi]` of α1.
    pub alpha1_range: [f64; 2],
    /// `[lo, hi]` of α2.
    pub alpha2_range: [f64; 2],
}

impl Default for FuzzyConfig {
    fn default() -> Self {
        FuzzyConfig::from_maxima(
            DEFAULT_E_MAX,
            DEFAULT_EC_MAX,
            DEFAULT_ALPHA1_RANGE,
            DEFAULT_ALPHA2_RANGE,
        )
    }
}

impl FuzzyConfig {
    /// Scale factors from the input magnitudes that reach the edge of the universe:
    /// Ke = 3/e_max, Kec = 3/ec_max.
    pub fn from_maxima(
        e_max: f64,
        ec_max: f64,
        alpha1_range: [f64; 2],
        alpha2_range: [f64; 2],
    ) -> Self {
        FuzzyConfig {
            e_scale: INPUT_UNIVERSE / e_max,
            ec_scale: INPUT_UNIVERSE / ec_max,
            alpha1_range,
            alpha2_range,
        }
    }

    pub fn validate(&self) -> Result<(), ControllerError> {
        positive("e_scale", self.e_scale)?;
        positive("ec_scale", self.ec_scale)?;
        check_range("alpha1_range", self.alpha1_range)?;
        check_range("alpha2_range", self.alpha2_range)?;
        Ok(())
    }
}

fn check_range(field: &str, [lo, hi]: [f64; 2]) -> Result<(), ControllerError> {
    if lo.is_finite() && hi.is_finite() && lo < hi {
        Ok(())
    } else {
        Err(ControllerError::invalid(
            field,
            format!("[{lo}, {hi}]"),
            "need finite lo < hi",
        ))
    }
}

/// The fuzzy tuner: `(e, ec) → (α1, α2)` by Tables 1 and 2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FuzzyTuner {
    cfg: FuzzyConfig,
}

impl FuzzyTuner {
    pub fn new(cfg: FuzzyConfig) -> Result<Self, ControllerError> {
        cfg.validate()?;
        Ok(FuzzyTuner { cfg })
    }

    pub fn config(&self) -> &FuzzyConfig {
        &self.cfg
    }

    /// The fuzzified inputs for physical `e` (m) and `ec` (m/s).
    #[inline]
    pub fn fuzzify(&self, e: f64, ec: f64) -> (Fuzzified, Fuzzified) {
        (
            fuzzify(e * self.cfg.e_scale),
            fuzzify(ec * self.cfg.ec_scale),
        )
    }

    /// The raw centroids (on [1/3, 8/3]) of the α1 and α2 rule bases.
    #[inline]
    pub fn centroids(&self, e: f64, ec: f64) -> (f64, f64) {
        let (fe, fc) = self.fuzzify(e, ec);
        (
            centroid(&output_weights(&ALPHA1_RULES, fe, fc)),
            centroid(&output_weights(&ALPHA2_RULES, fe, fc)),
        )
    }

    /// The gains `(α1, α2)`, each within its configured range.
    #[inline]
    pub fn gains(&self, e: f64, ec: f64) -> (f64, f64) {
        let (y1, y2) = self.centroids(e, ec);
        (
            map_to_range(y1, self.cfg.alpha1_range),
            map_to_range(y2, self.cfg.alpha2_range),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::OutputSet::*;
    use super::*;

    /// Small deterministic generator (the crate has no `rand` dependency).
    struct XorShift(u64);
    impl XorShift {
        fn next_f64(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn tables_as_printed() {
        // Table 1: (e, ec) = (NB, NB) PB; (NM, PB) PS; (ZO, ZO) ZO; (PS, NS) ZO; (PM, NM) ZO;
        // (PB, NS) PM; (PB, PB) PB; (NS, PM) PS.
        assert_eq!(ALPHA1_RULES[0][0], PB);
        assert_eq!(ALPHA1_RULES[1][6], PS);
        assert_eq!(ALPHA1_RULES[3][3], ZO);
        assert_eq!(ALPHA1_RULES[4][2], ZO);
        assert_eq!(ALPHA1_RULES[5][1], ZO);
        assert_eq!(ALPHA1_RULES[6][2], PM);
        assert_eq!(ALPHA1_RULES[6][6], PB);
        assert_eq!(ALPHA1_RULES[2][5], PS);
        // Table 2: (NB, NS) PB; (NM, PB) ZO; (NS, NB) ZO; (ZO, NM) PS; (PS, ZO) ZO;
        // (PM, NM) PM; (PM, PB) PS; (PB, NB) PB; (PB, PS) PS.
        assert_eq!(ALPHA2_RULES[0][2], PB);
        assert_eq!(ALPHA2_RULES[1][6], ZO);
        assert_eq!(ALPHA2_RULES[2][0], ZO);
        assert_eq!(ALPHA2_RULES[3][1], PS);
        assert_eq!(ALPHA2_RULES[4][3], ZO);
        assert_eq!(ALPHA2_RULES[5][1], PM);
        assert_eq!(ALPHA2_RULES[5][6], PS);
        assert_eq!(ALPHA2_RULES[6][0], PB);
        assert_eq!(ALPHA2_RULES[6][4], PS);
        // Whole-row spot checks.
        assert_eq!(ALPHA1_RULES[3], [PM, PM, PS, ZO, PS, PM, PM]);
        assert_eq!(ALPHA2_RULES[4], [ZO, PS, PS, ZO, PS, PS, ZO]);
    }

    #[test]
    fn single_set_centroids() {
        for set in [ZO, PS, PM, PB] {
            let mut w = [0.0; 4];
            w[set.index()] = 1.0;
            assert!((centroid(&w) - set.centroid()).abs() < 1e-14, "{set:?}");
        }
        // A clipped ZO moves towards the middle of [0, 1]: centroid > 1/3.
        assert!(centroid(&[0.3, 0.0, 0.0, 0.0]) > CENTROID_MIN);
    }

    #[test]
    fn exact_centroid_matches_brute_force() {
        let tuner = FuzzyTuner::new(FuzzyConfig::default()).unwrap();
        let check = |eq: f64, ecq: f64| {
            for table in [&ALPHA1_RULES, &ALPHA2_RULES] {
                let exact = centroid(&output_weights(table, fuzzify(eq), fuzzify(ecq)));
                let brute = brute_force_centroid(table, eq, ecq, 30_000);
                assert!(
                    (exact - brute).abs() < 1e-6,
                    "e = {eq}, ec = {ecq}: exact {exact}, brute {brute}"
                );
            }
        };
        // Regular grid across and beyond the universe (step 0.35 hits centres, edges,
        // and points in between).
        for i in 0..=24 {
            for j in 0..=24 {
                check(-4.2 + 0.35 * i as f64, -4.2 + 0.35 * j as f64);
            }
        }
        let mut rng = XorShift(0x9E37_79B9_7F4A_7C15);
        for _ in 0..300 {
            check(8.0 * rng.next_f64() - 4.0, 8.0 * rng.next_f64() - 4.0);
        }
        // Physical inputs through the tuner's scales, too.
        let (y1, _) = tuner.centroids(2.7, -0.31);
        let brute = brute_force_centroid(
            &ALPHA1_RULES,
            2.7 * 3.0 / DEFAULT_E_MAX,
            -0.31 * 3.0 / DEFAULT_EC_MAX,
            30_000,
        );
        assert!((y1 - brute).abs() < 1e-6);
    }

    #[test]
    fn centroid_stays_within_extremes_and_gains_within_ranges() {
        let tuner = FuzzyTuner::new(FuzzyConfig::default()).unwrap();
        let cfg = *tuner.config();
        let n = 600;
        for i in 0..=n {
            for j in 0..=n {
                let eq = -3.3 + 6.6 * i as f64 / n as f64;
                let ecq = -3.3 + 6.6 * j as f64 / n as f64;
                for table in [&ALPHA1_RULES, &ALPHA2_RULES] {
                    let y = centroid(&output_weights(table, fuzzify(eq), fuzzify(ecq)));
                    assert!(
                        (CENTROID_MIN - 1e-12..=CENTROID_MAX + 1e-12).contains(&y),
                        "centroid {y} at ({eq}, {ecq})"
                    );
                }
                let (a1, a2) = tuner.gains(eq / cfg.e_scale, ecq / cfg.ec_scale);
                assert!((cfg.alpha1_range[0]..=cfg.alpha1_range[1]).contains(&a1));
                assert!((cfg.alpha2_range[0]..=cfg.alpha2_range[1]).contains(&a2));
            }
        }
    }

    #[test]
    fn one_rule_fires_at_set_centres() {
        for cfg in [
            FuzzyConfig::default(),
            // Scales whose centres are exact binary fractions.
            FuzzyConfig {
                e_scale: 0.25,
                ec_scale: 2.0,
                ..FuzzyConfig::default()
            },
        ] {
            let tuner = FuzzyTuner::new(cfg).unwrap();
            for i in -3..=3 {
                for j in -3..=3 {
                    let (e, ec) = (i as f64 / cfg.e_scale, j as f64 / cfg.ec_scale);
                    let (fe, fc) = tuner.fuzzify(e, ec);
                    let strengths = [
                        (1.0 - fe.frac).min(1.0 - fc.frac),
                        (1.0 - fe.frac).min(fc.frac),
                        fe.frac.min(1.0 - fc.frac),
                        fe.frac.min(fc.frac),
                    ];
                    assert_eq!(strengths.iter().filter(|&&s| s > 1e-9).count(), 1);
                    let (ie, ic) = ((i + 3) as usize, (j + 3) as usize);
                    let (a1, a2) = tuner.gains(e, ec);
                    let want1 = map_to_range(ALPHA1_RULES[ie][ic].centroid(), cfg.alpha1_range);
                    let want2 = map_to_range(ALPHA2_RULES[ie][ic].centroid(), cfg.alpha2_range);
                    assert!(
                        (a1 - want1).abs() < 1e-9,
                        "α1 at ({i}, {j}): {a1} vs {want1}"
                    );
                    assert!(
                        (a2 - want2).abs() < 1e-9,
                        "α2 at ({i}, {j}): {a2} vs {want2}"
                    );
                }
            }
        }
        // The extremes map onto the range ends.
        let r = [0.25, 1.0];
        assert!((map_to_range(ZO.centroid(), r) - 0.25).abs() < 1e-15);
        assert!((map_to_range(PB.centroid(), r) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn saturates_beyond_universe_and_ignores_nan() {
        let tuner = FuzzyTuner::new(FuzzyConfig::default()).unwrap();
        assert_eq!(tuner.gains(1e9, -1e9), tuner.gains(10.0, -1.0));
        let (a1, a2) = tuner.gains(f64::NAN, f64::NAN);
        assert_eq!((a1, a2), tuner.gains(0.0, 0.0));
    }

    #[test]
    fn rejects_bad_parameters() {
        let d = FuzzyConfig::default();
        for (cfg, field) in [
            (FuzzyConfig { e_scale: 0.0, ..d }, "`e_scale`"),
            (
                FuzzyConfig {
                    ec_scale: f64::INFINITY,
                    ..d
                },
                "`ec_scale`",
            ),
            (
                FuzzyConfig {
                    alpha1_range: [1.0, 0.25],
                    ..d
                },
                "`alpha1_range`",
            ),
            (
                FuzzyConfig {
                    alpha2_range: [0.75, 0.75],
                    ..d
                },
                "`alpha2_range`",
            ),
            (
                FuzzyConfig {
                    alpha2_range: [f64::NAN, 1.0],
                    ..d
                },
                "`alpha2_range`",
            ),
        ] {
            let e = FuzzyTuner::new(cfg).unwrap_err();
            assert!(e.to_string().contains(field), "{e} should name {field}");
        }
    }
}
