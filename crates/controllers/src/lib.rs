//! Controllers for underwater-glider depth and pitch control.
//!
//! Every controller implements [`Controller`]: `reset` to its initial state, `update` once per
//! control period with the reference and the measurement, returning the output *and* its parts
//! (as the `pid` crate does), so a caller can log what each term contributed.
//!
//! The paper's depth controllers (Section 3; Tables 1, 2, 4): [`Pid`], [`Ladrc`] (the
//! tracking differentiator [`td`], observer [`leso`] and feedback law [`lsef`]) and the
//! fuzzy-adaptive [`Fladrc`] (tuner in [`fuzzy`]). The [`registry`] is the one table of
//! named controllers (and presets); [`ReferenceController`] builds any of them by name from
//! JSON overrides.
//!
//! ```
//! use glider_controllers::{Controller, Pid, PidConfig};
//! let mut pid = Pid::new(PidConfig { kp: 0.08, ki: 1.0e-6, kd: 0.0, dt: 0.01, ..PidConfig::default() }).unwrap();
//! let out = pid.update(100.0, 0.0);
//! assert!((out.output - 8.0).abs() < 1e-6);
//! assert_eq!(out.parts.len(), 3);
//! ```

pub mod error;
pub mod filter;
pub mod fladrc;
pub mod fuzzy;
pub mod ladrc;
pub mod leso;
pub mod lsef;
pub mod pid;
pub mod reference;
pub mod registry;
pub mod td;

pub use error::ControllerError;
pub use fladrc::{EcSource, Fladrc, FladrcConfig};
pub use fuzzy::{FuzzyConfig, FuzzyTuner};
pub use ladrc::{InitMode, Ladrc, LadrcConfig, ObserverInput};
pub use leso::{Leso, LesoConfig};
pub use lsef::{ControlLaw, Lsef};
pub use pid::{Pid, PidConfig};
pub use reference::ReferenceController;
pub use registry::{ControllerEntry, REGISTRY};
pub use td::{fhan, TdConfig, TrackingDifferentiator};

/// What one `update` produced: the output (before the plant's saturation) and the named
/// contributions that make it up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOutput {
    /// The command, in the actuator's unit.
    pub output: f64,
    /// Named parts of the command (e.g. `("p", ..)`, `("i", ..)`, `("d", ..)`).
    pub parts: Parts,
}

/// Up to four named parts of a control output; fixed-size so `update` never allocates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Parts {
    names: [&'static str; 4],
    values: [f64; 4],
    len: usize,
}

impl Parts {
    pub fn new(items: &[(&'static str, f64)]) -> Self {
        let mut p = Parts {
            names: [""; 4],
            values: [0.0; 4],
            len: items.len().min(4),
        };
        for (i, (n, v)) in items.iter().take(4).enumerate() {
            p.names[i] = n;
            p.values[i] = *v;
        }
        p
    }
    pub fn len(&self) -> usize {
        self.len
    }
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    pub fn get(&self, name: &str) -> Option<f64> {
        (0..self.len)
            .find(|&i| self.names[i] == name)
            .map(|i| self.values[i])
    }
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, f64)> + '_ {
        (0..self.len).map(|i| (self.names[i], self.values[i]))
    }
}

/// A discrete-time single-output controller run at a fixed period.
pub trait Controller {
    /// Back to the initial state (as at construction).
    fn reset(&mut self);
    /// One control period: `reference` is the set point, `measurement` the measured output.
    fn update(&mut self, reference: f64, measurement: f64) -> ControlOutput;
    /// [`Self::update`]'s output alone (the same computation, the same value): for a caller
    /// that reads nothing else, through a `dyn` controller without the parts written out.
    #[inline]
    fn update_output(&mut self, reference: f64, measurement: f64) -> f64 {
        self.update(reference, measurement).output
    }
    /// Tell the controller what the actuator actually applied after the last `update`
    /// (saturation, lag). Controllers with observers or anti-windup use it; others ignore it.
    fn observe_applied(&mut self, _applied: f64) {}
    /// The control period, s.
    fn dt(&self) -> f64;
}
