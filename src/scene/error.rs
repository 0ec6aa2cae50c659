//! The one error type of the scene and mesh loaders: a message and where in which file it applies.
//!
//! Every failure of a loader names the file and, where it can, the line and column (XML, OBJ, ASCII PLY) or the
//! byte offset (binary PLY), so a user can go straight to the problem.

use std::fmt;
use std::path::{Path, PathBuf};

/// A place inside a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Position {
    /// The file as a whole (it is missing, unreadable, empty, ...).
    Whole,
    /// A 1-based line.
    Line(u32),
    /// A 1-based line and column.
    LineCol(u32, u32),
    /// A 0-based byte offset (binary data).
    Byte(u64),
}

/// A file and a place in it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// The file, as the user or the referring file named it.
    pub file: PathBuf,
    /// Where in the file.
    pub position: Position,
}

impl Location {
    /// A location in `file`.
    pub fn new(file: &Path, position: Position) -> Self {
        Self { file: file.to_path_buf(), position }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let file = self.file.display();
        match self.position {
            Position::Whole => write!(f, "{file}"),
            Position::Line(l) => write!(f, "{file}:{l}"),
            Position::LineCol(l, c) => write!(f, "{file}:{l}:{c}"),
            Position::Byte(b) => write!(f, "{file}: byte offset {b}"),
        }
    }
}

/// Why a scene or mesh could not be loaded (or, as a warning under `--lenient`, what was skipped).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub struct LoadError {
    /// Where, when known (errors about command-line definitions have no file).
    pub location: Option<Location>,
    /// What is wrong, in one sentence.
    pub message: String,
}

impl LoadError {
    /// An error at a place in a file.
    pub fn at(file: &Path, position: Position, message: impl Into<String>) -> Self {
        Self { location: Some(Location::new(file, position)), message: message.into() }
    }

    /// An error about a whole file.
    pub fn file(file: &Path, message: impl Into<String>) -> Self {
        Self::at(file, Position::Whole, message)
    }

    /// An error not tied to a file.
    pub fn general(message: impl Into<String>) -> Self {
        Self { location: None, message: message.into() }
    }
}

impl fmt::Display for LoadError {
    /// `file:line:column: message` on one line, with quoted input capped (see [`crate::text::one_line`]).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let message = crate::text::one_line(&self.message);
        match &self.location {
            Some(l) => write!(f, "{}: {message}", crate::text::escape(&l.to_string())),
            None => write!(f, "{message}"),
        }
    }
}

/// The 1-based line and column of byte `offset` in `text`.
pub fn line_col(text: &[u8], offset: usize) -> (u32, u32) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let col = offset - before.iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1) + 1;
    (line.min(u32::MAX as usize) as u32, col.min(u32::MAX as usize) as u32)
}

/// Reads a whole regular file, refusing anything larger than `limit` bytes and anything that is not a regular
/// file: a device such as `/dev/zero` would be read without end, and opening a named pipe would wait for a
/// writer forever.
pub fn read_file_limited(path: &Path, limit: u64) -> Result<Vec<u8>, LoadError> {
    use std::io::Read;
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        // Opening a pipe without O_NONBLOCK waits for a writer; the type is checked right after.
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    let f = options.open(path).map_err(|e| LoadError::file(path, format!("cannot open: {e}")))?;
    let meta = f.metadata().map_err(|e| LoadError::file(path, format!("cannot read: {e}")))?;
    if meta.is_dir() {
        return Err(LoadError::file(path, "is a folder, not a file"));
    }
    if !meta.is_file() {
        return Err(LoadError::file(path, "is not a regular file (a device, pipe or socket); only files are read"));
    }
    if meta.len() > limit {
        return Err(LoadError::file(path, format!("is {} bytes, over the limit of {limit} bytes", meta.len())));
    }
    let mut buf = Vec::with_capacity(meta.len() as usize);
    f.take(limit + 1).read_to_end(&mut buf).map_err(|e| LoadError::file(path, format!("cannot read: {e}")))?;
    if buf.len() as u64 > limit {
        return Err(LoadError::file(path, format!("is over the limit of {limit} bytes")));
    }
    Ok(buf)
}

/// Largest mesh file the loaders read: 4 GiB (the largest of the report's models is 3.6 MB).
pub const MESH_FILE_LIMIT: u64 = 4 << 30;

/// Largest scene file the loaders read: 64 MiB.
pub const SCENE_FILE_LIMIT: u64 = 64 << 20;
