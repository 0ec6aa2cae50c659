//! The report's three models: where they come from, where they are kept, and how to fetch them.
//!
//! `raylab models fetch` downloads each model from its public address into the cache folder, checks its
//! SHA-256 against the value recorded here, and only then moves it into place (the download goes to a
//! [`crate::atomic::PartFile`] in the same folder, renamed on success and removed on any failure or
//! terminating signal), so the cache never holds a partial or corrupted file. A server that does not answer
//! is given up on: [`Timeouts`] bound connecting, each wait for data, and the whole download. Settings, all
//! from the environment:
//! - `RAYLAB_CACHE`: the cache folder itself; else `$XDG_CACHE_HOME/raylab/models`; else
//!   `$HOME/.cache/raylab/models`;
//! - `RAYLAB_MODELS_URL`: a base address to fetch `<base>/<file>` from instead of the public addresses (a
//!   mirror, or the tests' local server);
//! - `RAYLAB_MODELS`: a folder already holding the models (as `--models DIR`), searched by scene files before
//!   the cache;
//! - `RAYLAB_CONNECT_TIMEOUT`, `RAYLAB_IDLE_TIMEOUT`, `RAYLAB_FETCH_TIMEOUT`: the [`Timeouts`], in seconds.

use crate::atomic::PartFile;
use crate::text::quote;
use sha2::{Digest, Sha256};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// One of the report's models.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Model {
    /// Short name for the command line.
    pub name: &'static str,
    /// File name in the cache (and as scene files name it).
    pub file: &'static str,
    /// Public download address.
    pub url: &'static str,
    /// SHA-256 of the file, lowercase hex.
    pub sha256: &'static str,
    /// Size in bytes.
    pub size: u64,
    /// Vertex count (one sphere each).
    pub vertices: usize,
    /// Triangle count.
    pub triangles: usize,
}

/// The models, in the report's order.
pub const MODELS: &[Model] = &[
    Model {
        name: "bunny",
        file: "bunny.obj",
        url: "https://raw.githubusercontent.com/alecjacobson/common-3d-test-models/master/data/stanford-bunny.obj",
        sha256: "1eb35d1e21ce99e5ce911353b6be278990713448dd9e8f5c9387f9de39b32205",
        size: 2_408_417,
        vertices: 35_947,
        triangles: 69_451,
    },
    Model {
        name: "armadillo",
        file: "armadillo.obj",
        url: "https://raw.githubusercontent.com/Profactor/continuous-remeshing/main/data/armadillo.obj",
        sha256: "fd25edd020bef63a5999073774ef4f0775d6ce96b7b17370e69019585f953508",
        size: 3_562_197,
        vertices: 49_990,
        triangles: 99_976,
    },
    Model {
        name: "igea",
        file: "igea.ply",
        url: "https://raw.githubusercontent.com/alecjacobson/common-3d-test-models/master/data/igea.ply",
        sha256: "75f065f8fefbb468363718a5df39cc73c89e97c2ce3fa8a3b0086a08bb466222",
        size: 3_107_641,
        vertices: 134_345,
        triangles: 268_686,
    },
];

/// Largest download accepted: a server sending more than this for one model is not serving the model.
pub const MAX_DOWNLOAD: u64 = 64 << 20;

/// The network time limits of a fetch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Timeouts {
    /// Connecting: name lookup, TCP and TLS set-up.
    pub connect: Duration,
    /// The longest wait for the server to send anything (the response, or the next bytes of the body).
    pub idle: Duration,
    /// The whole download of one model, connecting included (a server trickling bytes is given up on too).
    pub total: Duration,
}

/// Default [`Timeouts::connect`]: 10 s.
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(10);
/// Default [`Timeouts::idle`]: 30 s.
pub const IDLE_TIMEOUT: Duration = Duration::from_secs(30);
/// Default [`Timeouts::total`]: 10 minutes (the largest model is 3.6 MB).
pub const TOTAL_TIMEOUT: Duration = Duration::from_secs(600);

impl Default for Timeouts {
    fn default() -> Self {
        Self { connect: CONNECT_TIMEOUT, idle: IDLE_TIMEOUT, total: TOTAL_TIMEOUT }
    }
}

/// Parses a timeout in seconds (decimals allowed): more than 0, at most one day.
pub fn parse_timeout(s: &str) -> Result<Duration, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("{} is not a number of seconds", quote(s)))?;
    if !(v > 0.0 && v <= 86_400.0) {
        return Err(format!("{} must be more than 0 and at most 86400 seconds", quote(s)));
    }
    Ok(Duration::from_secs_f64(v))
}

impl Timeouts {
    /// The defaults, changed by `RAYLAB_CONNECT_TIMEOUT`, `RAYLAB_IDLE_TIMEOUT` and `RAYLAB_FETCH_TIMEOUT`
    /// (seconds) where set.
    pub fn from_env() -> Result<Self, String> {
        let mut t = Self::default();
        for (var, slot) in [
            ("RAYLAB_CONNECT_TIMEOUT", &mut t.connect),
            ("RAYLAB_IDLE_TIMEOUT", &mut t.idle),
            ("RAYLAB_FETCH_TIMEOUT", &mut t.total),
        ] {
            if let Some(v) = std::env::var_os(var).filter(|v| !v.is_empty()) {
                let v = v.to_string_lossy();
                *slot = parse_timeout(&v).map_err(|e| format!("{var}: {e}"))?;
            }
        }
        Ok(t)
    }
}

fn secs(d: Duration) -> String {
    let s = d.as_secs_f64();
    if s.fract() == 0.0 { format!("{s:.0} s") } else { format!("{s} s") }
}

/// A ureq failure in words, naming the time limit that ran out.
fn describe(e: &ureq::Error, t: &Timeouts) -> String {
    use ureq::Timeout as T;
    match e {
        ureq::Error::Timeout(T::Connect | T::Resolve) => {
            format!("could not connect within {} (--connect-timeout, RAYLAB_CONNECT_TIMEOUT)", secs(t.connect))
        }
        ureq::Error::Timeout(T::PerRead | T::PerWrite | T::RecvResponse | T::SendRequest) => {
            format!("the server sent nothing for {} (--idle-timeout, RAYLAB_IDLE_TIMEOUT)", secs(t.idle))
        }
        ureq::Error::Timeout(_) => {
            format!("the download took longer than {} (--timeout, RAYLAB_FETCH_TIMEOUT)", secs(t.total))
        }
        other => other.to_string(),
    }
}

/// A failed read of the body in words.
fn describe_io(e: &std::io::Error, t: &Timeouts) -> String {
    if let Some(u) = e.get_ref().and_then(|i| i.downcast_ref::<ureq::Error>()) {
        return describe(u, t);
    }
    if e.kind() == std::io::ErrorKind::TimedOut {
        return format!("the server sent nothing for {} (--idle-timeout, RAYLAB_IDLE_TIMEOUT)", secs(t.idle));
    }
    e.to_string()
}

/// The model named `name`.
pub fn find(name: &str) -> Option<&'static Model> {
    MODELS.iter().find(|m| m.name == name)
}

/// The cache folder (see the module documentation), or `None` when no environment variable gives one.
pub fn cache_dir() -> Option<PathBuf> {
    let var = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty()).map(PathBuf::from);
    if let Some(d) = var("RAYLAB_CACHE") {
        return Some(d);
    }
    if let Some(d) = var("XDG_CACHE_HOME") {
        return Some(d.join("raylab").join("models"));
    }
    var("HOME").map(|h| h.join(".cache").join("raylab").join("models"))
}

/// The folders scene files search for models after their own: `models_dir` (`--models`) or else
/// `RAYLAB_MODELS`, then the cache folder when it exists.
pub fn search_folders(models_dir: Option<&Path>) -> Vec<PathBuf> {
    let mut out = Vec::new();
    match models_dir {
        Some(d) => out.push(d.to_path_buf()),
        None => {
            if let Some(d) = std::env::var_os("RAYLAB_MODELS").filter(|v| !v.is_empty()) {
                out.push(PathBuf::from(d));
            }
        }
    }
    if let Some(c) = cache_dir().filter(|c| c.is_dir()) {
        out.push(c);
    }
    out
}

/// Where model `m` is downloaded from: `<base>/<file>` when a base address is given, else its public address.
pub fn url_of(m: &Model, base: Option<&str>) -> String {
    match base {
        Some(b) => format!("{}/{}", b.trim_end_matches('/'), m.file),
        None => m.url.to_string(),
    }
}

/// Lowercase hex of bytes.
fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// SHA-256 of a file, lowercase hex.
pub fn sha256_file(path: &Path) -> std::io::Result<String> {
    let mut f = std::fs::File::open(path)?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(hex(&h.finalize()))
}

/// What is in a folder for one model.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Presence {
    /// No file.
    Missing,
    /// The file, with its checksum as expected.
    Verified(PathBuf),
    /// A file whose checksum differs (changed, or not the model).
    Mismatch(PathBuf, String),
}

/// Checks model `m` in `dir`.
pub fn presence(m: &Model, dir: &Path) -> Presence {
    let p = dir.join(m.file);
    if !p.is_file() {
        return Presence::Missing;
    }
    match sha256_file(&p) {
        Ok(h) if h == m.sha256 => Presence::Verified(p),
        Ok(h) => Presence::Mismatch(p, h),
        Err(e) => Presence::Mismatch(p, format!("unreadable: {e}")),
    }
}

/// Why a fetch failed.
#[derive(Debug, thiserror::Error)]
pub enum FetchError {
    /// The download failed (connection, HTTP status, dropped connection, too large).
    #[error("cannot download {model} from {url}: {reason}")]
    Download {
        /// Model name.
        model: String,
        /// Address.
        url: String,
        /// What went wrong.
        reason: String,
    },
    /// The file arrived but is not the model.
    #[error(
        "checksum mismatch for {model} from {url}: expected SHA-256 {expected}, got {got} ({bytes} bytes); \
         nothing was saved"
    )]
    Checksum {
        /// Model name.
        model: String,
        /// Address.
        url: String,
        /// Expected hash.
        expected: String,
        /// Hash of what arrived.
        got: String,
        /// Bytes received.
        bytes: u64,
    },
    /// The cache folder cannot be written.
    #[error("cannot write to {path}: {reason}")]
    Io {
        /// Path.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
}

/// What a fetch did.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Fetched {
    /// The verified file was already there.
    AlreadyPresent(PathBuf),
    /// Downloaded and verified: path and size.
    Downloaded(PathBuf, u64),
}

/// Fetches model `m` into `dir` from `url` (see [`url_of`]), unless a verified copy is there.
pub fn fetch(m: &Model, dir: &Path, url: &str, timeouts: &Timeouts) -> Result<Fetched, FetchError> {
    if let Presence::Verified(p) = presence(m, dir) {
        return Ok(Fetched::AlreadyPresent(p));
    }
    let io = |path: &Path, e: std::io::Error| FetchError::Io { path: path.to_path_buf(), reason: e.to_string() };
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let download = |reason: String| FetchError::Download { model: m.name.into(), url: url.into(), reason };

    // rustls needs a process-wide crypto provider for https; installing it twice is harmless. ring is chosen
    // over aws-lc-rs (whose C build takes minutes); rustls marks ring's provider deprecated only because it has
    // no post-quantum key exchange, which fetching public files does not need.
    #[allow(deprecated)]
    let _ = rustls::crypto::ring::default_provider().install_default();
    let agent: ureq::Agent = ureq::Agent::config_builder()
        .timeout_global(Some(timeouts.total))
        .timeout_resolve(Some(timeouts.connect))
        .timeout_connect(Some(timeouts.connect))
        .timeout_per_read(Some(timeouts.idle))
        .timeout_per_write(Some(timeouts.idle))
        .build()
        .into();
    let response = agent.get(url).call().map_err(|e| download(describe(&e, timeouts)))?;
    let mut reader = response.into_body().into_reader();

    let mut tmp = PartFile::create_in(dir).map_err(|e| io(dir, e))?;
    let mut hasher = Sha256::new();
    let mut total: u64 = 0;
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = reader
            .read(&mut buf)
            .map_err(|e| download(format!("connection failed after {total} bytes: {}", describe_io(&e, timeouts))))?;
        if n == 0 {
            break;
        }
        total += n as u64;
        if total > MAX_DOWNLOAD {
            return Err(download(format!("more than {MAX_DOWNLOAD} bytes; not a model file")));
        }
        hasher.update(&buf[..n]);
        tmp.write_all(&buf[..n]).map_err(|e| io(tmp.path(), e))?;
    }
    let got = hex(&hasher.finalize());
    if got != m.sha256 {
        // Dropping `tmp` removes it: nothing is left in the cache.
        return Err(FetchError::Checksum {
            model: m.name.into(),
            url: url.into(),
            expected: m.sha256.into(),
            got,
            bytes: total,
        });
    }
    let dest = dir.join(m.file);
    tmp.persist(&dest).map_err(|e| io(&dest, e))?;
    Ok(Fetched::Downloaded(dest, total))
}
