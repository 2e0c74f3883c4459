//! `nspg sweep run`: a bounded local process pool. Each cell is one `nspg train … --resume`
//! child (output appended to the cell's `train.log`, exit code to its `exit.json`); finished
//! cells are skipped and killed ones resume from their last checkpoint, so re-running the same
//! command after a crash or a restart loses at most one checkpoint interval per cell.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::Context;

use super::status::{CellState, DEFAULT_STALE_SECS, ExitRecord, cell_status, failure_lines, last_eval};
use super::{Cell, Plan};
use nspg_agents::checkpoint::write_atomic;
use nspg_agents::train::{HeartbeatRecord, host_name, unix_now};

/// Arguments of `nspg sweep run`.
#[derive(Debug, Clone, clap::Args)]
pub struct SweepRunArgs {
    /// The sweep file (TOML).
    pub file: PathBuf,
    /// The sweep's folder: one run folder per cell, plus cells.json and a copy of the file.
    #[arg(long)]
    pub out: PathBuf,
    /// Cells trained at the same time.
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// libtorch threads of each cell (default: the cores divided by --jobs, at least 1).
    #[arg(long)]
    pub threads_per_job: Option<i32>,
    /// Train only the cells of this task (repeatable; the task id or its `name`): a sweep run
    /// in parts, e.g. while another task's dataset is still being made. The plan in the folder
    /// stays the whole sweep, so `status` and `report` see every cell.
    #[arg(long = "task")]
    pub tasks: Vec<String>,
}

/// Checks that every cell's dataset exists (before anything starts), naming every missing one.
pub fn check_datasets(plan: &Plan) -> anyhow::Result<()> {
    let mut missing: Vec<String> = Vec::new();
    for c in &plan.cells {
        let line = format!("task {}: dataset {} does not exist", c.task, c.dataset.display());
        if !c.dataset.exists() && !missing.contains(&line) {
            missing.push(line);
        }
    }
    match missing.as_slice() {
        [] => Ok(()),
        [one] => anyhow::bail!("{one}"),
        many => anyhow::bail!("{} datasets are missing:\n  {}", many.len(), many.join("\n  ")),
    }
}

/// The cells of `tasks` (task ids or task names), all cells when `tasks` is empty; a name that
/// matches no task is an error listing the sweep's tasks.
pub fn select_tasks(plan: &Plan, tasks: &[String]) -> anyhow::Result<Plan> {
    if tasks.is_empty() {
        return Ok(plan.clone());
    }
    let matches = |c: &Cell, t: &str| c.task == t || c.name.strip_prefix(t).is_some_and(|rest| rest.starts_with(&format!("-{}", c.algo)));
    for t in tasks {
        if !plan.cells.iter().any(|c| matches(c, t)) {
            let mut known: Vec<&str> = plan.cells.iter().map(|c| c.task.as_str()).collect();
            known.dedup();
            anyhow::bail!("--task {t}: the sweep has no such task (its tasks: {})", known.join(", "));
        }
    }
    Ok(Plan { cells: plan.cells.iter().filter(|c| tasks.iter().any(|t| matches(c, t))).cloned().collect() })
}

/// What a pool run did.
#[derive(Debug, Clone, Default)]
pub struct PoolSummary {
    /// Cells trained to the end by this call.
    pub finished: Vec<String>,
    /// Cells skipped because they were already done.
    pub skipped_done: Vec<String>,
    /// Cells skipped because another process is training them.
    pub skipped_running: Vec<String>,
    /// Cells whose run failed.
    pub failed: Vec<String>,
}

struct Running {
    cell: Cell,
    child: Child,
    started: Instant,
}

fn spawn(exe: &Path, out: &Path, cell: &Cell, threads: i32) -> anyhow::Result<Child> {
    let dir = out.join(&cell.name);
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let _ = std::fs::remove_file(dir.join("exit.json"));
    let log_path = dir.join("train.log");
    let log =
        std::fs::OpenOptions::new().create(true).append(true).open(&log_path).with_context(|| format!("opening {}", log_path.display()))?;
    let err = log.try_clone()?;
    let child = Command::new(exe)
        .args(cell.train_args(out))
        .args(["--threads", &threads.to_string()])
        .env("OMP_NUM_THREADS", threads.to_string())
        .stdin(Stdio::null())
        .stdout(log)
        .stderr(err)
        .spawn()
        .with_context(|| format!("starting {} for cell {}", exe.display(), cell.name))?;
    // Claim the cell at once with the child's heartbeat (the child rewrites it once its data is
    // loaded), so a second pool on the same folder does not start it too.
    let hb = dir.join("heartbeat.json");
    let step = std::fs::read(&hb).ok().and_then(|b| serde_json::from_slice::<HeartbeatRecord>(&b).ok()).map_or(0, |h| h.step);
    let rec = HeartbeatRecord { time: unix_now(), step, pid: child.id(), host: host_name() };
    write_atomic(&hb, &serde_json::to_vec(&rec)?)?;
    Ok(child)
}

/// Runs the sweep `file` in `out` with at most `jobs` cells at once, printing a line per cell.
pub fn run_pool(args: &SweepRunArgs, exe: &Path) -> anyhow::Result<PoolSummary> {
    anyhow::ensure!(args.jobs >= 1, "--jobs {}: must be at least 1", args.jobs);
    let threads = match args.threads_per_job {
        Some(t) => {
            anyhow::ensure!(t >= 1, "--threads-per-job {t}: must be at least 1");
            t
        }
        None => (std::thread::available_parallelism().map_or(1, |n| n.get()) / args.jobs).max(1) as i32,
    };
    let (_, plan) = super::load(&args.file)?;
    let part = select_tasks(&plan, &args.tasks)?;
    check_datasets(&part)?;
    let out = std::path::absolute(&args.out).with_context(|| format!("--out {}", args.out.display()))?;
    super::write_plan(&out, &args.file, &plan)?;
    let mut summary = PoolSummary::default();
    let mut todo: std::collections::VecDeque<Cell> = std::collections::VecDeque::new();
    for c in &part.cells {
        let st = cell_status(&out, c, DEFAULT_STALE_SECS);
        match st.state {
            CellState::Done => summary.skipped_done.push(c.name.clone()),
            CellState::Running => {
                eprintln!("{}: running elsewhere (heartbeat {:.0} s ago), skipped", c.name, st.heartbeat_age.unwrap_or(0.0));
                summary.skipped_running.push(c.name.clone());
            }
            _ => todo.push_back(c.clone()),
        }
    }
    let total = todo.len();
    eprintln!(
        "sweep {}: {} cells{}, {} done, {} running elsewhere, {total} to run ({} at a time, {threads} thread(s) each)",
        out.display(),
        part.cells.len(),
        if part.cells.len() < plan.cells.len() { format!(" of {} (--task)", plan.cells.len()) } else { String::new() },
        summary.skipped_done.len(),
        summary.skipped_running.len(),
        args.jobs
    );
    let mut running: Vec<Running> = Vec::new();
    let mut ended = 0usize;
    while !todo.is_empty() || !running.is_empty() {
        while running.len() < args.jobs {
            let Some(cell) = todo.pop_front() else { break };
            // Another pool on the same folder may have taken the cell since the plan was read.
            let st = cell_status(&out, &cell, DEFAULT_STALE_SECS);
            if matches!(st.state, CellState::Done | CellState::Running) {
                eprintln!("{}: {} elsewhere in the meantime, skipped", cell.name, st.state.label());
                if st.state == CellState::Done { &mut summary.skipped_done } else { &mut summary.skipped_running }.push(cell.name);
                ended += 1;
                continue;
            }
            let child = spawn(exe, &out, &cell, threads)?;
            running.push(Running { cell, child, started: Instant::now() });
        }
        let mut i = 0;
        while i < running.len() {
            match running[i].child.try_wait()? {
                None => i += 1,
                Some(status) => {
                    let r = running.swap_remove(i);
                    let code = status.code().unwrap_or(-1);
                    let dir = out.join(&r.cell.name);
                    write_atomic(&dir.join("exit.json"), &serde_json::to_vec(&ExitRecord { code, runner: "pool".into() })?)?;
                    ended += 1;
                    let secs = r.started.elapsed().as_secs_f64();
                    if code == 0 {
                        let score = last_eval(&dir.join("metrics.jsonl")).map_or("-".into(), |(_, v)| format!("{v:.1}"));
                        eprintln!("[{ended}/{total}] done   {} (last eval {score}, {secs:.0} s)", r.cell.name);
                        summary.finished.push(r.cell.name);
                    } else {
                        eprintln!(
                            "[{ended}/{total}] failed {} (exit {code}, {secs:.0} s): {}",
                            r.cell.name,
                            failure_lines(&dir.join("train.log")).lines().next().unwrap_or("")
                        );
                        summary.failed.push(r.cell.name);
                    }
                }
            }
        }
        if !running.is_empty() {
            std::thread::sleep(Duration::from_millis(100));
        }
    }
    if !summary.failed.is_empty() {
        anyhow::bail!(
            "{} of {total} cells failed: {} (each cell's output is in {}/CELL/train.log; `nspg sweep status {}` shows their last lines)",
            summary.failed.len(),
            summary.failed.join(", "),
            out.display(),
            out.display()
        );
    }
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_missing_dataset_is_named_once() {
        let tmp = tempfile::tempdir().expect("tmp");
        let have = tmp.path().join("have.hdf5");
        std::fs::write(&have, b"x").expect("write");
        let text = format!(
            "algos = [\"bc\"]\nseeds = [0, 1]\n[[tasks]]\ntask = \"hopper-medium-v2\"\ndataset = \"{}\"\n[[tasks]]\ntask = \
             \"walker2d-medium-v2\"\ndataset = \"{}\"\n[[tasks]]\ntask = \"halfcheetah-medium-v2\"\ndataset = \"{}\"\n",
            tmp.path().join("a.hdf5").display(),
            have.display(),
            tmp.path().join("c.hdf5").display()
        );
        let plan = super::super::plan(&toml::from_str(&text).expect("toml")).expect("plan");
        let err = check_datasets(&plan).expect_err("two are missing").to_string();
        assert!(err.starts_with("2 datasets are missing"), "{err}");
        assert_eq!(err.matches("a.hdf5").count() + err.matches("c.hdf5").count(), 2, "{err}");
        assert!(err.contains("task hopper-medium-v2") && err.contains("task halfcheetah-medium-v2") && !err.contains("have.hdf5"), "{err}");
        // Run in parts: only the task whose data exists.
        let part = select_tasks(&plan, &["walker2d-medium-v2".into()]).expect("a task of the sweep");
        assert_eq!(part.cells.len(), 2);
        check_datasets(&part).expect("its dataset exists");
        let e = select_tasks(&plan, &["hopper-random-v2".into()]).expect_err("not in the sweep").to_string();
        assert!(e.contains("no such task") && e.contains("walker2d-medium-v2"), "{e}");
    }
}
