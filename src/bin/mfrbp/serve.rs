//! The demo: `export-scenes` (NGSIM files -> the page's replay JSON) and `serve` (build the
//! wasm package for the web, export scenes when data exists, serve www/ on localhost).

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Component, Path, PathBuf};
use std::process::Command;

use anyhow::{bail, Context, Result};
use serde::Serialize;

use crate::data::{data_files, read_options, warn_of_report, DataArgs};
use mfrbp::ngsim::{self, read_replays_reported, ReadOptions, Replay};

#[derive(clap::Args)]
pub struct ServeArgs {
    #[command(flatten)]
    data: DataArgs,
    #[arg(long, default_value_t = 8000)]
    port: u16,
    /// Address to listen on (0.0.0.0 to reach it from other machines)
    #[arg(long, default_value = "127.0.0.1")]
    addr: String,
    /// Serve what www/pkg already holds instead of running wasm-pack
    #[arg(long)]
    no_build: bool,
    /// Keep www/scenes as it is instead of exporting from the data directory
    #[arg(long)]
    no_export: bool,
    /// Seconds kept per recording when exporting
    #[arg(long, default_value_t = 120.0)]
    max_seconds: f32,
    /// Where replays are exported to and served from (as /scenes/)
    #[arg(long, default_value = "www/scenes")]
    scenes: PathBuf,
}

/// `mfrbp serve`: build www/pkg, export the replays, serve www/.
pub fn serve(args: ServeArgs) -> Result<()> {
    let ServeArgs { data, port, addr, no_build, no_export, max_seconds, scenes } = args;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let www = root.join("www");
    if !no_build {
        build_web_package(root)?;
    }
    if !no_export {
        let mut files = match data.data.clone().or_else(ngsim::default_data_dir) {
            Some(_) => data_files(&data)?.1,
            None => {
                println!("no NGSIM data (give --data DIR or NGSIM_DIR): the page replays the simulated default scene");
                Vec::new()
            }
        };
        files.extend(default_scenes(root));
        let _ = std::fs::remove_dir_all(&scenes);
        let n = export_scenes(&files, &read_options(&data), &scenes, max_seconds)?;
        println!("exported {n} replays of {} files to {}", files.len(), scenes.display());
    } else {
        println!("replays: {} as it is", scenes.display());
    }
    serve_dir(&www, &scenes, &format!("{addr}:{port}"))
}

/// One line of `index.json`: what the page's scene menu lists.
#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct IndexEntry {
    /// The replay's JSON file, relative to the index.
    path: String,
    name: String,
    location: String,
    simulated: bool,
    frames: u32,
    vehicles: usize,
    mean_vehicles: f64,
}

/// A file name of a replay's name: letters, digits and '-' only.
fn slug(name: &str) -> String {
    let s: String = name.chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_lowercase() } else { '-' }).collect();
    s.split('-').filter(|p| !p.is_empty()).collect::<Vec<_>>().join("-")
}

/// Writes one JSON per recording (its busiest `max_seconds`) and `index.json`: real
/// recordings first, then simulated ones, the busiest first within each.
pub fn export_scenes(files: &[PathBuf], opts: &ReadOptions, out: &Path, max_seconds: f32) -> Result<usize> {
    if !(max_seconds.is_finite() && max_seconds >= 1.0) {
        bail!("--max-seconds must be at least 1, got {max_seconds}");
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let max_frames = Some((max_seconds / mfrbp::units::FRAME_S).round() as u32);
    let mut replays: Vec<Replay> = Vec::new();
    // One unreadable file costs its own replays only.
    for f in files {
        let name = f.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let read = std::fs::read(f).map_err(|e| mfrbp::Error::io(f, e)).and_then(|bytes| read_replays_reported(&bytes, &name, opts, max_frames));
        match read {
            Ok((found, report)) => {
                warn_of_report(f, &report);
                replays.extend(found);
            }
            Err(e) => eprintln!("warning: skipped {}: {e}", f.display()),
        }
    }
    if replays.is_empty() && !files.is_empty() {
        bail!("none of the {} files could be read (the warnings above say why)", files.len());
    }
    // Real recordings first, then simulated ones; the busiest first within each.
    replays.sort_by(|a, b| a.simulated.cmp(&b.simulated).then(b.mean_vehicles().total_cmp(&a.mean_vehicles())));
    let mut index = Vec::new();
    for r in &replays {
        let path = format!("{}.json", slug(&r.name));
        std::fs::write(out.join(&path), serde_json::to_vec(r)?).with_context(|| format!("writing {}", out.join(&path).display()))?;
        index.push(IndexEntry {
            path,
            name: r.name.clone(),
            location: r.location.clone(),
            simulated: r.simulated,
            frames: r.frames,
            vehicles: r.vehicles.len(),
            mean_vehicles: (r.mean_vehicles() * 10.0).round() / 10.0,
        });
    }
    std::fs::write(out.join("index.json"), serde_json::to_vec_pretty(&index)?)?;
    Ok(index.len())
}

/// The committed simulated scenes (`mfrbp simulate`, under 1 MB each): what the page
/// replays on a machine without NGSIM data, after any real recordings.
pub fn default_scenes(root: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(root.join("www/default-scene"))
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.to_string_lossy().ends_with(".csv.gz")).collect())
        .unwrap_or_default();
    files.sort();
    files
}

/// `wasm-pack build --target web` into www/pkg, the package the page imports.
pub fn build_web_package(root: &Path) -> Result<()> {
    let status =
        Command::new("wasm-pack").args(["build", "--release", "--target", "web", "--out-dir", "www/pkg", "--no-default-features"]).current_dir(root).status();
    match status {
        Ok(s) if s.success() => Ok(()),
        Ok(s) => bail!("wasm-pack build failed ({s}); its output above says why"),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            bail!("wasm-pack is not installed: run `bash tests/setup.sh` (installs the wasm32 target, wasm-pack and wasm-bindgen-cli), or pass --no-build")
        }
        Err(e) => bail!("running wasm-pack: {e}"),
    }
}

fn content_type(path: &Path) -> &'static str {
    match path.extension().and_then(|e| e.to_str()).unwrap_or("") {
        "html" => "text/html; charset=utf-8",
        "js" | "mjs" => "text/javascript; charset=utf-8",
        "wasm" => "application/wasm",
        "json" => "application/json",
        "css" => "text/css; charset=utf-8",
        "png" => "image/png",
        "svg" => "image/svg+xml",
        "gz" => "application/gzip",
        "txt" | "csv" | "md" | "ts" => "text/plain; charset=utf-8",
        _ => "application/octet-stream",
    }
}

/// Longest request line and header block read (bytes); past them the request is refused.
const MAX_REQUEST_LINE: u64 = 8 * 1024;
const MAX_HEADERS: u64 = 64 * 1024;
/// A client silent for this long is dropped: each connection holds a thread.
const IDLE: std::time::Duration = std::time::Duration::from_secs(10);
/// Connections served at once; more are answered 503 at once.
const MAX_CONNECTIONS: usize = 2048;

/// The request path percent-decoded (`%2e%2e` is `..`); `None` for bad escapes or text
/// that is not UTF-8.
fn percent_decode(path: &str) -> Option<String> {
    let (bytes, mut out) = (path.as_bytes(), Vec::with_capacity(path.len()));
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = std::str::from_utf8(bytes.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// The file a request path names and the folder it must stay in: under `scenes` for
/// /scenes/..., else under `root`; `None` for anything naming a way out of them (`..`, an
/// absolute path, encoded or not) or a NUL.
fn resolve<'a>(root: &'a Path, scenes: &'a Path, url_path: &str) -> Option<(PathBuf, &'a Path)> {
    let path = percent_decode(url_path.split(['?', '#']).next().unwrap_or("/"))?;
    let rel = Path::new(path.trim_start_matches('/'));
    if path.contains('\0') || rel.components().any(|c| !matches!(c, Component::Normal(_))) {
        return None;
    }
    let (p, base) = match rel.strip_prefix("scenes") {
        Ok(r) => (scenes.join(r), scenes),
        Err(_) => (root.join(rel), root),
    };
    Some((if p.is_dir() { p.join("index.html") } else { p }, base))
}

/// The bytes of `path` if, with every symlink followed, it is still inside `base`.
fn read_inside(path: &Path, base: &Path) -> std::io::Result<Vec<u8>> {
    let (real, base) = (path.canonicalize()?, base.canonicalize()?);
    if !real.starts_with(&base) {
        return Err(std::io::Error::new(std::io::ErrorKind::PermissionDenied, "outside the served folder"));
    }
    std::fs::read(real)
}

/// One line of at most `max` bytes (with its line break; shorter at the end of the input);
/// `None` when it is longer.
fn read_bounded_line(reader: &mut impl BufRead, max: u64) -> std::io::Result<Option<String>> {
    let mut line = Vec::new();
    let n = reader.by_ref().take(max).read_until(b'\n', &mut line)?;
    Ok((line.ends_with(b"\n") || (n as u64) < max).then(|| String::from_utf8_lossy(&line).into_owned()))
}

/// The request's method and target, or the refusal to send: a request line over
/// [`MAX_REQUEST_LINE`] (414) or headers over [`MAX_HEADERS`] (431).
fn read_request(stream: &TcpStream) -> std::io::Result<Result<(String, String), &'static str>> {
    let mut reader = BufReader::new(stream);
    let Some(line) = read_bounded_line(&mut reader, MAX_REQUEST_LINE)? else { return Ok(Err("414 URI Too Long")) };
    // Drain the headers: nothing in them matters to a static server.
    let mut left = MAX_HEADERS;
    loop {
        match read_bounded_line(&mut reader, left)? {
            Some(h) if h.len() > 2 => left -= h.len() as u64,
            Some(_) => break,
            None => return Ok(Err("431 Request Header Fields Too Large")),
        }
    }
    let mut parts = line.split_whitespace();
    Ok(Ok((parts.next().unwrap_or("").to_string(), parts.next().unwrap_or("/").to_string())))
}

fn reply(mut stream: &TcpStream, status: &str, ctype: &str, body: &[u8], head_only: bool) -> std::io::Result<()> {
    write!(stream, "HTTP/1.1 {status}\r\nContent-Type: {ctype}\r\nContent-Length: {}\r\nCache-Control: no-cache\r\nConnection: close\r\n\r\n", body.len())?;
    if !head_only {
        stream.write_all(body)?;
    }
    stream.flush()
}

fn respond(stream: TcpStream, root: &Path, scenes: &Path) -> std::io::Result<()> {
    stream.set_read_timeout(Some(IDLE))?;
    stream.set_write_timeout(Some(IDLE))?;
    let (method, target) = match read_request(&stream)? {
        Ok(request) => request,
        Err(status) => {
            reply(&stream, status, "text/plain", format!("{status}\n").as_bytes(), false)?;
            // Read what the client still sends (up to a bound) before closing, so that it is
            // not reset before it reads the answer.
            stream.shutdown(std::net::Shutdown::Write)?;
            stream.set_read_timeout(Some(std::time::Duration::from_secs(1)))?;
            return std::io::copy(&mut (&stream).take(16 << 20), &mut std::io::sink()).map(drop);
        }
    };
    let found = (method == "GET" || method == "HEAD").then(|| resolve(root, scenes, &target)).flatten().and_then(|(p, base)| match read_inside(&p, base) {
        Ok(body) => Some((body, p)),
        // No scenes exported: an empty list, so the page says how to get data (not a 404).
        Err(_) if p == scenes.join("index.json") => Some((b"[]".to_vec(), p)),
        Err(_) => None,
    });
    let (status, body, ctype) = match found {
        Some((body, p)) => ("200 OK", body, content_type(&p)),
        None if method != "GET" && method != "HEAD" => ("405 Method Not Allowed", b"GET only\n".to_vec(), "text/plain"),
        None => ("404 Not Found", b"not found\n".to_vec(), "text/plain"),
    };
    reply(&stream, status, ctype, &body, method == "HEAD")
}

/// Serves `root` (and `scenes` as /scenes/) over HTTP on `addr` until killed, one thread
/// per connection, at most [`MAX_CONNECTIONS`] at once.
pub fn serve_dir(root: &Path, scenes: &Path, addr: &str) -> Result<()> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Arc;
    let listener = TcpListener::bind(addr).with_context(|| format!("listening on {addr} (is the port taken? try --port)"))?;
    let local = listener.local_addr()?;
    println!("serving {} at http://{local}/ (Ctrl-C stops)", root.display());
    let open = Arc::new(AtomicUsize::new(0));
    for stream in listener.incoming().flatten() {
        if open.load(Ordering::Relaxed) >= MAX_CONNECTIONS {
            let _ = reply(&stream, "503 Service Unavailable", "text/plain", b"busy: try again\n", false);
            continue;
        }
        open.fetch_add(1, Ordering::Relaxed);
        let (root, scenes, open) = (root.to_path_buf(), scenes.to_path_buf(), open.clone());
        std::thread::spawn(move || {
            let _ = respond(stream, &root, &scenes);
            open.fetch_sub(1, Ordering::Relaxed);
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_stay_inside_www_and_scenes() {
        let (root, scenes) = (Path::new("/srv/www"), Path::new("/data/scenes"));
        assert_eq!(resolve(root, scenes, "/app.js?v=2"), Some((PathBuf::from("/srv/www/app.js"), root)));
        assert_eq!(resolve(root, scenes, "/scenes/index.json"), Some((PathBuf::from("/data/scenes/index.json"), scenes)));
        assert_eq!(resolve(root, scenes, "/a%20b.json"), Some((PathBuf::from("/srv/www/a b.json"), root)));
        for bad in [
            "/../etc/passwd",
            "/scenes/../../etc/passwd",
            "/%2e%2e/etc/passwd",
            "/%2E%2E%2Fetc",
            "/scenes/..%2f..%2fetc",
            "/%2fetc/passwd/..",
            "/a%00b",
            "/%zz",
            "/%ff",
        ] {
            assert_eq!(resolve(root, scenes, bad), None, "{bad}");
        }
        assert_eq!(slug("us101 [us-101 07:50]"), "us101-us-101-07-50");
    }
}
