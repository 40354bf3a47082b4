//! `--skeleton-map`: a small TOML file naming, for a rig pamd does not recognise, which of
//! its joints is which SMPL joint: `l_knee = "Knee_L"`, one line a joint. Entries override
//! what the names say; joints left out are recognised by name as usual.

use std::path::{Path, PathBuf};

use crate::motion::skeleton::{Joint, NAMES};

/// One `smpl_joint = "source joint"` entry.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MapEntry {
    /// The SMPL joint.
    pub smpl: Joint,
    /// The source skeleton's joint name, exactly as the file spells it.
    pub source: String,
    /// The entry's 1-based line in the map file.
    pub line: usize,
}

/// A parsed skeleton map.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SkeletonMap {
    /// The file it came from.
    pub path: PathBuf,
    /// Its entries in file order.
    pub entries: Vec<MapEntry>,
}

/// A skeleton map that cannot be used.
#[derive(Debug, thiserror::Error)]
#[error("{}: line {line}: {reason}", path.display())]
pub struct MapFileError {
    /// The map file.
    pub path: PathBuf,
    /// The 1-based line (0 when the file could not be read).
    pub line: usize,
    /// What is wrong.
    pub reason: String,
}

fn line_of(text: &str, byte: usize) -> usize {
    text[..byte.min(text.len())].matches('\n').count() + 1
}

impl SkeletonMap {
    /// Read a map file.
    pub fn read(path: &Path) -> Result<Self, MapFileError> {
        let text = std::fs::read_to_string(path).map_err(|e| MapFileError {
            path: path.into(),
            line: 0,
            reason: e.to_string(),
        })?;
        Self::parse(&text, path)
    }

    /// Parse a map file's text.
    pub fn parse(text: &str, path: &Path) -> Result<Self, MapFileError> {
        let err = |line, reason: String| MapFileError {
            path: path.into(),
            line,
            reason,
        };
        let doc: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            let line = e.span().map_or(0, |s| line_of(text, s.start));
            err(line, e.message().to_string())
        })?;
        let mut entries = Vec::new();
        for (key, value) in &doc {
            // toml 0.8 tables do not keep spans per key: find the key's line in the text.
            let line = text
                .lines()
                .position(|l| {
                    let l = l.trim_start();
                    l.strip_prefix(key.as_str())
                        .or_else(|| l.strip_prefix(&format!("\"{key}\"")))
                        .is_some_and(|rest| rest.trim_start().starts_with('='))
                })
                .map_or(0, |i| i + 1);
            let smpl = Joint::from_name(&key.to_ascii_lowercase()).ok_or_else(|| {
                err(
                    line,
                    format!(
                        "'{key}' is not an SMPL joint (expected one of {})",
                        NAMES.join(", ")
                    ),
                )
            })?;
            let source = value.as_str().ok_or_else(|| {
                err(
                    line,
                    format!("'{key}' should name a joint in quotes, got {value}"),
                )
            })?;
            if let Some(prev) = entries.iter().find(|e: &&MapEntry| e.source == source) {
                return Err(err(
                    line,
                    format!(
                        "'{source}' is mapped twice: to {} (line {}) and to {key}",
                        prev.smpl.name(),
                        prev.line
                    ),
                ));
            }
            entries.push(MapEntry {
                smpl,
                source: source.to_string(),
                line,
            });
        }
        Ok(Self {
            path: path.into(),
            entries,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entries_and_errors_name_their_lines() {
        let p = Path::new("map.toml");
        let m = SkeletonMap::parse("# robot rig\nl_knee = \"Knee_L\"\npelvis = \"Root2\"\n", p)
            .unwrap();
        assert_eq!(m.entries.len(), 2);
        assert_eq!(m.entries[0].smpl, Joint::LKnee);
        assert_eq!(m.entries[0].line, 2);
        let e = SkeletonMap::parse("pelvis = \"A\"\nleft_knee = \"B\"\n", p).unwrap_err();
        assert_eq!(e.line, 2, "{e}");
        assert!(
            e.to_string().contains("'left_knee' is not an SMPL joint"),
            "{e}"
        );
        let e = SkeletonMap::parse("pelvis = \"A\"\nl_hip = \"A\"\n", p).unwrap_err();
        assert!(e.to_string().contains("mapped twice"), "{e}");
        let e = SkeletonMap::parse("pelvis = 3\n", p).unwrap_err();
        assert!(e.to_string().contains("line 1"), "{e}");
        assert!(SkeletonMap::parse("pelvis = \n", p).is_err());
    }
}
