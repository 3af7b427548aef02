//! A LAMMPS installation ([`Lammps`]): where it is found, its version and
//! how it is run; the release the project measures against and how to
//! install it.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The LAMMPS release the project measures against (the PyPI wheel).
pub const LAMMPS_WHEEL: &str = "lammps==2025.7.22.4.0";
/// How to install it (printed where LAMMPS is missing).
pub const INSTALL_HINT: &str = "run `scripts/lammps/install.sh` (a venv with `pip install lammps==2025.7.22.4.0` and Debian's libmpich12 linked as libmpi.so.12), then `source ~/.cache/capfilm-lammps/env.sh`";
/// A LAMMPS installation: the `lmp` executable and the library directory
/// holding `libmpi.so.12`.
#[derive(Clone, Debug)]
pub struct Lammps {
    pub lmp: PathBuf,
    pub lib_dir: Option<PathBuf>,
    pub mpiexec: Option<PathBuf>,
    /// "LAMMPS (22 Jul 2025 - Update 4)".
    pub version: String,
}

fn on_path(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

/// `$LAMMPS_HOME`, else `~/.cache/capfilm-lammps` (where the install script puts it).
pub fn lammps_home() -> Option<PathBuf> {
    std::env::var_os("LAMMPS_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| Path::new(&h).join(".cache/capfilm-lammps")))
}

impl Lammps {
    /// Find LAMMPS: `$CAPFILM_LMP`, else the wheel's binary in the install
    /// script's venv, else `lmp` on PATH. `Err` says what is missing.
    pub fn find() -> std::result::Result<Self, String> {
        let home = lammps_home();
        let from_venv = home.as_ref().and_then(|h| {
            let lib = h.join("venv/lib");
            std::fs::read_dir(&lib).ok()?.flatten().find_map(|e| {
                let p = e.path().join("site-packages/lammps/lmp");
                p.is_file().then_some(p)
            })
        });
        let lmp = std::env::var_os("CAPFILM_LMP")
            .map(PathBuf::from)
            .filter(|p| p.is_file())
            .or(from_venv)
            .or_else(|| on_path("lmp"))
            .ok_or_else(|| {
                format!(
                    "LAMMPS not found (no $CAPFILM_LMP, no venv under {}, no lmp on PATH)",
                    home.as_ref()
                        .map_or("$LAMMPS_HOME".into(), |h| h.display().to_string())
                )
            })?;
        let lib_dir = home
            .map(|h| h.join("lib"))
            .filter(|d| d.join("libmpi.so.12").exists());
        let mut l = Lammps {
            lmp,
            lib_dir,
            mpiexec: on_path("mpiexec"),
            version: String::new(),
        };
        let out = l
            .command(1, 1, &[])
            .arg("-h")
            .output()
            .map_err(|e| format!("{} does not start: {e}", l.lmp.display()))?;
        let text = String::from_utf8_lossy(&out.stdout);
        l.version = text
            .lines()
            .find_map(|s| {
                s.trim()
                    .strip_prefix("Large-scale Atomic/Molecular Massively Parallel Simulator - ")
                    .map(|v| format!("LAMMPS {v}"))
            })
            .unwrap_or_else(|| "unknown version".into());
        if !out.status.success() && l.version == "unknown version" {
            return Err(format!(
                "{} -h failed: {}",
                l.lmp.display(),
                String::from_utf8_lossy(&out.stderr).trim()
            ));
        }
        Ok(l)
    }

    /// The command for `ranks` MPI ranks × `threads` OpenMP threads (the
    /// OPENMP package's `-sf omp` when threads > 1), LD_LIBRARY_PATH set.
    pub fn command(&self, ranks: usize, threads: usize, args: &[&str]) -> Command {
        let mut c = match (&self.mpiexec, ranks > 1) {
            (Some(m), true) => {
                let mut c = Command::new(m);
                c.arg("-n").arg(ranks.to_string()).arg(&self.lmp);
                c
            }
            _ => Command::new(&self.lmp),
        };
        if let Some(d) = &self.lib_dir {
            let old = std::env::var("LD_LIBRARY_PATH").unwrap_or_default();
            let v = if old.is_empty() {
                d.display().to_string()
            } else {
                format!("{}:{old}", d.display())
            };
            c.env("LD_LIBRARY_PATH", v);
        }
        c.env("OMP_NUM_THREADS", threads.to_string());
        if threads > 1 {
            c.args(["-sf", "omp", "-pk", "omp", &threads.to_string()]);
        }
        c.args(args);
        c
    }
}
