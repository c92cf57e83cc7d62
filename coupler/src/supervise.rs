//! Launching and supervising the solver processes.
//!
//! The coupler re-executes its own binary in a worker role (`coupler worker fluid|particles ...`), so
//! `cargo run --release -- run SCENE` needs no other executable. The worker reports progress on
//! its standard output; the coupler waits for each line with a timeout, so a hung worker is
//! detected, stopped and reported, and a worker that dies is reported with the last lines of its
//! standard error.

use anyhow::{Context, Result};
use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

/// Progress of a worker, as it reports it.
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    /// Simulation time, s.
    pub t: f64,
    /// Accepted steps.
    pub step: usize,
    /// Last time step, s.
    pub dt: f64,
    /// Newton iterations (fluid) or DEM sub-steps (particles) of the last step.
    pub iterations: usize,
}

/// A unique id for this run: prefixes every shared resource name.
pub fn new_run_id() -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    format!("pfem-{}-{:x}", std::process::id(), nanos & 0xffff_ffff_ffff)
}

/// Which solver process.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Worker {
    /// `coupler worker fluid`.
    Fluid,
    /// `coupler worker particles`.
    Particles,
}

impl Worker {
    fn role(self) -> &'static str {
        match self {
            Worker::Fluid => "fluid",
            Worker::Particles => "particles",
        }
    }
}

/// Starts the `worker` process for `scene` writing into `out` (with `extra` arguments), then
/// waits for it, calling `on_progress` for each reported step. A worker silent for longer than
/// `stall` is killed.
pub fn run_worker(
    worker: Worker,
    scene: &Path,
    out: &Path,
    run_id: &str,
    extra: &[String],
    stall: Duration,
    mut on_progress: impl FnMut(Progress),
) -> Result<()> {
    let exe = std::env::current_exe().context("cannot locate the coupler executable")?;
    let role = worker.role();
    let mut child = Command::new(exe)
        .args(["worker", role, "--run-id", run_id, "--out"])
        .arg(out)
        .arg("--scene")
        .arg(scene)
        .args(extra)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| format!("cannot start the {role} process"))?;
    let stdout = child.stdout.take().unwrap();
    let mut stderr = child.stderr.take().unwrap();
    let err_reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stderr.read_to_string(&mut s);
        s
    });
    let (tx, rx) = mpsc::channel::<String>();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let mut done = false;
    let silent_for = |what: &str, child: &mut Child| -> anyhow::Error {
        stop(child);
        anyhow::anyhow!(
            "the {role} process {what} for {} s and was stopped",
            stall.as_secs_f64()
        )
    };
    loop {
        match rx.recv_timeout(stall) {
            Ok(line) => {
                if line == "done" {
                    done = true;
                } else if let Some(p) = parse_progress(&line) {
                    on_progress(p);
                }
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
            Err(mpsc::RecvTimeoutError::Timeout) => {
                let e = silent_for("reported nothing", &mut child);
                return Err(with_stderr(e, err_reader));
            }
        }
    }
    // Standard output is closed: the worker is exiting. Wait for it, but not forever.
    let deadline = std::time::Instant::now() + stall;
    let status = loop {
        if let Some(status) = child
            .try_wait()
            .with_context(|| format!("waiting for the {role} process"))?
        {
            break status;
        }
        if std::time::Instant::now() > deadline {
            let e = silent_for("closed its output but did not exit", &mut child);
            return Err(with_stderr(e, err_reader));
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    if status.success() && done {
        let _ = err_reader.join();
        return Ok(());
    }
    Err(with_stderr(
        anyhow::anyhow!("the {role} process failed ({status})"),
        err_reader,
    ))
}

/// Appends the last lines the worker wrote to standard error.
fn with_stderr(e: anyhow::Error, err_reader: std::thread::JoinHandle<String>) -> anyhow::Error {
    let err = err_reader.join().unwrap_or_default();
    let tail: Vec<&str> = err
        .lines()
        .rev()
        .take(8)
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .collect();
    if tail.is_empty() {
        e
    } else {
        anyhow::anyhow!("{e}; its last messages:\n{}", tail.join("\n"))
    }
}

fn stop(child: &mut Child) {
    let _ = child.kill();
    let _ = child.wait();
}

fn parse_progress(line: &str) -> Option<Progress> {
    let mut it = line.strip_prefix("progress ")?.split(' ');
    Some(Progress {
        t: it.next()?.parse().ok()?,
        step: it.next()?.parse().ok()?,
        dt: it.next()?.parse().ok()?,
        iterations: it.next()?.parse().ok()?,
    })
}
