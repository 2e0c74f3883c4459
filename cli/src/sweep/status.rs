//! `nspg sweep status`: what each cell's folder says about it: done (a `summary.json`), running
//! (a fresh `heartbeat.json`), failed (an `exit.json` with a non-zero code, written by the pool
//! or the Slurm script), stale (started, no fresh heartbeat, no exit: killed) or not started.

use std::path::Path;

use super::Cell;
use nspg_agents::train::{HEARTBEAT_SECS, HeartbeatRecord, host_name, unix_now};

/// Whether a process with this id runs on this host (a zombie, killed but not yet reaped, does
/// not count).
fn pid_alive(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        // The state follows the command name's closing parenthesis: "pid (comm) S ...".
        Ok(stat) => stat.rsplit_once(')').and_then(|(_, rest)| rest.split_whitespace().next()).is_some_and(|st| st != "Z" && st != "X"),
        Err(_) => false,
    }
}

/// A heartbeat older than this many seconds means the cell's process is gone (the default of
/// `--stale-after`).
pub const DEFAULT_STALE_SECS: f64 = (6 * HEARTBEAT_SECS) as f64;

/// The state of one cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CellState {
    /// The run finished (`summary.json`).
    Done,
    /// A process is training it (fresh heartbeat).
    Running,
    /// Its last process exited with an error.
    Failed,
    /// Started, but its process is gone without an exit record (killed, node lost).
    Stale,
    /// No run in its folder yet.
    NotStarted,
}

impl CellState {
    /// The label printed by `nspg sweep status`.
    pub fn label(self) -> &'static str {
        match self {
            CellState::Done => "done",
            CellState::Running => "running",
            CellState::Failed => "failed",
            CellState::Stale => "stale",
            CellState::NotStarted => "not started",
        }
    }
}

/// What `exit.json` records: the exit code of a cell's last `nspg train`.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ExitRecord {
    /// The process's exit code (-1: killed by a signal).
    pub code: i32,
    /// Who ran it: `pool` or `slurm`.
    #[serde(default)]
    pub runner: String,
}

/// One cell's row of `nspg sweep status`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CellStatus {
    /// The cell's folder name.
    pub name: String,
    /// Its state.
    pub state: CellState,
    /// The last step a heartbeat or checkpoint recorded.
    pub step: Option<i64>,
    /// The last evaluation: (step, score).
    pub last_eval: Option<(i64, f64)>,
    /// Seconds since the last heartbeat.
    pub heartbeat_age: Option<f64>,
    /// A failed cell's last log lines.
    pub failure: Option<String>,
}

/// The last `n` non-empty lines of a file ("" when it cannot be read).
pub fn tail(path: &Path, n: usize) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    lines[lines.len().saturating_sub(n)..].join("\n")
}

/// What a failed run's log says about the failure: its last `Error:` message with the causes
/// under it (a backtrace left out), else the log's last lines.
pub fn failure_lines(log: &Path) -> String {
    let text = std::fs::read_to_string(log).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    match lines.iter().rposition(|l| l.starts_with("Error: ")) {
        Some(i) => lines[i..]
            .iter()
            .take_while(|l| !l.starts_with("Stack backtrace:"))
            .filter(|l| !l.trim().is_empty())
            .take(8)
            .copied()
            .collect::<Vec<_>>()
            .join("\n"),
        None => tail(log, 5),
    }
}

/// The last `eval/score` row of a metrics.jsonl.
pub fn last_eval(metrics: &Path) -> Option<(i64, f64)> {
    let text = std::fs::read_to_string(metrics).ok()?;
    text.lines()
        .rev()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .find_map(|r| Some((r["step"].as_i64()?, r.get("eval/score")?.as_f64()?)))
}

/// Reads a cell folder.
pub fn cell_status(out: &Path, cell: &Cell, stale_after: f64) -> CellStatus {
    let dir = out.join(&cell.name);
    let heartbeat: Option<HeartbeatRecord> = std::fs::read(dir.join("heartbeat.json")).ok().and_then(|b| serde_json::from_slice(&b).ok());
    let exit: Option<ExitRecord> = std::fs::read(dir.join("exit.json")).ok().and_then(|b| serde_json::from_slice(&b).ok());
    let age = heartbeat.as_ref().map(|h| (unix_now() - h.time).max(0.0));
    // On the host that wrote it, a heartbeat whose process is gone is stale at once.
    let gone = heartbeat.as_ref().is_some_and(|h| h.host == host_name() && !pid_alive(h.pid));
    let started = dir.join("config.toml").exists() || heartbeat.is_some() || exit.is_some();
    let state = if dir.join("summary.json").exists() {
        CellState::Done
    } else if age.is_some_and(|a| a <= stale_after) && exit.is_none() && !gone {
        CellState::Running
    } else if exit.as_ref().is_some_and(|e| e.code != 0) {
        CellState::Failed
    } else if started {
        CellState::Stale
    } else {
        CellState::NotStarted
    };
    let failure = (state == CellState::Failed).then(|| failure_lines(&dir.join("train.log")));
    CellStatus {
        name: cell.name.clone(),
        state,
        step: heartbeat.map(|h| h.step),
        last_eval: last_eval(&dir.join("metrics.jsonl")),
        heartbeat_age: age,
        failure,
    }
}

/// Every cell's status, in plan order.
pub fn sweep_status(out: &Path, stale_after: f64) -> anyhow::Result<Vec<CellStatus>> {
    let plan = super::read_plan(out)?;
    Ok(plan.cells.iter().map(|c| cell_status(out, c, stale_after)).collect())
}

/// The status table as text: a line per cell and a count per state.
pub fn format_status(rows: &[CellStatus]) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let width = rows.iter().map(|r| r.name.len()).max().unwrap_or(4).max(4);
    let _ = writeln!(s, "{:width$}  {:11}  {:>8}  {:>18}  heartbeat", "cell", "state", "step", "last eval");
    for r in rows {
        let step = r.step.map_or("-".into(), |v| v.to_string());
        let eval = r.last_eval.map_or("-".into(), |(st, v)| format!("{v:.1} @ {st}"));
        let hb = r.heartbeat_age.map_or("-".into(), |a| format!("{a:.0} s ago"));
        let _ = writeln!(s, "{:width$}  {:11}  {step:>8}  {eval:>18}  {hb}", r.name, r.state.label());
        if let Some(f) = r.failure.as_ref().filter(|f| !f.is_empty()) {
            for l in f.lines() {
                let _ = writeln!(s, "    | {l}");
            }
        }
    }
    let mut counts: Vec<String> = Vec::new();
    for st in [CellState::Done, CellState::Running, CellState::Failed, CellState::Stale, CellState::NotStarted] {
        let n = rows.iter().filter(|r| r.state == st).count();
        if n > 0 {
            counts.push(format!("{n} {}", st.label()));
        }
    }
    let _ = writeln!(s, "{} cells: {}", rows.len(), counts.join(", "));
    s
}
