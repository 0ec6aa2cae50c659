//! Output paths, checked before any work: a render or a benchmark that would fail to write its results, or
//! overwrite its own input, is refused at once (exit status 2) rather than after minutes of work.
//!
//! Each output file must be a new or regular file (not a folder, device, pipe or socket), in a folder that
//! exists, is a folder, is writable (checked by creating and removing a temporary file of raylab's naming
//! there) and is not on a kernel file system such as `/proc` or `/sys`. The outputs must be distinct from
//! each other and from every input file (by path, and by identity for existing files, so a hard link or a
//! symlinked input is caught too).

use raylab::text::quote;
use std::path::{Path, PathBuf};

/// The folder a file goes into (`.` for a bare file name).
fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

fn show(p: &Path) -> String {
    quote(&p.to_string_lossy())
}

/// The directory entry a path names: its folder, resolved, and its file name. Two paths with the same entry
/// are the same file for a writer that renames over it.
fn entry_of(path: &Path) -> Option<(PathBuf, std::ffi::OsString)> {
    let name = path.file_name()?.to_os_string();
    let dir = folder_of(path).canonicalize().ok()?;
    Some((dir, name))
}

/// (device, inode) of an existing file, following links.
fn identity(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

/// True when `dir` is on a kernel file system (procfs, sysfs and the like), where nothing can be saved.
fn on_kernel_fs(dir: &Path) -> bool {
    if dir.starts_with("/proc") || dir.starts_with("/sys") {
        return true;
    }
    use std::os::unix::ffi::OsStrExt;
    let Ok(c) = std::ffi::CString::new(dir.as_os_str().as_bytes()) else { return false };
    // SAFETY: statfs fills the zeroed struct for a valid NUL-terminated path.
    let mut st: libc::statfs = unsafe { std::mem::zeroed() };
    if unsafe { libc::statfs(c.as_ptr(), &mut st) } != 0 {
        return false;
    }
    // procfs, sysfs, debugfs, tracefs, securityfs, cgroup, cgroup2, bpf (linux/magic.h).
    const KERNEL: [i64; 8] =
        [0x9fa0, 0x6265_6572, 0x6462_6720, 0x7472_6163, 0x7363_6673, 0x0027_e0eb, 0x6367_7270, 0xcafe_4a11];
    KERNEL.contains(&(st.f_type as i64))
}

/// Checks that the folder `dir` can take new files: it exists, is a folder, is writable, and is not on a kernel
/// file system. `what` names the output in messages.
fn check_folder(what: &str, dir: &Path) -> Result<(), String> {
    let meta = std::fs::metadata(dir).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => format!("{what}: folder {} does not exist", show(dir)),
        _ => format!("{what}: folder {}: {e}", show(dir)),
    })?;
    if !meta.is_dir() {
        return Err(format!("{what}: {} is not a folder", show(dir)));
    }
    let resolved = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
    if on_kernel_fs(&resolved) {
        return Err(format!("{what}: folder {} is on a kernel file system (such as /proc), not a disk", show(dir)));
    }
    // The real test of writability: create a temporary file there (and remove it at once).
    raylab::atomic::PartFile::create_in(dir)
        .map(drop)
        .map_err(|e| format!("{what}: cannot write into folder {}: {e}", show(dir)))
}

/// Checks the output files `outputs` (each with the option that names it, such as `-o` or `--stats-json`)
/// against each other and against the input files `inputs`, before any work (see the module documentation).
pub fn check_outputs(outputs: &[(&str, &Path)], inputs: &[&Path]) -> Result<(), String> {
    let input_entries: Vec<_> = inputs.iter().filter_map(|p| entry_of(p)).collect();
    let input_ids: Vec<_> = inputs.iter().filter_map(|p| identity(p)).collect();
    let mut seen: Vec<(&str, (PathBuf, std::ffi::OsString))> = Vec::new();
    for &(option, path) in outputs {
        let what = format!("{option} {}", show(path));
        if path.as_os_str().is_empty()
            || path.file_name().is_none()
            || path.as_os_str().to_string_lossy().ends_with('/')
        {
            return Err(format!("{what}: names a folder; give a file name"));
        }
        check_folder(&what, folder_of(path))?;
        if let Ok(m) = std::fs::metadata(path) {
            if m.is_dir() {
                return Err(format!("{what}: is a folder, not a file"));
            }
            if !m.is_file() {
                return Err(format!("{what}: is not a regular file (a device, pipe or socket)"));
            }
        }
        let Some(entry) = entry_of(path) else {
            return Err(format!("{what}: cannot resolve its folder"));
        };
        if input_entries.contains(&entry) || identity(path).is_some_and(|id| input_ids.contains(&id)) {
            return Err(format!("{what}: is an input of this run and would be overwritten"));
        }
        if let Some((other, _)) = seen.iter().find(|(_, e)| *e == entry) {
            return Err(format!("{what}: is also the output of {other}; give each output its own file"));
        }
        seen.push((option, entry));
    }
    Ok(())
}

/// Checks an output folder (such as `--charts DIR`, created if missing): it is a folder, or does not exist and
/// its parent can take it; and where files are written, they can be.
pub fn check_output_folder(option: &str, dir: &Path) -> Result<(), String> {
    let what = format!("{option} {}", show(dir));
    match std::fs::metadata(dir) {
        Ok(m) if !m.is_dir() => Err(format!("{what}: exists and is not a folder")),
        Ok(_) => check_folder(&what, dir),
        Err(_) => {
            let parent = dir.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
            check_folder(&what, parent)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clashes_and_bad_folders_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let scene = d.join("scene.xml");
        std::fs::write(&scene, "<scene/>").unwrap();
        let img = d.join("out.png");
        assert!(check_outputs(&[("-o", &img), ("--stats-json", &d.join("s.json"))], &[&scene]).is_ok());
        let e = check_outputs(&[("-o", &img), ("--stats-json", &scene)], &[&scene]).unwrap_err();
        assert!(e.contains("--stats-json") && e.contains("input"), "{e}");
        let e = check_outputs(&[("-o", &img), ("--stats-json", &d.join(".").join("out.png"))], &[]).unwrap_err();
        assert!(e.contains("also the output of -o"), "{e}");
        let link = d.join("link.png");
        std::os::unix::fs::symlink(&scene, &link).unwrap();
        // Renaming over the link would replace only the link, but a hard link would lose the input's name: both
        // point at the input's identity, and both are refused.
        let hard = d.join("hard.png");
        std::fs::hard_link(&scene, &hard).unwrap();
        assert!(check_outputs(&[("-o", &hard)], &[&scene]).unwrap_err().contains("input"));
        assert!(check_outputs(&[("-o", &link)], &[&scene]).unwrap_err().contains("input"));
        let e = check_outputs(&[("-o", &scene.join("x.png"))], &[]).unwrap_err();
        assert!(e.contains("not a folder"), "{e}");
        let e = check_outputs(&[("-o", Path::new("/proc/x.png"))], &[]).unwrap_err();
        assert!(e.contains("kernel file system"), "{e}");
        let e = check_outputs(&[("-o", Path::new("/dev/null"))], &[]).unwrap_err();
        assert!(e.contains("not a regular file"), "{e}");
        let e = check_outputs(&[("-o", d)], &[]).unwrap_err();
        assert!(e.contains("folder"), "{e}");
        assert!(check_output_folder("--charts", &d.join("new")).is_ok());
        assert!(check_output_folder("--charts", &scene).unwrap_err().contains("not a folder"));
        // Nothing is left behind by the probes.
        let names: Vec<_> = std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names.len(), 3, "{names:?}");
    }
}
