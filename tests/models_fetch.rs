//! `raylab models fetch` against a local HTTP server on 127.0.0.1 (no outside network): good downloads land in
//! the cache verified, a corrupted file, a dropped connection and a stalled server give a clear error and leave
//! nothing behind, even when the fetch is interrupted by a signal; a killed fetch's file is swept by the next.
//! The server handles a fixed number of connections, each with read and write timeouts, then stops.

mod common;

use std::io::{BufRead, BufReader, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::thread::JoinHandle;
use std::time::Duration;

/// How the server answers a request for a file.
#[derive(Clone, Copy)]
enum Mode {
    /// The file as it is.
    Good,
    /// The file with one byte changed.
    Corrupt,
    /// Headers announcing the full length, half the body, then the connection closes.
    Drop,
}

/// Serves files of `dir` for `connections` connections, then returns.
fn serve(dir: PathBuf, mode: Mode, connections: usize) -> (String, JoinHandle<()>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("http://{}", listener.local_addr().unwrap());
    let handle = std::thread::spawn(move || {
        for _ in 0..connections {
            let Ok((stream, _)) = listener.accept() else { return };
            let _ = handle(stream, &dir, mode);
        }
    });
    (url, handle)
}

fn handle(mut stream: TcpStream, dir: &Path, mode: Mode) -> std::io::Result<()> {
    stream.set_read_timeout(Some(Duration::from_secs(10)))?;
    stream.set_write_timeout(Some(Duration::from_secs(10)))?;
    let mut reader = BufReader::new(stream.try_clone()?);
    let mut request = String::new();
    reader.read_line(&mut request)?;
    loop {
        let mut line = String::new();
        if reader.read_line(&mut line)? == 0 || line == "\r\n" || line == "\n" {
            break;
        }
    }
    let name = request.split_whitespace().nth(1).unwrap_or("/").trim_start_matches('/').to_string();
    let Ok(mut body) = std::fs::read(dir.join(&name)) else {
        return stream.write_all(b"HTTP/1.1 404 Not Found\r\nContent-Length: 0\r\nConnection: close\r\n\r\n");
    };
    if let Mode::Corrupt = mode {
        let mid = body.len() / 2;
        body[mid] ^= 0x55;
    }
    write!(stream, "HTTP/1.1 200 OK\r\nContent-Length: {}\r\nConnection: close\r\n\r\n", body.len())?;
    match mode {
        Mode::Drop => stream.write_all(&body[..body.len() / 2])?,
        _ => stream.write_all(&body)?,
    }
    stream.flush()?;
    // Dropping the stream closes the connection (mid-body for Mode::Drop).
    Ok(())
}

fn fetch(url: &str, cache: &Path, which: &str) -> Output {
    Command::new(env!("CARGO_BIN_EXE_raylab"))
        .args(["models", "fetch", which])
        .env("RAYLAB_MODELS_URL", url)
        .env("RAYLAB_CACHE", cache)
        .output()
        .unwrap()
}

fn list(cache: &Path) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_raylab"))
        .args(["models", "list"])
        .env("RAYLAB_CACHE", cache)
        .env_remove("RAYLAB_MODELS")
        .output()
        .unwrap();
    assert!(out.status.success());
    String::from_utf8(out.stdout).unwrap()
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|r| r.map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect())
        .unwrap_or_default();
    v.sort();
    v
}

#[test]
fn fetch_all_then_already_present() {
    let Some(data) = common::data_dir() else { return };
    let cache = tempfile::tempdir().unwrap();
    let (url, server) = serve(data.join("models"), Mode::Good, 3);
    let out = fetch(&url, cache.path(), "all");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(stdout.matches("downloaded").count(), 3, "{stdout}");
    server.join().unwrap();
    assert_eq!(entries(cache.path()), ["armadillo.obj", "bunny.obj", "igea.ply"]);
    let l = list(cache.path());
    assert_eq!(l.matches("SHA-256 verified").count(), 3, "{l}");
    // Present and verified: no connection is made (the server is gone).
    let out = fetch("http://127.0.0.1:9", cache.path(), "bunny");
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("already present"));
}

#[test]
fn corrupted_download_is_refused_and_nothing_is_left() {
    let Some(data) = common::data_dir() else { return };
    let cache = tempfile::tempdir().unwrap();
    let (url, server) = serve(data.join("models"), Mode::Corrupt, 1);
    let out = fetch(&url, cache.path(), "bunny");
    server.join().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("checksum mismatch for bunny") && stderr.contains("nothing was saved"), "{stderr}");
    assert!(entries(cache.path()).is_empty(), "{:?}", entries(cache.path()));
    assert!(list(cache.path()).contains("missing"));
}

#[test]
fn dropped_connection_is_an_error_and_nothing_is_left() {
    let Some(data) = common::data_dir() else { return };
    let cache = tempfile::tempdir().unwrap();
    let (url, server) = serve(data.join("models"), Mode::Drop, 1);
    let out = fetch(&url, cache.path(), "igea");
    server.join().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("cannot download igea") || stderr.contains("checksum mismatch"), "{stderr}");
    assert!(entries(cache.path()).is_empty(), "{:?}", entries(cache.path()));
}

#[test]
fn missing_file_on_the_server_is_an_error() {
    let empty = tempfile::tempdir().unwrap();
    let cache = tempfile::tempdir().unwrap();
    let (url, server) = serve(empty.path().to_path_buf(), Mode::Good, 1);
    let out = fetch(&url, cache.path(), "armadillo");
    server.join().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr.contains("404"), "{stderr}");
    assert!(entries(cache.path()).is_empty());
}

#[test]
fn unknown_model_is_a_usage_error() {
    let cache = tempfile::tempdir().unwrap();
    let out = fetch("http://127.0.0.1:9", cache.path(), "teapot");
    assert_eq!(out.status.code(), Some(2));
}

/// How a stalling server behaves once it has read the request.
#[derive(Clone, Copy)]
enum Stall {
    /// Sends nothing.
    Silent,
    /// Sends the headers and half the body, then nothing.
    MidBody,
}

/// A server that accepts one connection and stalls; it holds the connection until the client goes away (or
/// 60 s pass), then stops.
fn stalling(how: Stall) -> (String, JoinHandle<()>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("http://{}", listener.local_addr().unwrap());
    let handle = std::thread::spawn(move || {
        let Ok((mut stream, _)) = listener.accept() else { return };
        let _ = stream.set_read_timeout(Some(Duration::from_secs(60)));
        let mut reader = BufReader::new(stream.try_clone().unwrap());
        loop {
            let mut line = String::new();
            if reader.read_line(&mut line).unwrap_or(0) == 0 || line == "\r\n" {
                break;
            }
        }
        if let Stall::MidBody = how {
            let _ = stream.write_all(b"HTTP/1.1 200 OK\r\nContent-Length: 2000\r\nConnection: close\r\n\r\n");
            let _ = stream.write_all(&[7u8; 1000]);
            let _ = stream.flush();
        }
        // Wait for the client to close (a read returns 0) or the time to run out.
        let mut buf = [0u8; 64];
        let _ = std::io::Read::read(&mut stream, &mut buf);
    });
    (url, handle)
}

fn fetch_cmd(url: &str, cache: &Path, idle: &str) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_raylab"));
    c.args(["models", "fetch", "bunny"])
        .env("RAYLAB_MODELS_URL", url)
        .env("RAYLAB_CACHE", cache)
        .env("RAYLAB_IDLE_TIMEOUT", idle);
    c
}

fn part_files(dir: &Path) -> Vec<String> {
    entries(dir).into_iter().filter(|n| n.ends_with(".part")).collect()
}

#[test]
fn a_stalled_server_is_given_up_on_after_the_idle_timeout() {
    for how in [Stall::Silent, Stall::MidBody] {
        let cache = tempfile::tempdir().unwrap();
        let (url, server) = stalling(how);
        let t = std::time::Instant::now();
        let out = fetch_cmd(&url, cache.path(), "1").output().unwrap();
        let secs = t.elapsed().as_secs_f64();
        server.join().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{stderr}");
        assert!(stderr.contains("the server sent nothing for 1 s"), "{stderr}");
        assert!(secs < 30.0, "took {secs} s");
        assert!(entries(cache.path()).is_empty(), "{:?}", entries(cache.path()));
    }
    // The timeouts are options too, checked before any connection.
    let cache = tempfile::tempdir().unwrap();
    for bad in [["--connect-timeout", "0"], ["--idle-timeout", "x"], ["--timeout", "1e9"]] {
        let out = fetch_cmd("http://127.0.0.1:9", cache.path(), "1").args(bad).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{bad:?}: {}", String::from_utf8_lossy(&out.stderr));
    }
}

/// Starts a fetch from a server stalling mid-body and waits until its temporary file is in the cache.
fn fetch_until_partial(cache: &Path) -> (std::process::Child, JoinHandle<()>) {
    let (url, server) = stalling(Stall::MidBody);
    let child = fetch_cmd(&url, cache, "60").stderr(std::process::Stdio::null()).spawn().unwrap();
    let t = std::time::Instant::now();
    while part_files(cache).is_empty() {
        assert!(t.elapsed() < Duration::from_secs(30), "no temporary file appeared");
        std::thread::sleep(Duration::from_millis(10));
    }
    (child, server)
}

#[test]
fn signals_remove_the_temporary_file_and_a_kill_leaves_one_that_the_next_fetch_sweeps() {
    use std::os::unix::process::ExitStatusExt;
    for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        let cache = tempfile::tempdir().unwrap();
        let (mut child, server) = fetch_until_partial(cache.path());
        // SAFETY: signalling our own child.
        unsafe { libc::kill(child.id() as libc::pid_t, sig) };
        let status = child.wait().unwrap();
        server.join().unwrap();
        assert_eq!(status.signal(), Some(sig), "{status:?}");
        assert!(entries(cache.path()).is_empty(), "signal {sig}: {:?}", entries(cache.path()));
    }
    // SIGKILL cannot be caught: the temporary file stays...
    let cache = tempfile::tempdir().unwrap();
    let (mut child, server) = fetch_until_partial(cache.path());
    child.kill().unwrap();
    child.wait().unwrap();
    server.join().unwrap();
    let left = part_files(cache.path());
    assert_eq!(left.len(), 1, "{left:?}");
    // ...until the next fetch into that folder sweeps it (this one times out, leaving nothing either).
    let (url, server) = stalling(Stall::MidBody);
    let out = fetch_cmd(&url, cache.path(), "1").output().unwrap();
    server.join().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(entries(cache.path()).is_empty(), "{:?}", entries(cache.path()));
}
