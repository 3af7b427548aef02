//! Helpers shared by the integration tests.
#![allow(dead_code)]

use capfilm::scene::{Resolved, Scene};
use std::path::PathBuf;
use std::process::{Command, Output};

/// A scene from TOML text plus `--set` overrides, resolved.
pub fn resolved(text: &str, sets: &[&str]) -> Resolved {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scene::from_toml_with_sets(text, "test", &sets)
        .and_then(|s| s.resolve())
        .unwrap_or_else(|e| panic!("test scene invalid: {e}"))
}

/// The capfilm binary built by cargo for integration tests.
pub fn capfilm() -> Command {
    Command::new(env!("CARGO_BIN_EXE_capfilm"))
}

/// Run capfilm with arguments.
pub fn run(args: &[&str]) -> Output {
    capfilm().args(args).output().expect("spawn capfilm")
}

/// A fresh temporary directory.
pub fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("tempdir")
}

pub fn path(d: &tempfile::TempDir, name: &str) -> PathBuf {
    d.path().join(name)
}

/// Run capfilm with arguments and extra environment variables.
pub fn run_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = capfilm();
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("spawn capfilm")
}

/// `--set` arguments for a small, fast scene (20–60 particles, t_end of a
/// few tens of ns), followed by `extra` overrides.
///
/// Under the paper's scheme and the old list and tolerance defaults
/// (`capfilm::scene::PAPER_SCHEME`), which these tests were written for;
/// [`default_scene_args`] keeps the default method.
pub fn small_scene_args(n: usize, extra: &[&str]) -> Vec<String> {
    let mut v = capfilm::scene::paper_scheme_with(&small_sets(n));
    v.extend(extra.iter().map(|s| s.to_string()));
    v.into_iter()
        .flat_map(|s| ["--set".to_string(), s])
        .collect()
}

/// `--set` arguments for the small scene of [`small_scene_args`] under the
/// default method (multirate, overdamped, rtol 3e-2), then `extra`.
pub fn default_scene_args(n: usize, extra: &[&str]) -> Vec<String> {
    let mut v = small_sets(n);
    v.extend(extra.iter().map(|s| s.to_string()));
    v.into_iter()
        .flat_map(|s| ["--set".to_string(), s])
        .collect()
}

fn small_sets(n: usize) -> Vec<String> {
    vec![
        format!("particles.count={n}"),
        "particles.coverage=0.3".into(),
        "output.t_end_s=2e-8".into(),
        "output.interval_s=2e-9".into(),
    ]
}

/// Assert a failed command reported one clean error line: non-zero exit,
/// stderr is exactly one line starting `error: `, no panic, and it contains
/// every string of `needles` (the field or file named, what is allowed).
pub fn assert_clean_failure(case: &str, out: &Output, needles: &[&str]) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(
        !out.status.success(),
        "{case}: expected failure, got success; stderr: {stderr}"
    );
    assert!(
        !stderr.contains("panicked") && !stderr.contains("RUST_BACKTRACE"),
        "{case}: panicked: {stderr}"
    );
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(
        lines.len(),
        1,
        "{case}: stderr must be one line, got {}: {stderr}",
        lines.len()
    );
    assert!(
        lines[0].starts_with("error: "),
        "{case}: stderr must start with 'error: ': {stderr}"
    );
    for n in needles {
        assert!(
            stderr.contains(n),
            "{case}: stderr should mention '{n}': {stderr}"
        );
    }
    stderr
}

/// Assert a command succeeded, showing its stderr otherwise.
pub fn assert_success(case: &str, out: &Output) {
    assert!(
        out.status.success(),
        "{case}: exit {:?}; stderr: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Assert the named files are byte-identical in two run directories.
pub fn assert_same_files(case: &str, a: &std::path::Path, b: &std::path::Path, names: &[&str]) {
    for n in names {
        let fa = std::fs::read(a.join(n)).unwrap_or_else(|e| panic!("{case}: read {n} in A: {e}"));
        let fb = std::fs::read(b.join(n)).unwrap_or_else(|e| panic!("{case}: read {n} in B: {e}"));
        assert!(!fa.is_empty(), "{case}: {n} is empty");
        if fa != fb {
            let la = String::from_utf8_lossy(&fa);
            let lb = String::from_utf8_lossy(&fb);
            let first = la
                .lines()
                .zip(lb.lines())
                .position(|(x, y)| x != y)
                .unwrap_or(la.lines().count().min(lb.lines().count()));
            panic!(
                "{case}: {n} differs ({} vs {} bytes), first differing line {}:\n A: {}\n B: {}",
                fa.len(),
                fb.len(),
                first + 1,
                la.lines().nth(first).unwrap_or("<end>"),
                lb.lines().nth(first).unwrap_or("<end>")
            );
        }
    }
}

/// The outputs of a run that must be reproducible bit for bit.
pub const EXACT_OUTPUTS: [&str; 4] = ["final.csv", "timeseries.csv", "trajectory.xyz", "rdf.csv"];

/// Parse `timeseries.csv` strictly: header, then rows of as many finite
/// floats, every line newline-terminated. Returns the rows.
pub fn parse_timeseries(path: &std::path::Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).expect("read timeseries.csv");
    assert!(
        text.ends_with('\n'),
        "{}: last row is not newline-terminated",
        path.display()
    );
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(header[0], "t_s");
    lines
        .enumerate()
        .map(|(k, l)| {
            let row: Vec<f64> = l
                .split(',')
                .map(|f| {
                    f.parse::<f64>()
                        .unwrap_or_else(|_| panic!("row {}: bad field '{f}'", k + 1))
                })
                .collect();
            assert_eq!(row.len(), header.len(), "row {} has the wrong width", k + 1);
            row
        })
        .collect()
}

/// `timeseries.csv` after a SIGKILL: every complete row parses strictly; a
/// kill inside the `write` of a row that straddles a page of the file can
/// leave that one row partial (Linux checks for fatal signals between page
/// copies), without its newline — resume cuts it, as it cuts a torn XYZ
/// frame. Returns the complete rows and whether a partial last line follows.
pub fn parse_timeseries_after_kill(path: &std::path::Path) -> (Vec<Vec<f64>>, bool) {
    let text = std::fs::read_to_string(path).expect("read timeseries.csv");
    let complete = match text.rfind('\n') {
        Some(k) => &text[..=k],
        None => "",
    };
    let torn = complete.len() < text.len();
    let tmp = std::env::temp_dir().join(format!(
        "capfilm-ts-{}-{}.csv",
        std::process::id(),
        complete.len()
    ));
    std::fs::write(&tmp, complete).expect("write temp copy");
    let rows = parse_timeseries(&tmp);
    let _ = std::fs::remove_file(&tmp);
    (rows, torn)
}

/// Parse `trajectory.xyz` as extended-XYZ frames. Returns the number of
/// complete frames and whether a torn (incomplete) last frame follows.
pub fn parse_xyz(path: &std::path::Path) -> (usize, bool) {
    let bytes = std::fs::read(path).expect("read trajectory.xyz");
    let text = String::from_utf8_lossy(&bytes);
    let complete_text = match text.rfind('\n') {
        Some(k) => &text[..=k],
        None => "",
    };
    let torn_tail = complete_text.len() < text.len();
    let lines: Vec<&str> = complete_text.lines().collect();
    let mut at = 0;
    let mut frames = 0;
    while at < lines.len() {
        let n: usize = match lines[at].trim().parse() {
            Ok(n) => n,
            Err(_) => panic!("frame {}: bad count line '{}'", frames + 1, lines[at]),
        };
        if at + 2 + n > lines.len() {
            // fewer lines than the frame needs: torn last frame
            return (frames, true);
        }
        assert!(
            lines[at + 1].contains("Lattice=") && lines[at + 1].contains("Time="),
            "frame {}: bad comment line",
            frames + 1
        );
        for l in &lines[at + 2..at + 2 + n] {
            let f: Vec<&str> = l.split_whitespace().collect();
            assert_eq!(f.len(), 6, "frame {}: bad atom line '{l}'", frames + 1);
            for v in &f[1..5] {
                assert!(v.parse::<f64>().is_ok(), "bad number '{v}' in '{l}'");
            }
        }
        at += 2 + n;
        frames += 1;
    }
    (frames, torn_tail)
}

/// Wait until `cond` holds, polling every few ms, up to `timeout`.
pub fn wait_until(timeout: std::time::Duration, mut cond: impl FnMut() -> bool) -> bool {
    let start = std::time::Instant::now();
    while start.elapsed() < timeout {
        if cond() {
            return true;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    cond()
}

/// Write `text` to `dir/name` and return the path.
pub fn write(dir: &std::path::Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Every file under `dir`, recursively, sorted (empty for a missing `dir`).
pub fn files_under(dir: &std::path::Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                v.extend(files_under(&p));
            } else {
                v.push(p);
            }
        }
    }
    v.sort();
    v
}
