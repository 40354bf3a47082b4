//! Files a command writes. Each is checked before the command's work starts (not one of
//! its inputs, not already there unless `--force`, in a folder that exists and takes a new
//! file), written under a partial name beside itself and renamed into place when complete,
//! so a failed or interrupted run neither leaves half a file under the real name nor
//! destroys the one that was there.

use crate::playback::Recording;
use crate::robot::Robot;
use anyhow::{Context, bail};
use std::fs::{self, File};
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

/// An output file that passed its checks, to be written at [`OutFile::partial`] and then
/// [`OutFile::commit`]ted. Dropped uncommitted, the partial file is removed.
#[derive(Debug)]
pub struct OutFile {
    path: PathBuf,
    partial: PathBuf,
    committed: bool,
    keep_partial: bool,
}

impl OutFile {
    /// Check `path` as the output of a command that reads `inputs`; with `force` an existing
    /// file (never an input) may be replaced.
    pub fn check(path: &Path, inputs: &[&Path], force: bool) -> anyhow::Result<OutFile> {
        if let Some(input) = inputs.iter().find(|input| same_file(path, input)) {
            bail!(
                "{} is this command's input {}; write the output to another file",
                path.display(),
                input.display()
            );
        }
        match fs::metadata(path) {
            Ok(m) if m.is_dir() => bail!("{} is a folder, not a file to write", path.display()),
            // A device or pipe (/dev/null, /dev/stdout) is written as it is.
            Ok(m) if !m.is_file() => {
                return Ok(OutFile {
                    path: path.to_path_buf(),
                    partial: path.to_path_buf(),
                    committed: true,
                    keep_partial: false,
                });
            }
            Ok(_) if !force => bail!(
                "{} exists; pass --force to replace it, or write to another file",
                path.display()
            ),
            _ => {}
        }
        let folder = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        if !folder.is_dir() {
            bail!(
                "cannot write {}: the folder {} does not exist",
                path.display(),
                folder.display()
            );
        }
        let partial = partial_path(path)?;
        // Found now, not after the run: a folder that takes no new file.
        File::create(&partial).with_context(|| {
            format!(
                "cannot write {}: creating {} failed",
                path.display(),
                partial.display()
            )
        })?;
        Ok(OutFile {
            path: path.to_path_buf(),
            partial,
            committed: false,
            keep_partial: false,
        })
    }

    /// Leave the partial file where it is if the command fails before committing: for a
    /// recording streamed as it runs, what it holds is the record of a run that went wrong.
    pub fn keeping_partial(mut self) -> Self {
        self.keep_partial = true;
        self
    }

    /// Where to write: beside the output, with the same extension (writers that pick a
    /// format by extension still do).
    pub fn partial(&self) -> &Path {
        &self.partial
    }

    /// The output's own name.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Move the written file into place.
    pub fn commit(mut self) -> anyhow::Result<PathBuf> {
        if self.partial == self.path {
            return Ok(std::mem::take(&mut self.path));
        }
        fs::rename(&self.partial, &self.path).with_context(|| {
            format!(
                "moving {} into place as {}",
                self.partial.display(),
                self.path.display()
            )
        })?;
        self.committed = true;
        Ok(std::mem::take(&mut self.path))
    }
}

impl Drop for OutFile {
    fn drop(&mut self) {
        if !self.committed && !self.keep_partial {
            let _ = fs::remove_file(&self.partial);
        }
    }
}

/// Start `recording` streaming into `target`'s partial file, which a run that dies leaves
/// behind with what it recorded up to the last second.
pub fn stream_recording(
    recording: &mut Recording,
    target: OutFile,
    robot: &Robot,
    rate_hz: f64,
    source: &str,
) -> anyhow::Result<OutFile> {
    recording
        .stream_to(target.partial(), robot, rate_hz, source)
        .with_context(|| format!("starting the recording {}", target.path().display()))?;
    Ok(target.keeping_partial())
}

/// End a streamed recording: the whole of it written over the partial file, renamed into
/// place.
pub fn save_recording(
    recording: &mut Recording,
    target: OutFile,
    robot: &Robot,
    rate_hz: f64,
    source: &str,
) -> anyhow::Result<()> {
    let path = target.path().to_path_buf();
    if let Err(e) = recording.end_stream() {
        eprintln!("warning: streaming {}: {e}", path.display());
    }
    recording
        .save(target.partial(), robot, rate_hz, source)
        .with_context(|| format!("writing the recording {}", path.display()))?;
    target.commit()?;
    eprintln!("recorded {} ticks to {}", recording.len(), path.display());
    Ok(())
}

/// `dir/name.partial.ext` for `dir/name.ext`.
fn partial_path(path: &Path) -> anyhow::Result<PathBuf> {
    let Some(stem) = path.file_stem() else {
        bail!("{} does not name a file", path.display());
    };
    let mut name = stem.to_os_string();
    name.push(".partial");
    if let Some(ext) = path.extension() {
        name.push(".");
        name.push(ext);
    }
    Ok(path.with_file_name(name))
}

/// Whether two paths are one file (through links and different spellings).
fn same_file(a: &Path, b: &Path) -> bool {
    match (fs::metadata(a), fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("pamd-out-file-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn an_output_is_written_aside_and_renamed_into_place() {
        let d = dir("commit");
        let out = OutFile::check(&d.join("dance.npz"), &[], false).unwrap();
        assert_eq!(out.partial(), d.join("dance.partial.npz"));
        fs::write(out.partial(), b"new").unwrap();
        assert!(!d.join("dance.npz").exists());
        out.commit().unwrap();
        assert_eq!(fs::read(d.join("dance.npz")).unwrap(), b"new");
        assert!(!d.join("dance.partial.npz").exists());
    }

    #[test]
    fn an_existing_file_needs_force_and_survives_a_failed_run() {
        let d = dir("force");
        let path = d.join("song.npy");
        fs::write(&path, b"old").unwrap();
        let refused = OutFile::check(&path, &[], false).unwrap_err();
        assert!(refused.to_string().contains("pass --force"), "{refused}");
        let out = OutFile::check(&path, &[], true).unwrap();
        fs::write(out.partial(), b"half").unwrap();
        drop(out); // the run failed
        assert_eq!(fs::read(&path).unwrap(), b"old");
        assert!(!d.join("song.partial.npy").exists());
    }

    #[test]
    fn an_input_is_never_an_output_whatever_its_spelling() {
        let d = dir("input");
        let input = d.join("a.bvh");
        fs::write(&input, b"HIERARCHY").unwrap();
        let spelled = d.join(".").join("a.bvh");
        let e = OutFile::check(&spelled, &[&input], true).unwrap_err();
        assert!(e.to_string().contains("input"), "{e}");
        assert_eq!(fs::read(&input).unwrap(), b"HIERARCHY");
    }

    #[test]
    fn a_device_is_written_as_it_is() {
        let out = OutFile::check(Path::new("/dev/null"), &[], false).unwrap();
        assert_eq!(out.partial(), Path::new("/dev/null"));
        fs::write(out.partial(), b"gone").unwrap();
        out.commit().unwrap();
        assert!(Path::new("/dev/null").exists());
    }

    #[test]
    fn a_folder_that_does_not_exist_is_found_before_the_run() {
        let e = OutFile::check(Path::new("/nonexistent/x.npz"), &[], false).unwrap_err();
        assert!(e.to_string().contains("/nonexistent does not exist"), "{e}");
    }
}
