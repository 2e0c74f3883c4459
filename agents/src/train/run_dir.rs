//! The run folder's lifecycle, apart from the training loop: whether a call starts, resumes or
//! replaces a run (`--resume`, `--force`), the staging folder a replacing run trains in until its
//! first checkpoint is safely written (then swapped in), the config check, and the heartbeat
//! that tells a running run from a killed one.

use std::fs;
use std::path::{Path, PathBuf};

use crate::Context as _;
use crate::checkpoint::write_atomic;
use crate::config::RunConfig;

/// A run folder as one `train` call uses it.
#[derive(Debug)]
pub struct RunDir {
    /// Where the run ends up (the folder asked for).
    final_dir: PathBuf,
    /// Where it is written now: the final folder, or the staging sibling of a replacing run
    /// until its first checkpoint.
    dir: PathBuf,
    /// The staging folder of a replacing run, while it is one.
    staging: Option<PathBuf>,
    /// Whether this call continues the run from its latest checkpoint.
    resume: bool,
    /// Whether the folder did not exist before this call.
    new_folder: bool,
}

impl RunDir {
    /// Decides how a call with `resume_asked` / `force` uses `run_dir` for `cfg`: without a
    /// checkpoint there is nothing to resume, so the run starts (a sweep cell never started, or
    /// killed before its first checkpoint), provided the folder holds no other run's config; a
    /// folder holding a run is an error without either flag. Nothing is written yet, but a stale
    /// staging folder of an earlier replacing call is removed.
    pub fn prepare(run_dir: &Path, cfg: &RunConfig, resume_asked: bool, force: bool) -> crate::Result<Self> {
        let existing = run_files(run_dir);
        let resume = resume_asked && has_checkpoint(run_dir, cfg)?;
        if !resume_asked && !force && !existing.is_empty() {
            crate::bail!(
                "{} already holds a run ({}); pass --resume to continue it or --force to replace it",
                run_dir.display(),
                existing.join(", ")
            );
        }
        // --force trains into a sibling folder and swaps it in after its first checkpoint, so the
        // old run is lost only once the new one has something to show.
        let replacing = force && !resume && !existing.is_empty();
        let staging = replacing.then(|| sibling(run_dir, "replacing"));
        if let Some(st) = &staging {
            let _ = fs::remove_dir_all(st);
        }
        let dir = staging.clone().unwrap_or_else(|| run_dir.to_path_buf());
        Ok(Self { final_dir: run_dir.to_path_buf(), dir, staging, resume, new_folder: !run_dir.exists() })
    }

    /// Whether this call continues the run from its latest checkpoint.
    pub fn resuming(&self) -> bool {
        self.resume
    }

    /// The folder the run is written to now.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// Makes the folder and writes `config.toml`, or, when resuming, checks that the saved one
    /// is `cfg`.
    pub fn create(&self, cfg: &RunConfig) -> crate::Result<()> {
        fs::create_dir_all(&self.dir).with_context(|| format!("creating {}", self.dir.display()))?;
        let cfg_path = self.dir.join("config.toml");
        if self.resume {
            let saved: RunConfig = toml::from_str(&fs::read_to_string(&cfg_path).context("resume: config.toml missing")?)?;
            let diff = config_diff(&saved, cfg)?;
            let grows = diff.len() == 1 && diff[0].starts_with("train.steps:") && cfg.train.steps > saved.train.steps;
            crate::ensure!(
                diff.is_empty() || grows,
                "resume: {} differs from the requested config in {} (only train.steps may change on resume, and only up)",
                cfg_path.display(),
                diff.join("; ")
            );
            if grows {
                // The run goes on to the new last step: it is not finished any more.
                let _ = fs::remove_file(self.dir.join("summary.json"));
                write_atomic(&cfg_path, toml::to_string_pretty(cfg)?.as_bytes())?;
            }
        } else {
            write_atomic(&cfg_path, toml::to_string_pretty(cfg)?.as_bytes())?;
        }
        Ok(())
    }

    /// After a start that failed before its first checkpoint: removes what this call made (a
    /// replacing run's staging folder, or a folder that did not exist before), so that the same
    /// command can be run again without `--force`. A resumed run, or a folder that was already
    /// there, is left as it is.
    pub fn abandon(&self) {
        if self.resume {
            return;
        }
        if self.staging.as_deref() == Some(self.dir.as_path()) || self.new_folder {
            let _ = fs::remove_dir_all(&self.dir);
        }
    }

    /// After a checkpoint `ck` was written: a replacing run's staging folder takes the old run's
    /// place (the heartbeat follows). Returns the checkpoint's path from now on.
    pub fn checkpointed(&mut self, ck: PathBuf, heartbeat: &Heartbeat) -> crate::Result<PathBuf> {
        match self.staging.take() {
            Some(st) if st == self.dir => {
                swap_in(&st, &self.final_dir)?;
                self.dir = self.final_dir.clone();
                heartbeat.move_to(&self.dir);
                Ok(ck.file_name().map(|n| self.dir.join("checkpoints").join(n)).unwrap_or(ck))
            }
            other => {
                self.staging = other;
                Ok(ck)
            }
        }
    }
}

/// Whether `run_dir` holds a checkpoint to resume from. Without one, a `config.toml` that differs
/// from `cfg` is an error: the folder belongs to another run.
fn has_checkpoint(run_dir: &Path, cfg: &RunConfig) -> crate::Result<bool> {
    if run_dir.join("checkpoints").join("latest").is_file() {
        return Ok(true);
    }
    let cfg_path = run_dir.join("config.toml");
    if cfg_path.exists() {
        let text = fs::read_to_string(&cfg_path).with_context(|| format!("reading {}", cfg_path.display()))?;
        let saved: RunConfig = toml::from_str(&text).with_context(|| format!("resume: {} is not a run config", cfg_path.display()))?;
        let diff = config_diff(&saved, cfg)?;
        crate::ensure!(
            diff.is_empty(),
            "resume: {} has no checkpoint yet, and its config.toml differs from the requested config in {} (another run's folder?)",
            run_dir.display(),
            diff.join("; ")
        );
    }
    Ok(false)
}

/// The fields in which two run configs differ, one `key: saved -> requested` line each (dotted
/// keys, in order).
pub fn config_diff(saved: &RunConfig, requested: &RunConfig) -> crate::Result<Vec<String>> {
    use crate::config::flatten_toml;
    let (mut a, mut b) = (std::collections::BTreeMap::new(), std::collections::BTreeMap::new());
    flatten_toml("", &toml::Value::try_from(saved)?, &mut a);
    flatten_toml("", &toml::Value::try_from(requested)?, &mut b);
    let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
    let none = "(none)".to_string();
    Ok(keys
        .into_iter()
        .filter(|k| a.get(*k) != b.get(*k))
        .map(|k| format!("{k}: {} -> {}", a.get(k).unwrap_or(&none), b.get(k).unwrap_or(&none)))
        .collect())
}

/// Seconds between two heartbeats of a running `train` (`heartbeat.json` in its run folder).
pub const HEARTBEAT_SECS: u64 = 10;

/// What `heartbeat.json` says: a running `train` rewrites it every [`HEARTBEAT_SECS`], so an old
/// one tells a killed run from a running one (`nspg sweep status`).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct HeartbeatRecord {
    /// Seconds since the Unix epoch at the write.
    pub time: f64,
    /// The last step done.
    pub step: i64,
    /// The process id of the run.
    pub pid: u32,
    /// The host it runs on.
    pub host: String,
}

/// The host name (for heartbeats), `unknown` where the kernel does not say.
pub fn host_name() -> String {
    fs::read_to_string("/proc/sys/kernel/hostname").map(|s| s.trim().to_string()).unwrap_or_else(|_| "unknown".into())
}

/// Seconds since the Unix epoch.
pub fn unix_now() -> f64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs_f64()).unwrap_or(0.0)
}

/// The heartbeat thread's state: (run folder, last step, stop), and the condvar that wakes it.
type HeartbeatShared = std::sync::Arc<(std::sync::Mutex<(PathBuf, i64, bool)>, std::sync::Condvar)>;

/// A thread that rewrites `heartbeat.json` every [`HEARTBEAT_SECS`] (also during a long
/// evaluation) until dropped.
#[derive(Debug)]
pub struct Heartbeat {
    shared: HeartbeatShared,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Heartbeat {
    /// Starts beating into `dir` at `step`.
    pub fn start(dir: &Path, step: i64) -> Self {
        let shared: HeartbeatShared =
            std::sync::Arc::new((std::sync::Mutex::new((dir.to_path_buf(), step, false)), std::sync::Condvar::new()));
        let s = shared.clone();
        let thread = std::thread::Builder::new()
            .name("nspg-heartbeat".into())
            .spawn(move || {
                let (lock, cv) = &*s;
                let host = host_name();
                let mut g = lock.lock().unwrap_or_else(|e| e.into_inner());
                // One last write after the stop, so the file records the last step.
                loop {
                    let rec = HeartbeatRecord { time: unix_now(), step: g.1, pid: std::process::id(), host: host.clone() };
                    if let Ok(bytes) = serde_json::to_vec(&rec) {
                        // A heartbeat that cannot be written only makes the run look stale.
                        let _ = write_atomic(&g.0.join("heartbeat.json"), &bytes);
                    }
                    if g.2 {
                        break;
                    }
                    g = cv.wait_timeout(g, std::time::Duration::from_secs(HEARTBEAT_SECS)).unwrap_or_else(|e| e.into_inner()).0;
                }
            })
            .ok();
        Self { shared, thread }
    }

    /// Records the last step done.
    pub fn step(&self, step: i64) {
        self.shared.0.lock().unwrap_or_else(|e| e.into_inner()).1 = step;
    }

    /// Beats into `dir` from now on.
    fn move_to(&self, dir: &Path) {
        self.shared.0.lock().unwrap_or_else(|e| e.into_inner()).0 = dir.to_path_buf();
    }
}

impl Drop for Heartbeat {
    fn drop(&mut self) {
        self.shared.0.lock().unwrap_or_else(|e| e.into_inner()).2 = true;
        self.shared.1.notify_all();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The files of a run that `run_dir` already holds (empty for a new or empty folder).
fn run_files(run_dir: &Path) -> Vec<String> {
    ["config.toml", "metrics.jsonl", "checkpoints", "summary.json", "run.jsonl"]
        .iter()
        .filter(|f| run_dir.join(f).exists())
        .map(|f| f.to_string())
        .collect()
}

/// `DIR` → `.DIR.<tag>` beside it.
fn sibling(dir: &Path, tag: &str) -> PathBuf {
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "run".into());
    dir.with_file_name(format!(".{name}.{tag}"))
}

/// Replaces `dst` (an old run) by `staged` (the new run, which has a checkpoint now): the old
/// folder is moved aside first and removed only after the new one is in place.
fn swap_in(staged: &Path, dst: &Path) -> crate::Result<()> {
    let trash = sibling(dst, "old");
    let _ = fs::remove_dir_all(&trash);
    fs::rename(dst, &trash).with_context(|| format!("moving the old run {} aside", dst.display()))?;
    fs::rename(staged, dst).with_context(|| format!("moving the new run into {}", dst.display()))?;
    fs::remove_dir_all(&trash).with_context(|| format!("removing the old run {}", trash.display()))?;
    Ok(())
}
