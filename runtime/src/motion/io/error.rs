//! Why a motion file could not be read or written; every error names the file.

use std::path::PathBuf;

use super::pickle::PickleError;
use crate::npy::NpyError;

/// A motion file that could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum MotionError {
    /// Opening, reading or writing the file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The extension or content matches no reader.
    #[error("{}: {reason}", path.display())]
    UnknownFormat {
        /// The file.
        path: PathBuf,
        /// What was found instead.
        reason: String,
    },
    /// The pickle is malformed or uses what this reader refuses.
    #[error("{}: {source}", path.display())]
    Pickle {
        /// The file.
        path: PathBuf,
        /// The pickle error, with its byte offset.
        source: PickleError,
    },
    /// The .npz archive is not a readable zip.
    #[error("{}: not a readable .npz archive: {reason}", path.display())]
    Zip {
        /// The file.
        path: PathBuf,
        /// The zip library's message.
        reason: String,
    },
    /// A member of an .npz archive is not a readable .npy array.
    #[error("{}: array '{field}': {source}", path.display())]
    Npy {
        /// The file.
        path: PathBuf,
        /// The array's name.
        field: String,
        /// The .npy error.
        source: NpyError,
    },
    /// A key the format needs is absent.
    #[error("{}: no '{field}' (found: {})", path.display(), found.join(", "))]
    MissingField {
        /// The file.
        path: PathBuf,
        /// The key that was looked for.
        field: String,
        /// The keys present.
        found: Vec<String>,
    },
    /// A field holds the wrong shape or type.
    #[error("{}: '{field}' should be {expected}, got {got}", path.display())]
    BadField {
        /// The file.
        path: PathBuf,
        /// The field.
        field: String,
        /// What the format needs.
        expected: String,
        /// What the file holds.
        got: String,
    },
    /// Frames hold NaN, infinite or absurd values (use `LoadOptions::trim_non_finite` to keep
    /// the longest usable run instead).
    #[error(
        "{}: frame {first_frame} holds non-finite or absurd values (beyond ±{max:e}; \
         {frames} frames in all); pass --trim-non-finite to keep the longest usable run",
        path.display(),
        max = super::limits::MAX_ABS_VALUE
    )]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// The first frame with a non-finite value.
        first_frame: usize,
        /// How many frames hold one.
        frames: usize,
    },
    /// A BVH file that does not parse, or whose skeleton cannot be mapped onto SMPL.
    #[error("{}: line {line}: {reason}", path.display())]
    Bvh {
        /// The file.
        path: PathBuf,
        /// The 1-based line number.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A glTF or GLB file that does not parse or holds no skinned animation.
    #[error("{}: {reason}", path.display())]
    Gltf {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A `--skeleton-map` file that cannot be used with this skeleton.
    #[error("{}: line {line}: {reason}", path.display())]
    SkeletonMap {
        /// The map file.
        path: PathBuf,
        /// The 1-based line of the entry.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A member of an .npz archive decompresses to more than pamd reads from one archive.
    #[error(
        "{}: member '{member}' decompresses to more than {limit_bytes} bytes, the most pamd \
         reads from one .npz",
        path.display()
    )]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The archive member.
        member: String,
        /// The bound, bytes of all members together.
        limit_bytes: u64,
    },
    /// The motion has no frames.
    #[error("{}: the motion has no frames", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
}
