//! Ownership of a run directory: what crumple writes there, the lock that keeps a second writer
//! out, and the clearing that `crumple run --force` does (docs/robustness.md, "A run directory
//! is owned").

use std::path::{Path, PathBuf};

/// The files crumple writes at the top of a run directory.
pub const RUN_FILES: [&str; 7] = [
    "config.toml",
    "thermo.csv",
    "holds.csv",
    "levels.csv",
    "sheet.gsd",
    "sheet.pvd",
    "failed.state",
];

/// The lock file of a run directory.
pub const LOCK_FILE: &str = ".crumple.lock";

/// `name` is `.{base}.tmp`, the temporary file of [`crate::io::write_atomic`]: its base name.
fn tmp_base(name: &str) -> Option<&str> {
    name.strip_prefix('.')?.strip_suffix(".tmp")
}

/// `name` is `step_` followed by twelve digits and `.{ext}` (or its temporary file).
fn is_step_file(name: &str, ext: &str) -> bool {
    let name = tmp_base(name).unwrap_or(name);
    name.strip_prefix("step_")
        .and_then(|s| s.strip_suffix(ext))
        .and_then(|s| s.strip_suffix('.'))
        .is_some_and(|d| d.len() == 12 && d.bytes().all(|b| b.is_ascii_digit()))
}

/// `name` is a figure `{stem}.png` or `{stem}.svg` of one of `stems`.
fn is_figure(name: &str, stems: &[&str]) -> bool {
    let name = tmp_base(name).unwrap_or(name);
    [".png", ".svg"]
        .iter()
        .filter_map(|e| name.strip_suffix(e))
        .any(|s| stems.contains(&s))
}

/// `name` is one of `names` (or its temporary file).
fn is_one_of(name: &str, names: &[&str]) -> bool {
    names.contains(&tmp_base(name).unwrap_or(name))
}

/// Whether the file at `rel` (a path relative to the run directory, `/`-separated components)
/// is one crumple writes: the snapshots, checkpoints and VTK frames of a run
/// (`snapshot::Snapshots`, `run::checkpoint`), the outputs of `crumple analyze` in `analysis/`
/// (`analysis::report`) and those of `crumple ridges` in `analysis/ridges/`
/// (`analysis::ridges::report`, `analysis::ridges::figures`).
pub fn is_crumple_file(rel: &[&str]) -> bool {
    match rel {
        ["snapshots", f] => is_step_file(f, "state"),
        ["checkpoints", f] => is_step_file(f, "ckpt"),
        ["vtk", f] => is_step_file(f, "vtp"),
        ["analysis", f] => {
            is_one_of(
                f,
                &[
                    "density.csv",
                    "work.csv",
                    "voxel_check.csv",
                    "fits.csv",
                    "whole_range.csv",
                    "work_fit.csv",
                ],
            ) || is_figure(
                f,
                &[
                    "work_vs_r",
                    "void_cross_section",
                    "d1_vs_pstar",
                    "d2_vs_pstar",
                ],
            )
        }
        ["analysis", "ridges", f] => {
            is_one_of(f, &["series.csv"])
                || is_figure(f, &["gamma_ratio", "scaling", "energy_vs_r"])
        }
        ["analysis", "ridges", step, f] if is_step_file(&format!("{step}.x"), "x") => {
            is_one_of(
                f,
                &[
                    "ridges.csv",
                    "vertices.csv",
                    "ridges.json",
                    "network.vtp",
                    "network.gsd",
                ],
            ) || is_figure(
                f,
                &["network_flat", "network_ball", "lengths", "energy_length"],
            )
        }
        _ => false,
    }
}

/// The crumple output `dir` holds, by name: the [`RUN_FILES`] present, the non-empty
/// `snapshots/` and `vtk/`, and `checkpoints/` (even empty: a run was started). Empty when `dir`
/// does not exist or holds none of them.
pub fn existing_output(dir: &Path) -> Vec<String> {
    let mut found: Vec<String> = RUN_FILES
        .iter()
        .filter(|f| dir.join(f).exists())
        .map(|f| f.to_string())
        .collect();
    for sub in ["snapshots", "vtk", "checkpoints"] {
        let p = dir.join(sub);
        let Ok(mut entries) = std::fs::read_dir(&p) else {
            continue;
        };
        if entries.next().is_some() {
            found.push(format!("{sub}/ (not empty)"));
        } else if sub == "checkpoints" {
            found.push(format!("{sub}/"));
        }
    }
    found
}

/// Removes from `dir` what crumple wrote there: the [`RUN_FILES`] and, in `snapshots/`,
/// `checkpoints/`, `vtk/` and `analysis/`, the files [`is_crumple_file`] names, then the folders
/// this leaves empty. Returns the files it left (not crumple's, or that could not be removed),
/// relative to `dir`.
pub fn clear(dir: &Path) -> Vec<PathBuf> {
    for f in RUN_FILES {
        let _ = std::fs::remove_file(dir.join(f));
        let _ = std::fs::remove_file(dir.join(format!(".{f}.tmp")));
    }
    let mut left = Vec::new();
    for sub in ["snapshots", "checkpoints", "vtk", "analysis"] {
        clear_tree(dir, &mut vec![sub.to_string()], &mut left);
    }
    left
}

/// [`clear`] of the folder `dir/rel`; true when it removed that folder.
fn clear_tree(dir: &Path, rel: &mut Vec<String>, left: &mut Vec<PathBuf>) -> bool {
    let path: PathBuf = rel.iter().fold(dir.to_path_buf(), |p, c| p.join(c));
    let Ok(entries) = std::fs::read_dir(&path) else {
        return false;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let is_dir = e.file_type().is_ok_and(|t| t.is_dir());
        rel.push(name);
        let parts: Vec<&str> = rel.iter().map(String::as_str).collect();
        let here = parts.iter().collect::<PathBuf>();
        let removed = if is_dir {
            clear_tree(dir, rel, left)
        } else {
            is_crumple_file(&parts) && std::fs::remove_file(e.path()).is_ok()
        };
        if !removed && !is_dir {
            left.push(here);
        }
        rel.pop();
    }
    std::fs::remove_dir(&path).is_ok()
}

/// Who holds a lock: the contents of [`LOCK_FILE`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Owner {
    pub pid: u32,
    pub host: String,
}

impl Owner {
    /// This process.
    pub fn me() -> Self {
        Owner {
            pid: std::process::id(),
            host: host_name(),
        }
    }

    fn text(&self) -> String {
        format!("pid {}\nhost {}\n", self.pid, self.host)
    }

    fn parse(text: &str) -> Option<Self> {
        let mut pid = None;
        let mut host = String::new();
        for line in text.lines() {
            match line.split_once(' ') {
                Some(("pid", p)) => pid = p.trim().parse().ok(),
                Some(("host", h)) => host = h.trim().to_string(),
                _ => {}
            }
        }
        Some(Owner { pid: pid?, host })
    }

    /// Whether the owner may still be running: on Linux, when it is on this host (or the lock
    /// names none), whether `/proc/PID` exists; in any other case yes (it cannot be told).
    pub fn alive(&self) -> bool {
        if !cfg!(target_os = "linux") || !(self.host.is_empty() || self.host == host_name()) {
            return true;
        }
        Path::new("/proc").join(self.pid.to_string()).exists()
    }
}

impl std::fmt::Display for Owner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.host.as_str() {
            "" => write!(f, "process {}", self.pid),
            h => write!(f, "process {} on {h}", self.pid),
        }
    }
}

/// The owner named by the lock file of `dir`, if there is one.
pub fn lock_owner(dir: &Path) -> Option<Owner> {
    Owner::parse(&std::fs::read_to_string(dir.join(LOCK_FILE)).ok()?)
}

/// The host name, where it can be read (Linux), else empty.
fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_default()
}

#[derive(Debug, thiserror::Error)]
pub enum LockError {
    #[error("{} is in use by {owner} (lock file {}); wait for that run to end, or, if no crumple process writes there, remove the lock file", .dir.display(), .path.display())]
    Held {
        dir: PathBuf,
        path: PathBuf,
        owner: Owner,
    },
    #[error("{}: a lock file without an owner's pid (another crumple may be starting there); if no crumple process writes to {}, remove the lock file", .path.display(), .dir.display())]
    Unreadable { dir: PathBuf, path: PathBuf },
    #[error("{}: {source}", .path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// The lock of a run directory, held while this value lives: [`LOCK_FILE`] with this process's
/// pid and host name, created with `create_new` (so that of two writers only one gets it) and
/// removed on drop, whether the run ends normally or with an error.
#[derive(Debug)]
pub struct RunLock {
    path: PathBuf,
    owner: Owner,
}

impl RunLock {
    /// Takes the lock of `dir` (which must exist). A lock whose owner is no longer alive is
    /// taken over; `on_stale` is told of it.
    pub fn acquire(dir: &Path, on_stale: impl FnOnce(&Owner)) -> Result<Self, LockError> {
        use std::io::Write;
        let path = dir.join(LOCK_FILE);
        let me = Owner::me();
        let io = |source| LockError::Io {
            path: path.clone(),
            source,
        };
        let mut on_stale = Some(on_stale);
        loop {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    f.write_all(me.text().as_bytes()).map_err(io)?;
                    f.sync_all().map_err(io)?;
                    return Ok(RunLock { path, owner: me });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let text = std::fs::read_to_string(&path).map_err(io)?;
                    let Some(owner) = Owner::parse(&text) else {
                        return Err(LockError::Unreadable {
                            dir: dir.to_owned(),
                            path,
                        });
                    };
                    // A stale lock is taken over once; if another process took it over first,
                    // its lock is alive and refuses this one.
                    match on_stale.take() {
                        Some(tell) if !owner.alive() => {
                            tell(&owner);
                            std::fs::remove_file(&path).map_err(io)?;
                        }
                        _ => {
                            return Err(LockError::Held {
                                dir: dir.to_owned(),
                                path,
                                owner,
                            })
                        }
                    }
                }
                Err(e) => return Err(io(e)),
            }
        }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        // Only this process's lock is removed (not one that replaced it).
        let ours = std::fs::read_to_string(&self.path)
            .ok()
            .and_then(|t| Owner::parse(&t))
            .is_some_and(|o| o == self.owner);
        if ours {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// Brings the tables of the run in `dir` back to the checkpoint at `step` for a resume, with
/// a `thermo.csv` row every `thermo_every` steps: the rows after the checkpoint are dropped,
/// whole or torn (a run stopped mid-write; the torn ones named in a warning), and `thermo.csv`
/// must hold exactly the rows the run wrote up to the checkpoint — a missing file, a damaged
/// line among them or a missing row is an error naming the file, what is wrong and the ways on.
pub fn resume_tables(dir: &Path, step: u64, thermo_every: u64) -> Result<(), crate::run::RunError> {
    use crate::io::thermo::{check_thermo_steps, truncate_checked};
    let refuse = |path: &Path, what: String| crate::run::RunError::Mismatch {
        path: dir.to_owned(),
        reason: format!(
            "{}: {what}. Restore the file (a resumed run must continue the rows it has, or its \
             table has a gap), or start the run again with `crumple run {} --out {} --force`",
            path.display(),
            dir.join("config.toml").display(),
            dir.display()
        ),
    };
    for name in ["thermo.csv", "holds.csv", "levels.csv"] {
        let p = dir.join(name);
        let t = match truncate_checked(&p, step) {
            Ok(t) => t,
            Err(e) => {
                return Err(crate::run::RunError::Mismatch {
                    path: dir.to_owned(),
                    reason: e.to_string(),
                })
            }
        };
        let Some(t) = t else {
            if name == "thermo.csv" {
                return Err(refuse(
                    &p,
                    format!("missing, but the checkpoint is at step {step}: the rows of steps 0 to {step} are lost"),
                ));
            }
            continue;
        };
        if !t.torn.is_empty() {
            tracing::warn!(
                "{}: dropped {} line(s) after the checkpoint's step {step} that were not whole \
                 rows (line {}; a write cut short when the run stopped)",
                p.display(),
                t.torn.len(),
                t.torn
                    .iter()
                    .map(usize::to_string)
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        if name == "thermo.csv" {
            check_thermo_steps(&t.kept, thermo_every, step).map_err(|m| refuse(&p, m))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crumple_names_are_recognised_and_others_not() {
        assert!(is_crumple_file(&["snapshots", "step_000000001000.state"]));
        assert!(is_crumple_file(&[
            "snapshots",
            ".step_000000001000.state.tmp"
        ]));
        assert!(is_crumple_file(&["checkpoints", "step_000000000000.ckpt"]));
        assert!(is_crumple_file(&["vtk", "step_000000000500.vtp"]));
        assert!(is_crumple_file(&["analysis", "density.csv"]));
        assert!(is_crumple_file(&["analysis", "d1_vs_pstar.svg"]));
        assert!(is_crumple_file(&["analysis", "ridges", "series.csv"]));
        assert!(is_crumple_file(&[
            "analysis",
            "ridges",
            "step_000000002000",
            "network.gsd"
        ]));
        assert!(!is_crumple_file(&["snapshots", "step_1000.state"]));
        assert!(!is_crumple_file(&["snapshots", "notes.txt"]));
        assert!(!is_crumple_file(&["snapshots", "step_000000001000.ckpt"]));
        assert!(!is_crumple_file(&["analysis", "mine.png"]));
        assert!(!is_crumple_file(&["analysis", "ridges", "x", "ridges.csv"]));
        assert!(!is_crumple_file(&["thermo.csv"]));
    }

    #[test]
    fn a_lock_is_exclusive_and_removed_on_drop() {
        let dir = tempfile::tempdir().unwrap();
        let lock = RunLock::acquire(dir.path(), |_| panic!("not stale")).unwrap();
        let text = std::fs::read_to_string(lock.path()).unwrap();
        assert!(text.contains(&format!("pid {}", std::process::id())));
        let again = RunLock::acquire(dir.path(), |_| panic!("not stale"));
        assert!(matches!(again, Err(LockError::Held { .. })));
        drop(lock);
        assert!(!dir.path().join(LOCK_FILE).exists());
    }
}
