//! Checks before the work: output paths writable (and not overwritten
//! without `--force`), the memory a run needs against the machine's, the
//! time it will take, and a heartbeat on standard error while a long step
//! runs without a progress bar.

use particula::Plan;
use std::path::Path;
use std::sync::mpsc::{channel, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

type Error = Box<dyn std::error::Error>;

/// Checks that `path`, given to `flag`, can be written: not a folder, in a
/// folder that exists and takes new files, not an existing file unless
/// `force`. Nothing is written (a probe file is created and removed).
pub fn output_file(flag: &str, path: &Path, force: bool) -> Result<(), Error> {
    let shown = path.display();
    if path.is_dir() {
        return Err(format!("{flag} {shown}: is a folder, not a file name").into());
    }
    if path.exists() && !force {
        return Err(format!(
            "{flag} {shown}: the file exists (a previous run's output?); pass --force to overwrite it, or choose another name"
        )
        .into());
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !parent.is_dir() {
        return Err(format!(
            "{flag} {shown}: the folder {} does not exist (create it first, or choose another path)",
            parent.display()
        )
        .into());
    }
    writable(flag, path, parent)
}

/// Creates the frames folder `dir` (and its parents) and checks it takes
/// files; frames of an earlier run in it are not overwritten without
/// `force`.
pub fn frames_folder(dir: &Path, force: bool) -> Result<(), Error> {
    std::fs::create_dir_all(dir).map_err(|e| {
        format!(
            "--frames {}: cannot create the frames folder: {e}",
            dir.display()
        )
    })?;
    let first = dir.join("frame_00000.png");
    if first.exists() && !force {
        return Err(format!(
            "--frames {}: the folder holds frames of an earlier run ({}); pass --force to overwrite them, or choose another folder",
            dir.display(),
            first.display()
        )
        .into());
    }
    writable("--frames", dir, dir)
}

fn writable(flag: &str, path: &Path, folder: &Path) -> Result<(), Error> {
    let probe = folder.join(format!(".particula-probe-{}", std::process::id()));
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(format!(
            "{flag} {}: cannot write into the folder {}: {e}",
            path.display(),
            folder.display()
        )
        .into()),
    }
}

/// The memory a run may use (bytes): (available, total). The environment
/// variable `PARTICULA_MAX_MEMORY` (bytes) sets both — for a container
/// whose limit /proc/meminfo does not show, or a shared machine — else
/// they come from /proc/meminfo; `None` where neither is readable.
fn machine_memory() -> Option<(u64, u64)> {
    if let Some(v) = std::env::var("PARTICULA_MAX_MEMORY")
        .ok()
        .and_then(|v| v.trim().parse::<u64>().ok())
    {
        return Some((v, v));
    }
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let field = |name: &str| -> Option<u64> {
        let line = text.lines().find(|l| l.starts_with(name))?;
        let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
        Some(kib * 1024)
    };
    Some((field("MemAvailable:")?, field("MemTotal:")?))
}

/// Fraction of the available memory beyond which a run is refused (without
/// `--force`): the rest is the operating system's and other programs'.
pub const REFUSE_FRACTION: f64 = 0.9;
/// Fraction of the machine's memory beyond which the estimate is printed.
pub const NOTE_FRACTION: f64 = 0.25;

fn gib(b: u64) -> String {
    format!("{:.2} GiB", b as f64 / (1u64 << 30) as f64)
}

/// The memory check of a run of `plan` on backend `name`: the estimate
/// (the backend's own, [`particula::BackendInfo::memory`]) printed on stderr when it is more than
/// [`NOTE_FRACTION`] of the machine, an error with the figures when it is
/// more than [`REFUSE_FRACTION`] of what is available (unless `force`).
pub fn memory(plan: &Plan, name: &str, force: bool) -> Result<(), Error> {
    let m = plan.memory_estimate();
    // The plan is already allocated; the backend and a read-back copy of
    // positions and displacements (48 B per particle, in f64) are to come.
    // A name not compiled in is refused later, with its own error.
    let backend = particula::backend_info(name).map_or(m.host, |b| (b.memory)(plan));
    let need = backend + 48 * plan.len() as u64;
    let Some((avail, total)) = machine_memory() else {
        return Ok(());
    };
    let figures = format!(
        "backend `{name}` needs about {} more (plan {} already allocated); the machine has {} available of {}",
        gib(need),
        gib(m.plan),
        gib(avail),
        gib(total)
    );
    if need as f64 > REFUSE_FRACTION * avail as f64 && !force {
        return Err(format!(
            "not enough memory: {figures}; use a smaller scene, close other programs, or pass --force to try anyway"
        )
        .into());
    }
    if (need + m.plan) as f64 > NOTE_FRACTION * total as f64 {
        eprintln!("particula: memory: {figures}");
    }
    Ok(())
}

/// Seconds of a run beyond which its estimated duration is printed.
pub const LONG_RUN_S: f64 = 5.0;

/// Prints on stderr how long the run will take, from the time of its first
/// step, when that is more than [`LONG_RUN_S`].
pub fn time_estimate(first: Duration, steps: u64) {
    let total = first.as_secs_f64() * steps as f64;
    if total > LONG_RUN_S {
        eprintln!(
            "particula: about {total:.0} s for {steps} steps (the first took {:.3} s); Ctrl-C stops",
            first.as_secs_f64()
        );
    }
}

/// Says on stderr what the program is doing when one thing (a step, the
/// creation of a backend) has lasted [`Heartbeat::PERIOD`], and again every
/// period while it lasts: for runs without a progress bar, where one step
/// of a large scene can take minutes.
pub struct Heartbeat {
    doing: Arc<Mutex<(String, Instant)>>,
    stop: Option<Sender<()>>,
    thread: Option<JoinHandle<()>>,
}

impl Heartbeat {
    /// How long one thing lasts before a line is printed.
    pub const PERIOD: Duration = Duration::from_secs(5);

    /// Starts the heartbeat (`on` false: one that never prints).
    pub fn start(on: bool) -> Heartbeat {
        let doing = Arc::new(Mutex::new((String::from("starting"), Instant::now())));
        if !on {
            return Heartbeat {
                doing,
                stop: None,
                thread: None,
            };
        }
        let (tx, rx) = channel::<()>();
        let shared = Arc::clone(&doing);
        let thread = std::thread::spawn(move || {
            let mut said: Option<Instant> = None;
            loop {
                match rx.recv_timeout(Duration::from_millis(250)) {
                    Err(RecvTimeoutError::Timeout) => {
                        let Ok(g) = shared.lock() else { return };
                        let (what, since) = (g.0.clone(), g.1);
                        drop(g);
                        let last = said.filter(|t| *t > since).unwrap_or(since);
                        if last.elapsed() >= Self::PERIOD {
                            eprintln!(
                                "particula: {what} ({:.0} s so far)",
                                since.elapsed().as_secs_f64()
                            );
                            said = Some(Instant::now());
                        }
                    }
                    _ => return,
                }
            }
        });
        Heartbeat {
            doing,
            stop: Some(tx),
            thread: Some(thread),
        }
    }

    /// What the program is doing from now on.
    pub fn set(&self, what: impl Into<String>) {
        if let Ok(mut s) = self.doing.lock() {
            *s = (what.into(), Instant::now());
        }
    }
}

impl Drop for Heartbeat {
    fn drop(&mut self) {
        drop(self.stop.take());
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
