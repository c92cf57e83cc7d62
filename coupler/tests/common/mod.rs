//! What the coupler's command-line tests share: running the binary on scene text in a fresh
//! folder, and killing one of its worker processes mid-run.
#![allow(dead_code)] // each test file uses a part

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// The coupler binary.
pub fn coupler() -> Command {
    Command::new(env!("CARGO_BIN_EXE_coupler"))
}

/// A test's folder under the system's temporary folder: removed when the test passes, kept (and
/// named on standard error) when it fails, so that a failure's output can be opened.
pub struct TestDir(PathBuf);

impl std::ops::Deref for TestDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for TestDir {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("test output kept in {}", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// A fresh folder for one test.
pub fn temp_dir(group: &str, name: &str) -> TestDir {
    let d = std::env::temp_dir().join(format!("coupler-{group}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    TestDir(d)
}

/// `coupler run --quiet` of scene `text` written into `dir`, with `extra` arguments; output in
/// `dir/out<extra joined>`. Returns (success, standard error, output folder).
pub fn run_scene(dir: &Path, text: &str, extra: &[&str]) -> (bool, String, PathBuf) {
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    let out = dir.join(format!("out{}", extra.join("")));
    let o = coupler()
        .args(["run", "--quiet", "--out"])
        .arg(&out)
        .args(extra)
        .arg(&scene)
        .output()
        .unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
        out,
    )
}

/// A `coupler run` whose worker was killed.
pub struct Killed {
    /// The coupler's exit was a success.
    pub success: bool,
    /// From the kill to the coupler's exit.
    pub waited: Duration,
    /// The coupler's standard error.
    pub stderr: String,
    /// The output folder.
    pub out: PathBuf,
}

/// Starts `coupler run` on scene `text` in `dir`, waits until `series.csv` has `rows` lines,
/// kills the `role` worker with SIGKILL and waits for the coupler.
pub fn kill_worker_after(dir: &Path, text: &str, role: &str, rows: usize) -> Killed {
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    let out = dir.join("out");
    let mut run = coupler()
        .args(["run", "--quiet", "--out"])
        .arg(&out)
        .arg(&scene)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let series = out.join("series.csv");
    let start = Instant::now();
    while std::fs::read_to_string(&series)
        .map(|s| s.lines().count())
        .unwrap_or(0)
        < rows
    {
        assert!(start.elapsed().as_secs() < 60, "the run wrote nothing");
        std::thread::sleep(Duration::from_millis(20));
    }
    let needle = out.to_string_lossy().into_owned();
    let worker = std::fs::read_dir("/proc")
        .unwrap()
        .filter_map(|e| e.ok())
        .filter_map(|e| e.file_name().to_str().and_then(|s| s.parse::<u32>().ok()))
        .find(|pid| {
            std::fs::read(format!("/proc/{pid}/cmdline"))
                .map(|c| {
                    let c = String::from_utf8_lossy(&c).replace('\0', " ");
                    c.contains(&format!(" worker {role} ")) && c.contains(&needle)
                })
                .unwrap_or(false)
        })
        .expect("the worker process");
    let killed = Instant::now();
    assert!(Command::new("kill")
        .args(["-9", &worker.to_string()])
        .status()
        .unwrap()
        .success());
    let status = run.wait().unwrap();
    let waited = killed.elapsed();
    let mut stderr = String::new();
    std::io::Read::read_to_string(run.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    Killed {
        success: status.success(),
        waited,
        stderr,
        out,
    }
}

/// `series.csv` in `out` has a header and at least `min_rows` whole rows of numbers.
pub fn assert_whole_rows(out: &Path, min_rows: usize) {
    let text = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let mut lines = text.lines();
    let columns = lines.next().unwrap().split(',').count();
    let rows: Vec<&str> = lines.collect();
    assert!(rows.len() >= min_rows);
    assert!(
        rows.iter()
            .all(|r| r.split(',').count() == columns
                && r.split(',').all(|v| v.parse::<f64>().is_ok()))
    );
}
