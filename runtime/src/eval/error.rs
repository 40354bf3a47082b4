//! Why a dance or a recording could not be evaluated.

use std::path::PathBuf;

/// An evaluation failure, naming the file and the field where there is one.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The dance or recording file could not be read.
    #[error(transparent)]
    Motion(#[from] crate::motion::MotionError),
    /// The song could not be read.
    #[error(transparent)]
    Audio(#[from] crate::audio::AudioError),
    /// The song's features could not be computed.
    #[error("{}: features: {source}", path.display())]
    Features {
        /// The song.
        path: PathBuf,
        /// What went wrong.
        source: crate::features::FeatureError,
    },
    /// The pose prior could not be loaded or run.
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    /// A field holds something other than what the format needs.
    #[error("{}: field '{field}': expected {expected}, got {got}", path.display())]
    Field {
        /// The file.
        path: PathBuf,
        /// The field.
        field: String,
        /// What the format needs.
        expected: String,
        /// What is there.
        got: String,
    },
    /// The dance has no frames to score.
    #[error("{}: no frames to evaluate", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
}
