//! Sampling dances from the denoiser: the cosine schedule and DDIM times ([`schedule`]),
//! the DDIM loop and update ([`ddim`]), DPM-Solver++(2M)'s update in its place ([`solver`]),
//! classifier-free guidance ([`guidance`]), seeded and replayed noise ([`noise`]), long
//! dances as half-overlapping windows ([`long`]), and the whole
//! song-to-[`crate::motion::Motion`] pipeline ([`generate`]).

pub mod ddim;
pub mod generate;
pub mod guidance;
pub mod live;
pub mod long;
pub mod noise;
pub mod schedule;
pub mod solver;

pub use ddim::{DdimConfig, Times, X0Predictor};
pub use generate::{
    Dance, GenerateError, Generator, OptionError, PreparedMusic, SampleOptions, StageTimes,
    ddim_eta, guidance_weight, prepare_music, samples_for_frames,
};
pub use long::WindowPlan;
pub use noise::{NoiseSource, ReplayNoise, SeededNoise};
pub use schedule::{Schedule, Timestep};
pub use solver::Solver;
