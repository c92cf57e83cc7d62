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

/// Starts the `workers` (each with its extra arguments) for `scene` writing into `out`, then
/// waits for all of them, calling `on_progress` for each step the first one reports. If one
/// fails, the others are stopped and the error names it, with the last lines of its standard
/// error. If none says anything for longer than `stall`, all are stopped.
pub fn run_workers(
    workers: &[(Worker, Vec<String>)],
    scene: &Path,
    out: &Path,
    run_id: &str,
    stall: Duration,
    mut on_progress: impl FnMut(Progress),
) -> Result<()> {
    let exe = std::env::current_exe().context("cannot locate the coupler executable")?;
    let started = std::time::SystemTime::now();
    let (tx, rx) = mpsc::channel::<(usize, Option<String>)>();
    let mut children: Vec<Child> = Vec::new();
    let mut stderr_readers = Vec::new();
    for (k, (worker, extra)) in workers.iter().enumerate() {
        let role = worker.role();
        let spawned = Command::new(&exe)
            .args(["worker", role, "--run-id", run_id, "--out"])
            .arg(out)
            .arg("--scene")
            .arg(scene)
            .args(extra)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .with_context(|| format!("cannot start the {role} process"));
        let mut child = match spawned {
            Ok(c) => c,
            Err(e) => {
                children.iter_mut().for_each(stop);
                return Err(e);
            }
        };
        let stdout = child.stdout.take().unwrap();
        let mut stderr = child.stderr.take().unwrap();
        stderr_readers.push(Some(std::thread::spawn(move || {
            let mut s = String::new();
            let _ = stderr.read_to_string(&mut s);
            s
        })));
        let tx = tx.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if tx.send((k, Some(line))).is_err() {
                    return;
                }
            }
            let _ = tx.send((k, None));
        });
        children.push(child);
    }
    drop(tx);
    let n = children.len();
    let mut done = vec![false; n];
    let mut finished = vec![false; n];
    let fail = |children: &mut Vec<Child>,
                readers: &mut Vec<Option<std::thread::JoinHandle<String>>>,
                k: usize,
                e: anyhow::Error|
     -> anyhow::Error {
        children.iter_mut().for_each(stop);
        let reader = readers[k].take();
        let e = match reader {
            Some(r) => with_stderr(e, r),
            None => e,
        };
        // LIGGGHTS reports a bad command only to its log and then exits the process.
        match liggghts_error(&out.join("liggghts.log"), started) {
            Some(line) if workers[k].0 == Worker::Particles => {
                anyhow::anyhow!("{e}\nLIGGGHTS said: {line}")
            }
            _ => e,
        }
    };
    while finished.iter().any(|f| !f) {
        match rx.recv_timeout(stall) {
            Ok((k, Some(line))) => {
                if line == "done" {
                    done[k] = true;
                } else if k == 0 {
                    if let Some(p) = parse_progress(&line) {
                        on_progress(p);
                    }
                }
            }
            Ok((k, None)) => {
                // Worker k closed its output: it is exiting. Wait for it, but not forever.
                let role = workers[k].0.role();
                let deadline = std::time::Instant::now() + stall;
                let status = loop {
                    if let Some(status) = children[k]
                        .try_wait()
                        .with_context(|| format!("waiting for the {role} process"))?
                    {
                        break status;
                    }
                    if std::time::Instant::now() > deadline {
                        let e = anyhow::anyhow!(
                            "the {role} process closed its output but did not exit for {} s and was stopped",
                            stall.as_secs_f64()
                        );
                        return Err(fail(&mut children, &mut stderr_readers, k, e));
                    }
                    std::thread::sleep(Duration::from_millis(5));
                };
                if !(status.success() && done[k]) {
                    let e = anyhow::anyhow!("the {role} process failed ({status})");
                    return Err(fail(&mut children, &mut stderr_readers, k, e));
                }
                finished[k] = true;
            }
            Err(_) => {
                let k = finished.iter().position(|f| !f).unwrap_or(0);
                let e = anyhow::anyhow!(
                    "the {} process reported nothing for {} s and was stopped",
                    workers[k].0.role(),
                    stall.as_secs_f64()
                );
                return Err(fail(&mut children, &mut stderr_readers, k, e));
            }
        }
    }
    for r in stderr_readers.iter_mut().filter_map(Option::take) {
        let _ = r.join();
    }
    Ok(())
}

/// The last `ERROR` line of a LIGGGHTS log written since `since` (none from an earlier run).
fn liggghts_error(log: &Path, since: std::time::SystemTime) -> Option<String> {
    let fresh = std::fs::metadata(log)
        .and_then(|m| m.modified())
        .is_ok_and(|t| t >= since);
    if !fresh {
        return None;
    }
    let text = std::fs::read_to_string(log).ok()?;
    text.lines()
        .rev()
        .find(|l| l.trim_start().starts_with("ERROR"))
        .map(|l| l.trim().to_string())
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

#[cfg(test)]
mod tests {
    use super::liggghts_error;
    use std::time::{Duration, SystemTime};

    /// The last ERROR line of a log written during the run; nothing from an older log or
    /// without one.
    #[test]
    fn the_error_line_of_a_liggghts_log() {
        let dir = std::env::temp_dir().join(format!("liggghts-log-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let log = dir.join("liggghts.log");
        let before = SystemTime::now() - Duration::from_secs(5);
        assert_eq!(liggghts_error(&log, before), None);
        std::fs::write(
            &log,
            "Created 1 atoms\nERROR: first (a.cpp:1)\nsome output\n ERROR: Lost atoms: original 2 current 1 (./src/thermo.cpp:389)\n",
        )
        .unwrap();
        assert_eq!(
            liggghts_error(&log, before).as_deref(),
            Some("ERROR: Lost atoms: original 2 current 1 (./src/thermo.cpp:389)")
        );
        let later = SystemTime::now() + Duration::from_secs(60);
        assert_eq!(liggghts_error(&log, later), None);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
