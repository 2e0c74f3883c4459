//! `nspg sweep slurm`: one sbatch job-array script for a sweep (one array task per cell, each
//! running `nspg train … --resume` for its cell), submitted with `sbatch`. A requeued or
//! preempted task runs the same line again and resumes from the cell's last checkpoint.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;

use super::Plan;

/// Arguments of `nspg sweep slurm`.
#[derive(Debug, Clone, clap::Args)]
pub struct SweepSlurmArgs {
    /// The sweep file (TOML).
    pub file: PathBuf,
    /// The sweep's folder (on storage the compute nodes share).
    #[arg(long)]
    pub out: PathBuf,
    /// Slurm partition (`--partition`).
    #[arg(long)]
    pub partition: Option<String>,
    /// Time limit of each array task, HH:MM:SS or D-HH:MM:SS (`--time`).
    #[arg(long)]
    pub time: Option<String>,
    /// GPUs per task (`--gpus-per-task`).
    #[arg(long)]
    pub gpus_per_task: Option<u32>,
    /// CPUs per task (`--cpus-per-task`; also each cell's libtorch threads).
    #[arg(long, default_value_t = 1)]
    pub cpus_per_task: u32,
    /// Array tasks running at once (`--array=0-N%M`).
    #[arg(long)]
    pub max_parallel: Option<u32>,
    /// Any other sbatch option, written as an `#SBATCH` line (repeatable), e.g. --sbatch-arg=--mem=8G.
    #[arg(long = "sbatch-arg", value_name = "ARG", allow_hyphen_values = true)]
    pub sbatch_args: Vec<String>,
    /// Write the script without submitting it.
    #[arg(long)]
    pub dry_run: bool,
    /// The sbatch program (default `sbatch` on PATH).
    #[arg(long, default_value = "sbatch")]
    pub sbatch: String,
}

/// A word for a bash command line: as it is when it is plain, else single-quoted.
pub fn sh_quote(s: &str) -> String {
    if !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || "._+-/=:,@%".contains(c)) {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

/// Checks `--time` (Slurm's `[D-]HH:MM:SS`, or `MM`/`HH:MM:SS` spelled with digits).
fn check_time(t: &str) -> anyhow::Result<()> {
    let (days, rest) = t.split_once('-').unwrap_or(("0", t));
    let parts: Vec<&str> = rest.split(':').collect();
    let digits = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_digit());
    anyhow::ensure!(
        digits(days) && (1..=3).contains(&parts.len()) && parts.iter().all(|p| digits(p)),
        "--time {t}: expected HH:MM:SS or D-HH:MM:SS"
    );
    Ok(())
}

/// The sbatch script of a sweep whose folder is `out` (absolute), running `exe`.
pub fn script(plan: &Plan, out: &Path, exe: &Path, args: &SweepSlurmArgs) -> anyhow::Result<String> {
    anyhow::ensure!(!plan.cells.is_empty(), "the sweep has no cells");
    anyhow::ensure!(args.cpus_per_task >= 1, "--cpus-per-task must be at least 1");
    let mut s = String::from("#!/bin/bash\n");
    let name = out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "sweep".into());
    let mut sb = |line: String| {
        let _ = writeln!(s, "#SBATCH {line}");
    };
    sb(format!("--job-name={}", sh_quote(&format!("nspg-{name}"))));
    let last = plan.cells.len() - 1;
    sb(match args.max_parallel {
        Some(0) => anyhow::bail!("--max-parallel must be at least 1"),
        Some(m) => format!("--array=0-{last}%{m}"),
        None => format!("--array=0-{last}"),
    });
    sb(format!("--output={}", sh_quote(&out.join("slurm").join("%A_%a.out").display().to_string())));
    sb("--requeue".into());
    sb("--open-mode=append".into());
    sb("--ntasks=1".into());
    sb(format!("--cpus-per-task={}", args.cpus_per_task));
    if let Some(p) = &args.partition {
        sb(format!("--partition={}", sh_quote(p)));
    }
    if let Some(t) = &args.time {
        check_time(t)?;
        sb(format!("--time={t}"));
    }
    if let Some(g) = args.gpus_per_task {
        sb(format!("--gpus-per-task={g}"));
    }
    for a in &args.sbatch_args {
        anyhow::ensure!(a.starts_with('-') && !a.contains('\n'), "--sbatch-arg '{a}': expected one sbatch option such as --mem=8G");
        sb(sh_quote(a));
    }
    let _ = writeln!(s, "# Made by `nspg sweep slurm` from {} ({} cells).", sh_quote(&args.file.display().to_string()), plan.cells.len());
    let _ = writeln!(s, "# Each array task trains one cell; a requeued task resumes from its checkpoint.");
    s += "set -u\n";
    let _ = writeln!(s, "NSPG={}", sh_quote(&exe.display().to_string()));
    let _ = writeln!(s, "export OMP_NUM_THREADS={}", args.cpus_per_task);
    s += "case \"${SLURM_ARRAY_TASK_ID:?not a Slurm array task}\" in\n";
    for (i, c) in plan.cells.iter().enumerate() {
        let mut words: Vec<String> = c.train_args(out).iter().map(|a| sh_quote(a)).collect();
        words.extend(["--threads".into(), args.cpus_per_task.to_string()]);
        let _ = writeln!(s, "  {i}) CELL={}\n     ARGS=({}) ;;", sh_quote(&out.join(&c.name).display().to_string()), words.join(" "));
    }
    s += "  *) echo \"no cell for array task $SLURM_ARRAY_TASK_ID\" >&2; exit 2 ;;\nesac\n";
    s += r#"mkdir -p "$CELL"
if [ -f "$CELL/summary.json" ]; then echo "$CELL: done"; exit 0; fi
rm -f "$CELL/exit.json"
"$NSPG" "${ARGS[@]}" >>"$CELL/train.log" 2>&1
code=$?
printf '{"code": %d, "runner": "slurm", "job": "%s_%s"}\n' "$code" "${SLURM_ARRAY_JOB_ID:-}" "$SLURM_ARRAY_TASK_ID" >"$CELL/exit.json"
exit "$code"
"#;
    Ok(s)
}

/// Writes `OUT/sweep.sbatch` and, unless `--dry-run`, submits it; returns (script path, job id).
pub fn submit(args: &SweepSlurmArgs, exe: &Path) -> anyhow::Result<(PathBuf, Option<String>)> {
    let (_, plan) = super::load(&args.file)?;
    super::pool::check_datasets(&plan)?;
    let out = std::path::absolute(&args.out).with_context(|| format!("--out {}", args.out.display()))?;
    let text = script(&plan, &out, exe, args)?;
    super::write_plan(&out, &args.file, &plan)?;
    std::fs::create_dir_all(out.join("slurm")).with_context(|| format!("creating {}", out.join("slurm").display()))?;
    let path = out.join("sweep.sbatch");
    nspg_agents::checkpoint::write_atomic(&path, text.as_bytes())?;
    if args.dry_run {
        return Ok((path, None));
    }
    let output = std::process::Command::new(&args.sbatch).arg("--parsable").arg(&path).output().map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            anyhow::anyhow!(
                "{} not found: is Slurm installed here? Nothing was submitted; the script is {} (--dry-run writes it without submitting)",
                args.sbatch,
                path.display()
            )
        } else {
            anyhow::anyhow!("running {}: {e}; nothing was submitted (the script is {})", args.sbatch, path.display())
        }
    })?;
    let stdout = String::from_utf8_lossy(&output.stdout).trim().to_string();
    let stderr = String::from_utf8_lossy(&output.stderr).trim().to_string();
    anyhow::ensure!(
        output.status.success(),
        "{} refused {} ({}), nothing was submitted: {}",
        args.sbatch,
        path.display(),
        output.status,
        if stderr.is_empty() { &stdout } else { &stderr }
    );
    // --parsable prints "jobid" or "jobid;cluster".
    let id = stdout.split(';').next().unwrap_or("").trim().to_string();
    anyhow::ensure!(!id.is_empty() && id.chars().all(|c| c.is_ascii_digit()), "{} printed no job id: {stdout:?}", args.sbatch);
    Ok((path, Some(id)))
}
