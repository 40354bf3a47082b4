//! Skeletons of other rigs (Mixamo, CMU, HumanIK, LAFAN1, Blender, Bandai-Namco, ...) and
//! their retargeting onto SMPL: which joint is which ([`names`], [`mapping`], a user's
//! [`map_file`]), the source's forward kinematics ([`skeleton`]) and the rest-pose-free
//! solve ([`to_smpl`]).

pub mod map_file;
pub mod mapping;
pub mod names;
pub mod rerig;
pub mod skeleton;
pub mod to_smpl;

pub use map_file::SkeletonMap;
pub use mapping::{MappingError, SmplMapping};
pub use skeleton::{Rig, RigGlobals, RigJoint, RigPose, SourceMotion};
pub use to_smpl::{RestPose, RigRetarget, UpAxis};
