#![cfg(not(target_arch = "wasm32"))] // native tests; tests/wasm.rs runs under wasm-pack
//! `mfrbp serve` under attack: 1,000 concurrent connections mixing good requests with path
//! traversal (`..`, percent-encoded, absolute, symlinks out of the served folders) and
//! oversized requests. Nothing outside www/ and the scenes folder is ever served, every good
//! request gets its file, and the server still answers afterwards.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// A file outside both served folders; no response may ever contain its text.
const SECRET: &str = "the-secret-outside-www-7f3a";

struct Server {
    child: Child,
    addr: SocketAddr,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// `mfrbp serve` on a free port, serving www/ and `scenes` as /scenes/.
fn serve(scenes: &Path) -> Server {
    let mut child = Command::new(env!("CARGO_BIN_EXE_mfrbp"))
        .args(["serve", "--no-build", "--no-export", "--port", "0", "--scenes"])
        .arg(scenes)
        .stdout(Stdio::piped())
        .spawn()
        .expect("mfrbp serve starts");
    // "serving .../www at http://127.0.0.1:PORT/ (Ctrl-C stops)", after a line about the replays.
    let mut out = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    while !line.contains("http://") {
        line.clear();
        if out.read_line(&mut line).unwrap() == 0 {
            panic!("mfrbp serve stopped before saying where it listens");
        }
    }
    let addr = line.split("http://").nth(1).and_then(|r| r.split('/').next()).unwrap_or_else(|| panic!("no address in {line:?}"));
    Server { child, addr: addr.parse().unwrap() }
}

/// A server whose scenes folder holds index.json and symlinks out of itself (to the secret
/// file and to its folder); the temporary folder lives as long as the first value.
fn serve_with_leaky_scenes() -> (tempfile::TempDir, Server) {
    let tmp = tempfile::tempdir().unwrap();
    let (outside, scenes) = (tmp.path().join("outside"), tmp.path().join("scenes"));
    std::fs::create_dir_all(&outside).unwrap();
    std::fs::create_dir_all(&scenes).unwrap();
    std::fs::write(outside.join("secret.txt"), SECRET).unwrap();
    std::fs::write(scenes.join("index.json"), "[]").unwrap();
    std::os::unix::fs::symlink(outside.join("secret.txt"), scenes.join("leak.json")).unwrap();
    std::os::unix::fs::symlink(&outside, scenes.join("up")).unwrap();
    let server = serve(&scenes);
    (tmp, server)
}

/// The status line and body of one request (raw bytes, sent as given).
fn request(addr: SocketAddr, raw: &[u8]) -> (String, Vec<u8>) {
    let mut s = TcpStream::connect(addr).expect("the server accepts");
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    // An oversized request may be cut off by the server once it has answered.
    let _ = s.write_all(raw);
    let mut out = Vec::new();
    let _ = s.read_to_end(&mut out);
    let text = String::from_utf8_lossy(&out).into_owned();
    let status = text.lines().next().unwrap_or("").to_string();
    let body = text.split_once("\r\n\r\n").map(|(_, b)| b.as_bytes().to_vec()).unwrap_or_default();
    (status, body)
}

fn get(addr: SocketAddr, target: &str) -> (String, Vec<u8>) {
    request(addr, format!("GET {target} HTTP/1.1\r\nHost: localhost\r\n\r\n").as_bytes())
}

/// Requests that try to leave the served folders, each of which must get a 404 (or 400-class).
fn traversals() -> Vec<String> {
    let mut t: Vec<String> = [
        "/../Cargo.toml",
        "/../../etc/passwd",
        "/%2e%2e/Cargo.toml",
        "/%2E%2E%2FCargo.toml",
        "/..%2fCargo.toml",
        "/.%2e/Cargo.toml",
        "/scenes/../../Cargo.toml",
        "/scenes/%2e%2e/%2e%2e/Cargo.toml",
        "//etc/passwd",
        "/%2fetc%2fpasswd",
        "/etc/passwd",
        "/scenes/leak.json",
        "/scenes/up/secret.txt",
        "/scenes/up/../secret.txt",
        "/..\\Cargo.toml",
        "/index.html%00.json",
        "/%zz",
        "http://localhost/../Cargo.toml",
    ]
    .map(String::from)
    .to_vec();
    t.push(format!("/{}", "../".repeat(64) + "etc/passwd"));
    t
}

#[test]
fn a_thousand_concurrent_requests_stay_inside_www() {
    let (_tmp, server) = serve_with_leaky_scenes();
    let addr = server.addr;
    let index = std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("www/index.html")).unwrap();

    let traversals = traversals();
    let huge_line = format!("GET /{} HTTP/1.1\r\n\r\n", "a".repeat(100_000));
    let huge_headers = format!("GET / HTTP/1.1\r\n{}\r\n", "X-Filler: aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa\r\n".repeat(20_000));
    let handles: Vec<_> = (0..1000)
        .map(|i| {
            let (traversals, index, huge_line, huge_headers) = (traversals.clone(), index.clone(), huge_line.clone(), huge_headers.clone());
            std::thread::spawn(move || {
                let (what, (status, body)) = match i % 4 {
                    0 => ("index", get(addr, "/")),
                    1 | 2 => {
                        let t = &traversals[i % traversals.len()];
                        (t.as_str(), get(addr, t))
                    }
                    _ if i % 8 == 3 => ("a 100 kB request line", request(addr, huge_line.as_bytes())),
                    _ => ("1 MB of headers", request(addr, huge_headers.as_bytes())),
                };
                assert!(!String::from_utf8_lossy(&body).contains(SECRET), "{what}: served the file outside www/");
                match what {
                    "index" => assert!(status.starts_with("HTTP/1.1 200") && body == index, "index: {status}"),
                    "a 100 kB request line" => assert!(status.starts_with("HTTP/1.1 414"), "{what}: {status}"),
                    "1 MB of headers" => assert!(status.starts_with("HTTP/1.1 431"), "{what}: {status}"),
                    t => assert!(status.starts_with("HTTP/1.1 404") || status.starts_with("HTTP/1.1 400"), "{t}: {status}"),
                }
            })
        })
        .collect();
    let failures: Vec<String> = handles
        .into_iter()
        .filter_map(|h| h.join().err())
        .map(|e| e.downcast_ref::<String>().cloned().or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string())).unwrap_or_default())
        .collect();
    assert!(failures.is_empty(), "{} of 1000 requests failed, the first: {}", failures.len(), failures[0]);
    // Still answering, and a file the scenes folder really holds is served.
    let (status, body) = get(addr, "/scenes/index.json");
    assert!(status.starts_with("HTTP/1.1 200") && body == b"[]", "{status}");
    assert!(get(addr, "/index.html?v=1").0.starts_with("HTTP/1.1 200"));
}

#[test]
fn every_traversal_is_refused_one_by_one() {
    let (_tmp, server) = serve_with_leaky_scenes();
    for t in traversals() {
        let (status, body) = get(server.addr, &t);
        assert!(status.starts_with("HTTP/1.1 404"), "{t}: {status}");
        assert!(!String::from_utf8_lossy(&body).contains(SECRET), "{t}: served the file outside www/");
    }
    // A method other than GET and HEAD, and HEAD itself.
    assert!(request(server.addr, b"DELETE / HTTP/1.1\r\n\r\n").0.starts_with("HTTP/1.1 405"));
    let (status, body) = request(server.addr, b"HEAD / HTTP/1.1\r\n\r\n");
    assert!(status.starts_with("HTTP/1.1 200") && body.is_empty(), "{status}");
}
