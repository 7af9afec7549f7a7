//! Linear state error feedback (LSEF) of the paper's eq. (9) with disturbance compensation.
//!
//! ```text
//! e1 = v1 − z1,  e2 = v2 − z2,  u0 = α1·e1 + α2·e2
//! Paper (eq. 9):       u = u0 − z3/b
//! Gao (standard LADRC): u = (u0 − z3)/b
//! ```
//!
//! The two laws differ unless the LSEF gains already contain 1/b (MODEL.md); the paper's
//! is the default because Table 4's α's were tuned with it.

use serde::{Deserialize, Serialize};

use crate::error::{finite, nonzero, ControllerError};

/// Which compensation law closes the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControlLaw {
    /// `u = u0 − z3/b` (eq. 9 as printed). JSON `"paper"`.
    #[default]
    Paper,
    /// `u = (u0 − z3)/b` (Gao's LADRC). JSON `"gao"`.
    Gao,
}

/// What one evaluation of the law produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LsefOutput {
    /// The command u.
    pub u: f64,
    /// The feedback term *as it enters u*: `u0` for [`ControlLaw::Paper`], `u0/b` for
    /// [`ControlLaw::Gao`], so that `u = feedback + z3_comp` under both laws.
    pub feedback: f64,
    /// The disturbance compensation −z3/b (the same under both laws).
    pub z3_comp: f64,
    /// Tracking error e1 = v1 − z1.
    pub e1: f64,
    /// Rate error e2 = v2 − z2.
    pub e2: f64,
}

/// The LSEF gains and law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lsef {
    pub alpha1: f64,
    pub alpha2: f64,
    b: f64,
    inv_b: f64,
    pub law: ControlLaw,
}

impl Lsef {
    /// `alpha1`, `alpha2` must be finite; `b` finite and non-zero.
    pub fn new(alpha1: f64, alpha2: f64, b: f64, law: ControlLaw) -> Result<Self, ControllerError> {
        finite("alpha1", alpha1)?;
        finite("alpha2", alpha2)?;
        nonzero("b", b)?;
        Ok(Lsef {
            alpha1,
            alpha2,
            b,
            inv_b: 1.0 / b,
            law,
        })
    }

    pub fn b(&self) -> f64 {
        self.b
    }

    /// Eq. (9) from the TD outputs `(v1, v2)` and the observer states `(z1, z2, z3)`.
    #[inline]
    pub fn compute(&self, v1: f64, v2: f64, z1: f64, z2: f64, z3: f64) -> LsefOutput {
        let e1 = v1 - z1;
        let e2 = v2 - z2;
        let u0 = self.alpha1 * e1 + self.alpha2 * e2;
        let z3_comp = -z3 * self.inv_b;
        let feedback = match self.law {
            ControlLaw::Paper => u0,
            ControlLaw::Gao => u0 * self.inv_b,
        };
        LsefOutput {
            u: feedback + z3_comp,
            feedback,
            z3_comp,
            e1,
            e2,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_and_gao_laws() {
        let p = Lsef::new(0.25, 0.75, 0.5, ControlLaw::Paper).unwrap();
        // e1 = 10 − 2 = 8, e2 = 1 − 0.5 = 0.5, u0 = 2 + 0.375 = 2.375, z3/b = 0.2.
        let o = p.compute(10.0, 1.0, 2.0, 0.5, 0.1);
        assert!((o.u - (2.375 - 0.2)).abs() < 1e-12);
        assert!((o.feedback + o.z3_comp - o.u).abs() < 1e-15);
        assert_eq!((o.e1, o.e2), (8.0, 0.5));
        let g = Lsef::new(0.25, 0.75, 0.5, ControlLaw::Gao).unwrap();
        let o = g.compute(10.0, 1.0, 2.0, 0.5, 0.1);
        assert!((o.u - (2.375 - 0.1) / 0.5).abs() < 1e-12);
        assert!((o.feedback + o.z3_comp - o.u).abs() < 1e-15);
    }

    #[test]
    fn serde_names() {
        assert_eq!(
            serde_json::to_string(&ControlLaw::Paper).unwrap(),
            "\"paper\""
        );
        let g: ControlLaw = serde_json::from_str("\"gao\"").unwrap();
        assert_eq!(g, ControlLaw::Gao);
        assert!(serde_json::from_str::<ControlLaw>("\"han\"").is_err());
    }

    #[test]
    fn rejects_bad_parameters() {
        let e = Lsef::new(0.25, 0.75, 0.0, ControlLaw::Paper).unwrap_err();
        assert!(e.to_string().contains("`b`"));
        let e = Lsef::new(f64::NAN, 0.75, 0.5, ControlLaw::Paper).unwrap_err();
        assert!(e.to_string().contains("`alpha1`"));
        let e = Lsef::new(0.25, f64::INFINITY, 0.5, ControlLaw::Paper).unwrap_err();
        assert!(e.to_string().contains("`alpha2`"));
    }
}
