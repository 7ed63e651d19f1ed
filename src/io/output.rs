//! Output files that appear whole or not at all.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::Error;

/// Where an [`OutputFile`]'s bytes go.
#[derive(Debug)]
enum Sink {
    /// `-`.
    Stdout(std::io::Stdout),
    /// A device or a pipe (`/dev/null`, a FIFO), written in place.
    Device(std::fs::File),
    /// A temporary file beside the target, renamed over it by
    /// [`OutputFile::finish`].
    Staged {
        file: std::fs::File,
        temporary: PathBuf,
        target: PathBuf,
    },
}

impl Write for Sink {
    fn write(&mut self, bytes: &[u8]) -> std::io::Result<usize> {
        match self {
            Sink::Stdout(out) => out.write(bytes),
            Sink::Device(file) | Sink::Staged { file, .. } => file.write(bytes),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match self {
            Sink::Stdout(out) => out.flush(),
            Sink::Device(file) | Sink::Staged { file, .. } => file.flush(),
        }
    }
}

/// An output being written, buffered. `-` is standard output and a path
/// that names something other than a regular file (a device such as
/// `/dev/null`, a pipe) is written directly; anything else is written to a
/// temporary file beside it (`.NAME.PID-K.partial`) that
/// [`persist`] renames into place, so that a failure or an early drop
/// leaves the user's file as it was. A symbolic link is followed: its
/// target is replaced, not the link. An existing file keeps its
/// permissions, and a read-only one is refused.
///
/// ```
/// use gputess::io::{persist, OutputFile};
/// use std::io::Write;
/// let dir = std::env::temp_dir().join(format!("gputess-output-doc-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// let path = dir.join("a.txt");
/// let mut out = OutputFile::create(&path)?;
/// out.write_all(b"one").unwrap();
/// assert!(!path.exists(), "nothing appears before persist");
/// persist(vec![out.finish()?])?;
/// assert_eq!(std::fs::read(&path).unwrap(), b"one");
/// # std::fs::remove_dir_all(&dir).unwrap();
/// # Ok::<(), gputess::Error>(())
/// ```
#[derive(Debug)]
pub struct OutputFile {
    /// `None` only between [`OutputFile::finish`] taking it and the drop.
    sink: Option<std::io::BufWriter<Sink>>,
    shown: String,
}

/// Where `path` leads when it is a symbolic link whose target does not
/// exist yet (`canonicalize` refuses such a link): the target, so that the
/// output is created there and the link kept, as a shell's `>` does.
/// Anything else is `path` itself; a chain of more than 40 links (a loop)
/// is an error, as it is for the shell.
fn link_target(path: &Path) -> std::io::Result<PathBuf> {
    let mut at = path.to_path_buf();
    for _ in 0..40 {
        let is_link = std::fs::symlink_metadata(&at).is_ok_and(|m| m.file_type().is_symlink());
        if !is_link {
            return Ok(at);
        }
        let next = std::fs::read_link(&at)?;
        // A relative target is relative to the link's folder.
        at = match at.parent() {
            Some(folder) => folder.join(next),
            None => next,
        };
    }
    Err(std::io::Error::other(
        "too many levels of symbolic links; not replaced",
    ))
}

/// An [`OutputFile`] written in full, waiting for [`persist`].
#[derive(Debug)]
pub struct Finished {
    staged: Option<(PathBuf, PathBuf)>,
}

impl OutputFile {
    /// Opens the output named `path`.
    ///
    /// # Errors
    /// [`Error::Io`] naming the path when it is read-only or its temporary
    /// file cannot be created.
    pub fn create(path: &Path) -> Result<Self, Error> {
        let shown = path.display().to_string();
        let fail = |e: std::io::Error| Error::io(&shown, e);
        let sink = if path == Path::new("-") {
            Sink::Stdout(std::io::stdout())
        } else {
            let target = match std::fs::canonicalize(path) {
                Ok(target) => target,
                Err(_) => link_target(path).map_err(fail)?,
            };
            let existing = std::fs::metadata(&target).ok();
            match existing {
                // Refused now: found only at the rename, after a sibling
                // output had replaced the user's file.
                Some(m) if m.is_dir() => {
                    return Err(fail(std::io::Error::new(
                        std::io::ErrorKind::IsADirectory,
                        "is a directory",
                    )))
                }
                Some(m) if !m.is_file() => Sink::Device(
                    std::fs::OpenOptions::new()
                        .write(true)
                        .open(&target)
                        .map_err(fail)?,
                ),
                _ => {
                    let existing = existing.filter(std::fs::Metadata::is_file);
                    if existing
                        .as_ref()
                        .is_some_and(|m| m.permissions().readonly())
                    {
                        return Err(fail(std::io::Error::new(
                            std::io::ErrorKind::PermissionDenied,
                            "the file is read-only; not replaced",
                        )));
                    }
                    let (temporary, file) = create_temporary(&target).map_err(fail)?;
                    if let Some(m) = &existing {
                        if let Err(e) = file.set_permissions(m.permissions()) {
                            let _ = std::fs::remove_file(&temporary);
                            return Err(fail(e));
                        }
                    }
                    Sink::Staged {
                        file,
                        temporary,
                        target,
                    }
                }
            }
        };
        Ok(OutputFile {
            sink: Some(std::io::BufWriter::with_capacity(1 << 20, sink)),
            shown,
        })
    }

    /// The path as the user gave it, for messages.
    #[must_use]
    pub fn shown(&self) -> &str {
        &self.shown
    }

    /// Flushes everything written (and syncs a staged file's data), ready
    /// for [`persist`].
    ///
    /// # Errors
    /// [`Error::Io`] naming the path; the temporary file is removed.
    pub fn finish(mut self) -> Result<Finished, Error> {
        let Some(sink) = self.sink.take() else {
            return Ok(Finished { staged: None });
        };
        let shown = std::mem::take(&mut self.shown);
        let sink = match sink.into_inner() {
            Ok(sink) => sink,
            Err(e) => {
                let (error, writer) = e.into_parts();
                if let (Sink::Staged { temporary, .. }, _) = writer.into_parts() {
                    let _ = std::fs::remove_file(temporary);
                }
                return Err(Error::io(&shown, error));
            }
        };
        match sink {
            Sink::Stdout(_) | Sink::Device(_) => Ok(Finished { staged: None }),
            Sink::Staged {
                file,
                temporary,
                target,
            } => {
                let staged = Finished {
                    staged: Some((temporary, target)),
                };
                // A failed sync drops `staged`, which removes the file.
                file.sync_data().map_err(|e| Error::io(&shown, e))?;
                Ok(staged)
            }
        }
    }
}

impl Write for OutputFile {
    fn write(&mut self, bytes: &[u8]) -> std::io::Result<usize> {
        match &mut self.sink {
            Some(sink) => sink.write(bytes),
            None => Ok(0),
        }
    }

    fn write_all(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        match &mut self.sink {
            Some(sink) => sink.write_all(bytes),
            None => Err(std::io::ErrorKind::WriteZero.into()),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match &mut self.sink {
            Some(sink) => sink.flush(),
            None => Ok(()),
        }
    }
}

impl Drop for OutputFile {
    fn drop(&mut self) {
        if let Some(sink) = self.sink.take() {
            // Not finished: an error or an early return; nothing appears.
            // `into_parts` drops the buffered bytes instead of flushing them.
            if let (Sink::Staged { temporary, .. }, _) = sink.into_parts() {
                let _ = std::fs::remove_file(temporary);
            }
        }
    }
}

impl Drop for Finished {
    fn drop(&mut self) {
        if let Some((temporary, _)) = self.staged.take() {
            let _ = std::fs::remove_file(temporary);
        }
    }
}

/// Renames every finished output into place: all of them or, when one
/// rename fails, none. With several outputs, each existing file is first
/// moved aside (`.NAME.PID-K.backup` beside it) and put back if a later
/// rename fails, so that a failure leaves the user's files as they were.
///
/// # Errors
/// [`Error::Io`] naming the target that could not be replaced.
pub fn persist(finished: Vec<Finished>) -> Result<(), Error> {
    let mut finished = finished;
    let several = finished.iter().filter(|f| f.staged.is_some()).count() > 1;
    // (target, its backup if it existed) of every output in place.
    let mut placed: Vec<(PathBuf, Option<PathBuf>)> = Vec::with_capacity(finished.len());
    let undo = |placed: &[(PathBuf, Option<PathBuf>)]| {
        for (target, backup) in placed.iter().rev() {
            match backup {
                Some(backup) => {
                    let _ = std::fs::rename(backup, target);
                }
                None => {
                    let _ = std::fs::remove_file(target);
                }
            }
        }
    };
    for output in &mut finished {
        let Some((temporary, target)) = output.staged.take() else {
            continue;
        };
        let mut backup = None;
        if several && std::fs::metadata(&target).is_ok_and(|m| m.is_file()) {
            let aside = backup_path(&target);
            if let Err(e) = std::fs::rename(&target, &aside) {
                let _ = std::fs::remove_file(&temporary);
                undo(&placed);
                return Err(Error::io(target.display(), e));
            }
            backup = Some(aside);
        }
        if let Err(e) = std::fs::rename(&temporary, &target) {
            let _ = std::fs::remove_file(&temporary);
            if let Some(aside) = &backup {
                let _ = std::fs::rename(aside, &target);
            }
            undo(&placed);
            // The rest are removed as `finished` drops.
            return Err(Error::io(target.display(), e));
        }
        placed.push((target, backup));
    }
    for (_, backup) in placed {
        if let Some(backup) = backup {
            let _ = std::fs::remove_file(backup);
        }
    }
    Ok(())
}

/// A free name beside `target` for the file it replaces.
fn backup_path(target: &Path) -> PathBuf {
    let name = target
        .file_name()
        .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
    let mut k = 0u32;
    loop {
        let path = target.with_file_name(format!(".{name}.{}-{k}.backup", std::process::id()));
        if std::fs::symlink_metadata(&path).is_err() || k > 1000 {
            return path;
        }
        k += 1;
    }
}

/// Writes each `(path, contents)` as an [`OutputFile`], and persists them
/// only when every one was written in full: all files or none.
///
/// ```
/// use gputess::io::write_outputs;
/// use std::io::Write;
/// let dir = std::env::temp_dir().join(format!("gputess-doc-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// let (a, b) = (dir.join("a.txt"), dir.join("b.txt"));
/// write_outputs(&mut [
///     (a.as_path(), &mut |w: &mut dyn Write| w.write_all(b"one") as std::io::Result<()>),
///     (b.as_path(), &mut |w: &mut dyn Write| w.write_all(b"two")),
/// ])?;
/// assert_eq!(std::fs::read(&b).unwrap(), b"two");
/// # std::fs::remove_dir_all(&dir).unwrap();
/// # Ok::<(), gputess::Error>(())
/// ```
///
/// # Errors
/// [`Error::Io`] naming the path that failed.
pub fn write_outputs(outputs: &mut [(&Path, &mut WriteContents<'_>)]) -> Result<(), Error> {
    let mut finished = Vec::with_capacity(outputs.len());
    for (path, contents) in outputs.iter_mut() {
        let mut out = OutputFile::create(path)?;
        contents(&mut out).map_err(|e| Error::io(path.display(), e))?;
        finished.push(out.finish()?);
    }
    persist(finished)
}

/// A new file beside `target`, named `.NAME.PID-K.partial` with the first
/// `K` not taken, so that it never replaces a file of the user's nor
/// another run's.
fn create_temporary(target: &Path) -> std::io::Result<(PathBuf, std::fs::File)> {
    let name = target
        .file_name()
        .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
    let mut k = 0;
    loop {
        let temporary =
            target.with_file_name(format!(".{name}.{}-{k}.partial", std::process::id()));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temporary)
        {
            Ok(file) => return Ok((temporary, file)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && k < 1000 => k += 1,
            Err(e) => return Err(e),
        }
    }
}

/// Writes one output's contents to the stream it is given.
pub type WriteContents<'a> = dyn FnMut(&mut dyn Write) -> std::io::Result<()> + 'a;

#[cfg(test)]
mod tests {
    use super::*;

    /// When the second rename fails, the first output's old file is put
    /// back and no temporary or backup file remains.
    #[test]
    fn a_failed_rename_puts_the_old_files_back() {
        let dir = std::env::temp_dir().join(format!("gputess-persist-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (a, b) = (dir.join("a.npy"), dir.join("b.npy"));
        std::fs::write(&a, b"old a").unwrap();
        let mut first = OutputFile::create(&a).unwrap();
        first.write_all(b"new a").unwrap();
        let mut second = OutputFile::create(&b).unwrap();
        second.write_all(b"new b").unwrap();
        let finished = vec![first.finish().unwrap(), second.finish().unwrap()];
        // A non-empty directory appears where the second output goes.
        std::fs::create_dir(&b).unwrap();
        std::fs::write(b.join("inside"), b"x").unwrap();
        let error = persist(finished).unwrap_err().to_string();
        assert!(error.contains("b.npy"), "{error}");
        assert_eq!(std::fs::read(&a).unwrap(), b"old a");
        let mut left: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        left.sort();
        assert_eq!(left, ["a.npy", "b.npy"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn several_outputs_replace_existing_files_together() {
        let dir = std::env::temp_dir().join(format!("gputess-persist-ok-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (a, b) = (dir.join("a.txt"), dir.join("b.txt"));
        std::fs::write(&a, b"old a").unwrap();
        std::fs::write(&b, b"old b").unwrap();
        let mut outputs = Vec::new();
        for (path, text) in [(&a, b"new a"), (&b, b"new b")] {
            let mut out = OutputFile::create(path).unwrap();
            out.write_all(text).unwrap();
            outputs.push(out.finish().unwrap());
        }
        persist(outputs).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"new a");
        assert_eq!(std::fs::read(&b).unwrap(), b"new b");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 2);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
