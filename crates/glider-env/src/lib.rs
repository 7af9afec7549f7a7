//! glider-env: the vertical-plane underwater glider of Wang et al. (2021), eq. (5), and a
//! reset/step depth-tracking environment around it. Pure Rust; the Python binding lives in
//! `crates/glider-py`.

pub mod batch;
pub mod config;
pub mod cost;
pub mod dynamics;
pub mod env;
pub mod episode;
pub mod error;
mod lanes;
pub mod metrics;
pub mod mlp;
pub mod model;
pub mod params;
pub mod rollout;
pub mod scenario;

pub use batch::GliderBatch;
pub use config::{ActionMode, AutopilotConfig, EnvConfig, Feedforward, RewardConfig};
pub use dynamics::{rk4_step, Dynamics, Glider, State};
pub use env::{GliderEnv, StepInfo, StepOutcome, Termination, World};
pub use episode::EpisodeRecord;
pub use error::{GliderError, Result};
pub use lanes::TraceRow;
pub use mlp::Mlp;
pub use model::{Drag, FloatingSurface, ModelConfig, Surface};
pub use params::GliderParams;
pub use scenario::Scenario;

/// The environment's version (the `-vN` of `GliderDepth-vN`); any change to the dynamics,
/// reward or termination bumps it.
pub const ENV_ID: &str = "GliderDepth-v0";
