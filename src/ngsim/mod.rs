//! NGSIM input: file -> rows -> recordings of tracks -> samples and scenes.

pub mod reader;
pub mod replay;
pub mod samples;
pub mod scene;
pub mod stats;
pub mod tracks;

pub use reader::{read_rows, Format, ReadOptions, ReadReport, Row};
pub use replay::{read_replays, read_replays_reported, Replay};
pub use samples::{prepare, Maneuver, Prepared, Sample, SceneRef, Split};
pub use scene::{Agent, Scene};
pub use stats::Stats;
pub use tracks::{Recording, RecordingBuilder, Track};

use crate::error::Result;

/// The recordings of one file's bytes (plain or gzip; CSV export or .txt).
pub fn read_recordings<R: std::io::Read>(input: R, name: &str, opts: &ReadOptions) -> Result<(Vec<Recording>, ReadReport)> {
    let mut builder = RecordingBuilder::new(name);
    let report = read_rows(input, name, opts, |loc, row| builder.push(loc, row))?;
    Ok((builder.finish(), report))
}

#[cfg(not(target_arch = "wasm32"))]
pub use native::*;

#[cfg(not(target_arch = "wasm32"))]
mod native {
    use std::path::{Path, PathBuf};
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;

    use super::*;
    use crate::error::Error;

    /// The directory the data is read from: `NGSIM_DIR`, else `../shared/ngsim` if it exists.
    pub fn default_data_dir() -> Option<PathBuf> {
        if let Some(d) = std::env::var_os("NGSIM_DIR") {
            return Some(PathBuf::from(d));
        }
        let d = PathBuf::from("../shared/ngsim");
        d.is_dir().then_some(d)
    }

    /// NGSIM files in `dir` (`.csv`, `.txt`, optionally `.gz`), sorted by name.
    pub fn data_files(dir: &Path) -> Result<Vec<PathBuf>> {
        let io = |e| Error::io(dir, e);
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(io)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                let n = p.file_name().and_then(|n| n.to_str()).unwrap_or("").to_ascii_lowercase();
                let n = n.strip_suffix(".gz").unwrap_or(&n);
                p.is_file() && (n.ends_with(".csv") || n.ends_with(".txt"))
            })
            .collect();
        files.sort();
        if files.is_empty() {
            return Err(Error::invalid(format!("{}: no NGSIM files (*.csv, *.txt, optionally .gz) in this directory", dir.display())));
        }
        Ok(files)
    }

    /// Reads a counted byte stream, reporting progress.
    struct Counted<'a, R> {
        inner: R,
        progress: &'a (dyn Fn(u64) + Sync),
    }
    impl<R: std::io::Read> std::io::Read for Counted<'_, R> {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            let n = self.inner.read(buf)?;
            (self.progress)(n as u64);
            Ok(n)
        }
    }

    /// A file read and prepared: its report and the samples of each of its recordings.
    pub struct LoadedFile {
        /// The file.
        pub path: PathBuf,
        /// What reading it found.
        pub report: ReadReport,
        /// Its recordings, each prepared.
        pub recordings: Vec<Prepared>,
    }

    /// Reads and prepares `files` on all cores (one file per thread at a time), each file's
    /// result in the order of `files`. `progress` is called with the number of file bytes
    /// read as they are read.
    pub fn load_files(files: &[PathBuf], opts: &ReadOptions, progress: &(dyn Fn(u64) + Sync)) -> Vec<Result<LoadedFile>> {
        let next = AtomicUsize::new(0);
        let results: Mutex<Vec<Option<Result<LoadedFile>>>> = Mutex::new((0..files.len()).map(|_| None).collect());
        let threads = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1).min(files.len()).max(1);
        std::thread::scope(|s| {
            for _ in 0..threads {
                s.spawn(|| loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= files.len() {
                        break;
                    }
                    let r = load_file(&files[i], opts, progress);
                    results.lock().unwrap()[i] = Some(r);
                });
            }
        });
        results.into_inner().unwrap().into_iter().map(|r| r.expect("every file was loaded")).collect()
    }

    /// Reads and prepares one file (plain or gzip), calling `progress` with the bytes read.
    pub fn load_file(path: &Path, opts: &ReadOptions, progress: &(dyn Fn(u64) + Sync)) -> Result<LoadedFile> {
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        let mut opts = opts.clone();
        if opts.location.is_none() {
            opts.location = reader::guess_location(&path.to_string_lossy());
        }
        let (recordings, report) = read_recordings(Counted { inner: file, progress }, &name, &opts)?;
        Ok(LoadedFile { path: path.to_path_buf(), report, recordings: recordings.into_iter().map(prepare).collect() })
    }
}
