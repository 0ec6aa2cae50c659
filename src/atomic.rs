//! Atomic file writes, and the temporary files they go through.
//!
//! A file is written into a temporary file of raylab's own naming in the target's folder,
//! `.raylab-<pid>-<random>.part`, flushed to disk, then renamed over the target, so a reader never sees a
//! half-written file and an interrupted run never leaves a truncated one. What could still be left behind is
//! the temporary file itself; three things keep folders clean of them:
//! - a [`PartFile`] is removed when dropped (an error, a panic that unwinds);
//! - once [`install_signal_cleanup`] has run (the `raylab` binary does it first thing), SIGINT, SIGTERM and
//!   SIGHUP remove every temporary file still open before the process dies of the signal;
//! - SIGKILL or a power cut cannot be caught, so creating a temporary file in a folder first sweeps that folder
//!   (once per process) of stale ones: files of this exact naming whose process is gone (no process with that
//!   id on this machine) and which nobody holds locked (each writer holds an advisory lock on its temporary
//!   file while it exists, which also protects files of live writers on other machines sharing the folder).

use std::collections::HashSet;
use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Start of the names of raylab's temporary files.
pub const PREFIX: &str = ".raylab-";

/// End of the names of raylab's temporary files.
pub const SUFFIX: &str = ".part";

/// The temporary files open now, and the folders already swept. Creating, renaming and removing a temporary
/// file happen under this lock, so the signal cleanup (which takes it and never gives it back) sees every file
/// that exists and no new one appears after it.
static STATE: Mutex<State> = Mutex::new(State { open: Vec::new(), swept: None });

struct State {
    open: Vec<PathBuf>,
    swept: Option<HashSet<PathBuf>>,
}

fn state() -> std::sync::MutexGuard<'static, State> {
    // A panic while holding the lock leaves the lists intact (every change is a single push or remove).
    STATE.lock().unwrap_or_else(|e| e.into_inner())
}

/// The folder a file goes into (`.` for a bare file name).
fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// A temporary file of raylab's naming (see the module documentation), locked while it exists, removed on
/// drop or on a signal, renamed over its target by [`PartFile::persist`].
#[derive(Debug)]
pub struct PartFile {
    inner: Option<tempfile::NamedTempFile>,
}

impl PartFile {
    /// Creates a temporary file in `dir`, after sweeping `dir` of stale ones (the first time in this process).
    pub fn create_in(dir: &Path) -> io::Result<Self> {
        let first_visit = {
            let mut s = state();
            let swept = s.swept.get_or_insert_with(HashSet::new);
            swept.insert(dir.to_path_buf())
        };
        if first_visit {
            sweep_stale(dir);
        }
        let mut s = state();
        let tmp = tempfile::Builder::new()
            .prefix(&format!("{PREFIX}{}-", std::process::id()))
            .suffix(SUFFIX)
            .tempfile_in(dir)?;
        // The lock tells sweepers in other processes that this file is in use. Where the file system has no
        // locks, the process id in the name still protects it on this machine.
        let _ = try_lock(tmp.as_file());
        s.open.push(tmp.path().to_path_buf());
        Ok(Self { inner: Some(tmp) })
    }

    fn tmp(&self) -> &tempfile::NamedTempFile {
        self.inner.as_ref().expect("a PartFile is only emptied by persist or drop")
    }

    /// The temporary file's path.
    pub fn path(&self) -> &Path {
        self.tmp().path()
    }

    /// The open file.
    pub fn as_file(&self) -> &File {
        self.tmp().as_file()
    }

    /// Flushes the data to disk, gives the file ordinary permissions (`rw-r--r--`; temporary files are created
    /// private to the user) and renames it over `dest`.
    pub fn persist(mut self, dest: &Path) -> io::Result<()> {
        let tmp = self.inner.take().expect("a PartFile is only emptied by persist or drop");
        tmp.as_file().sync_all()?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            tmp.as_file().set_permissions(std::fs::Permissions::from_mode(0o644))?;
        }
        let mut s = state();
        let path = tmp.path().to_path_buf();
        let result = tmp.persist(dest).map(|_| ()).map_err(|e| e.error);
        // On failure the temporary file was handed back inside the error and has been dropped (removed).
        s.open.retain(|p| *p != path);
        result
    }
}

impl Write for PartFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.inner.as_mut().expect("a PartFile is only emptied by persist or drop").write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner.as_mut().expect("a PartFile is only emptied by persist or drop").flush()
    }
}

impl Drop for PartFile {
    fn drop(&mut self) {
        if let Some(tmp) = self.inner.take() {
            let mut s = state();
            let path = tmp.path().to_path_buf();
            drop(tmp);
            s.open.retain(|p| *p != path);
        }
    }
}

/// Writes `bytes` to `path` atomically: into a [`PartFile`] in the same folder, flushed to disk, then renamed
/// over the target, so an interrupted run never leaves a half-written file (and never a truncated old one).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut tmp = PartFile::create_in(folder_of(path))?;
    tmp.write_all(bytes)?;
    tmp.persist(path)
}

/// The process id in a name of raylab's temporary-file naming, or `None` for any other name.
pub fn part_file_pid(name: &str) -> Option<u32> {
    let middle = name.strip_prefix(PREFIX)?.strip_suffix(SUFFIX)?;
    let (pid, random) = middle.split_once('-')?;
    let ok = !pid.is_empty()
        && pid.bytes().all(|b| b.is_ascii_digit())
        && !random.is_empty()
        && random.bytes().all(|b| b.is_ascii_alphanumeric());
    if ok { pid.parse().ok() } else { None }
}

/// True when a process with id `pid` exists on this machine (or may: when asking is not permitted).
fn process_exists(pid: u32) -> bool {
    let Ok(pid) = libc::pid_t::try_from(pid) else { return false };
    if pid <= 0 {
        return false;
    }
    // SAFETY: signal 0 only asks whether the process exists; nothing is sent.
    let r = unsafe { libc::kill(pid, 0) };
    r == 0 || io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
}

/// Takes the advisory lock of `f` without waiting; `Ok(false)` when another process holds it.
fn try_lock(f: &File) -> io::Result<bool> {
    use std::os::unix::io::AsRawFd;
    // SAFETY: flock on a file descriptor we own; the lock goes with the descriptor.
    let r = unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    if r == 0 {
        return Ok(true);
    }
    let e = io::Error::last_os_error();
    if e.raw_os_error() == Some(libc::EWOULDBLOCK) { Ok(false) } else { Err(e) }
}

/// Removes from `dir` the stale temporary files of raylab's naming: regular files (never links) whose
/// process is gone and which nobody holds locked. Returns how many were removed; errors (an unreadable
/// folder, a file removed meanwhile) are skipped: sweeping is housekeeping, never a reason to fail a write.
pub fn sweep_stale(dir: &Path) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else { return 0 };
    let own = std::process::id();
    let mut removed = 0;
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name.to_str().and_then(part_file_pid) else { continue };
        if pid == own || process_exists(pid) {
            continue;
        }
        let path = entry.path();
        if !std::fs::symlink_metadata(&path).is_ok_and(|m| m.file_type().is_file()) {
            continue;
        }
        use std::os::unix::fs::OpenOptionsExt;
        let Ok(f) =
            std::fs::OpenOptions::new().read(true).custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK).open(&path)
        else {
            continue;
        };
        if try_lock(&f).unwrap_or(false) && std::fs::remove_file(&path).is_ok() {
            removed += 1;
        }
    }
    removed
}

/// Removes every temporary file this process has open. Called on a terminating signal; afterwards no new one
/// can be created or renamed (the call keeps the lock that creating one needs, until the process ends).
pub fn remove_in_flight() {
    let s = state();
    for p in &s.open {
        let _ = std::fs::remove_file(p);
    }
    // Keep the lock: the process is about to die, and nothing may create or rename a file meanwhile.
    std::mem::forget(s);
}

/// Removes the temporary files still open when SIGINT, SIGTERM or SIGHUP arrives, then lets the signal end the
/// process as it would have (so the exit status still says which signal). Runs a small thread that waits for
/// the signals; call once, early, from a program (a library should not take over a process's signals).
pub fn install_signal_cleanup() -> io::Result<()> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP])?;
    std::thread::Builder::new().name("signal-cleanup".into()).spawn(move || {
        if let Some(sig) = signals.forever().next() {
            remove_in_flight();
            let _ = signal_hook::low_level::emulate_default_handler(sig);
            // Not reached for these signals (their default action ends the process); exit as a shell would.
            std::process::exit(128 + sig);
        }
    })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn naming() {
        assert_eq!(part_file_pid(".raylab-123-AbC9x1.part"), Some(123));
        for bad in [".raylab--abc.part", ".raylab-12.part", ".raylab-12-.part", "raylab-1-a.part", ".raylab-1-a b.part"]
        {
            assert_eq!(part_file_pid(bad), None, "{bad}");
        }
    }

    #[test]
    fn write_persist_and_drop_leave_no_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.txt");
        write_atomic(&target, b"one").unwrap();
        write_atomic(&target, b"two").unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"two");
        drop(PartFile::create_in(dir.path()).unwrap());
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, ["out.txt"]);
        assert!(!state().open.iter().any(|p| p.starts_with(dir.path())));
    }

    #[test]
    fn sweep_removes_only_stale_files_of_our_naming() {
        let dir = tempfile::tempdir().unwrap();
        // A process that has ended: its id names no process now (ids are not reused that quickly).
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let dead = child.id();
        child.wait().unwrap();
        let stale = dir.path().join(format!("{PREFIX}{dead}-abc123{SUFFIX}"));
        let live = dir.path().join(format!("{PREFIX}{}-abc123{SUFFIX}", std::process::id()));
        let other = dir.path().join(format!("{PREFIX}{dead}-abc 123{SUFFIX}"));
        let locked = dir.path().join(format!("{PREFIX}{dead}-locked{SUFFIX}"));
        for p in [&stale, &live, &other, &locked] {
            std::fs::write(p, b"x").unwrap();
        }
        let holder = File::open(&locked).unwrap();
        assert!(try_lock(&holder).unwrap());
        assert_eq!(sweep_stale(dir.path()), 1);
        assert!(!stale.exists() && live.exists() && other.exists() && locked.exists());
    }
}
