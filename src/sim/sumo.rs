//! Finding Eclipse SUMO's `sumo` and `netconvert`, and running them.

use std::ffi::{OsStr, OsString};
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::error::{Error, Result};

/// What to do when SUMO is missing.
pub const INSTALL_HINT: &str = "install it with `pip install eclipse-sumo` (or set SUMO_HOME to a SUMO installation)";

/// Where to look for SUMO; [`Search::from_env`] is the process' own environment.
#[derive(Debug, Clone, Default)]
pub struct Search {
    /// A `PATH`-style list of directories.
    pub path: Option<OsString>,
    /// SUMO's installation directory (`SUMO_HOME`).
    pub sumo_home: Option<OsString>,
}

impl Search {
    /// The process's own `PATH` and `SUMO_HOME`.
    pub fn from_env() -> Search {
        Search { path: std::env::var_os("PATH"), sumo_home: std::env::var_os("SUMO_HOME") }
    }

    fn on_path(&self, name: &str) -> Option<PathBuf> {
        let file = format!("{name}{}", std::env::consts::EXE_SUFFIX);
        std::env::split_paths(self.path.as_deref()?).map(|d| d.join(&file)).find(|p| executable(p))
    }
}

fn executable(p: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        p.metadata().is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
    }
    #[cfg(not(unix))]
    {
        p.is_file()
    }
}

/// The two SUMO programs the simulation needs.
#[derive(Debug, Clone)]
pub struct Sumo {
    /// The `sumo` binary.
    pub sumo: PathBuf,
    /// The `netconvert` binary.
    pub netconvert: PathBuf,
    /// SUMO's installation directory where known; passed on as SUMO_HOME, which keeps SUMO
    /// from warning about it.
    pub home: Option<PathBuf>,
}

impl Sumo {
    /// `sumo` and `netconvert` on PATH, else in `$SUMO_HOME/bin`, else in the `eclipse-sumo`
    /// Python wheel of the `python3` on PATH.
    pub fn find(search: &Search) -> Result<Sumo> {
        let home = search.sumo_home.as_deref().map(PathBuf::from);
        if let (Some(sumo), Some(netconvert)) = (search.on_path("sumo"), search.on_path("netconvert")) {
            return Ok(Sumo { sumo, netconvert, home });
        }
        let mut tried = vec!["sumo and netconvert on PATH".to_string()];
        if let Some(h) = &home {
            match Sumo::in_home(h) {
                Some(s) => return Ok(s),
                None => tried.push(format!("SUMO_HOME={} (no bin/sumo and bin/netconvert there)", h.display())),
            }
        }
        match search.on_path("python3").and_then(|py| wheel_home(&py)) {
            Some(h) => match Sumo::in_home(&h) {
                Some(s) => return Ok(s),
                None => tried.push(format!("the eclipse-sumo wheel at {} (incomplete)", h.display())),
            },
            None => tried.push("the eclipse-sumo Python package (python3 -c 'import sumo')".into()),
        }
        Err(Error::invalid(format!("SUMO not found (looked for {}): {INSTALL_HINT}", tried.join("; "))))
    }

    fn in_home(home: &Path) -> Option<Sumo> {
        let bin = |name: &str| Some(home.join("bin").join(format!("{name}{}", std::env::consts::EXE_SUFFIX))).filter(|p| executable(p));
        Some(Sumo { sumo: bin("sumo")?, netconvert: bin("netconvert")?, home: Some(home.to_path_buf()) })
    }

    /// `sumo --version`'s first line, e.g. "Eclipse SUMO sumo 1.28.0".
    pub fn version(&self) -> Result<String> {
        let out = self.command(&self.sumo).arg("--version").output().map_err(|e| Error::io(&self.sumo, e))?;
        Ok(String::from_utf8_lossy(&out.stdout).lines().next().unwrap_or("").trim().to_string())
    }

    fn command(&self, program: &Path) -> Command {
        let mut c = Command::new(program);
        if let Some(h) = &self.home {
            c.env("SUMO_HOME", h);
        }
        c
    }

    /// Runs `netconvert` in `dir`.
    pub fn netconvert<S: AsRef<OsStr>>(&self, dir: &Path, args: &[S]) -> Result<()> {
        self.run(&self.netconvert, dir, args)
    }

    /// Runs `sumo` in `dir`.
    pub fn sumo<S: AsRef<OsStr>>(&self, dir: &Path, args: &[S]) -> Result<()> {
        self.run(&self.sumo, dir, args)
    }

    /// Runs a SUMO program; a failure shows its last lines of output.
    fn run<S: AsRef<OsStr>>(&self, program: &Path, dir: &Path, args: &[S]) -> Result<()> {
        let out = self.command(program).args(args).current_dir(dir).output().map_err(|e| Error::io(program, e))?;
        if out.status.success() {
            return Ok(());
        }
        let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
        let tail = lines[lines.len().saturating_sub(15)..].join("\n  ");
        Err(Error::invalid(format!("{} failed ({}) in {}:\n  {tail}", program.display(), out.status, dir.display())))
    }
}

/// `sumo.SUMO_HOME` of the eclipse-sumo wheel, if `python` has it.
fn wheel_home(python: &Path) -> Option<PathBuf> {
    let out = Command::new(python).args(["-c", "import sumo; print(sumo.SUMO_HOME)"]).output().ok()?;
    let home = String::from_utf8(out.stdout).ok()?;
    (out.status.success() && !home.trim().is_empty()).then(|| PathBuf::from(home.trim()))
}
