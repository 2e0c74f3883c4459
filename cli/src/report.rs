//! `nspg report`: finished runs (any folder holding a run's `config.toml`, found under the given
//! folders) as the paper's tables: per task × algorithm (× the overrides that vary), the mean ±
//! standard deviation over seeds of the final score, the number of seeds and the paper's number
//! beside it; as Markdown, CSV and JSON, with learning curves and ablation plots as PNG.
//!
//! Run folders are read field by field (not as today's config struct), so folders written by any
//! earlier version of the suite are read too; one that lacks a field the report needs is skipped
//! with a line naming the field.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;

use crate::plot::{MeanStdSeries, Spread, mean_std_chart};
use crate::table::Table;
use nspg_envs::stats::Divisor;

/// Arguments of `nspg report`.
#[derive(Debug, Clone, clap::Args)]
pub struct ReportArgs {
    /// Folders holding run folders (a sweep's --out, runs/, or single runs).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Where report.md, report.csv, report.json and the figures go.
    #[arg(long, default_value = "report")]
    pub out: PathBuf,
}

/// Config fields that do not change what a run learns: runs differing only in these are seeds
/// of the same variant.
const NOT_A_VARIANT: &[&str] = &["train.seed", "train.threads", "train.cuda_if_available", "train.log_every", "train.checkpoint_every"];

/// One run folder as the report reads it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunRecord {
    /// Its folder.
    pub dir: PathBuf,
    /// `train.task` (an env id).
    pub task: String,
    /// The task as the report names it: OGBench's combined name
    /// (`cube-single-play-singletask-task2-v0`) when the run's dataset file is OGBench data of its
    /// env ([`ogbench_task_name`]), else `train.task`.
    pub label: String,
    /// `agent.algo`.
    pub algo: String,
    /// `train.seed`.
    pub seed: u64,
    /// The final score (`summary.json`); None while the run is unfinished.
    pub final_score: Option<f64>,
    /// (step, score) evaluations.
    pub evals: Vec<(i64, f64)>,
    /// The last logged training metrics (`losses/*`, `stats/*`).
    pub last_metrics: BTreeMap<String, f64>,
    /// The config flattened to dotted keys.
    #[serde(skip)]
    pub flat: BTreeMap<String, String>,
}

/// The training diagnostics the report shows beside the scores (mean over a row's runs of each
/// run's last logged value): how strong the guidance is against the BC term, the critic's value
/// of the data's actions and of the policy's, DAC's η, and the BC loss.
pub const DIAGNOSTICS: &[&str] = &[
    "stats/guidance_to_bc",
    "stats/g_abs",
    "stats/g_abs_k1",
    "stats/q_data",
    "stats/q_policy",
    "stats/eta",
    "losses/bc",
    "losses/critic",
    "losses/distill",
    "losses/actor",
];

/// The OGBench name of a run's task, `<env head>-<data kind><env tail>`, where `dataset` is the
/// OGBench file of the env `task` names: `cube-single-singletask-task2-v0` trained on
/// `…/cube-single-play-v0.npz` is `cube-single-play-singletask-task2-v0`, so the report's task
/// column says which data (play or noisy, navigate or stitch) a row was trained on. Only a name that
/// splits back into the same env and dataset ([`nspg_agents::config::split_ogbench_task`]) is given.
pub fn ogbench_task_name(task: &str, dataset: &Path) -> Option<String> {
    let file = dataset.file_name()?.to_str()?;
    let stem = [".npz", ".hdf5", ".h5"].iter().find_map(|ext| file.strip_suffix(ext))?;
    let data_head = stem.strip_suffix("-v0")?;
    let (env_head, tail) = match task.find("-singletask") {
        Some(i) => (&task[..i], &task[i..]),
        None => (task.strip_suffix("-v0")?, "-v0"),
    };
    data_head.strip_prefix(env_head).filter(|kind| !kind.is_empty())?;
    let name = format!("{data_head}{tail}");
    let (env, data) = nspg_agents::config::split_ogbench_task(&name)?;
    (env == task && data == stem).then_some(name)
}

/// Reads one run folder, naming the first field it lacks.
pub fn read_run(dir: &Path) -> anyhow::Result<RunRecord> {
    let cfg_path = dir.join("config.toml");
    let text = std::fs::read_to_string(&cfg_path).with_context(|| format!("reading {}", cfg_path.display()))?;
    let cfg: toml::Value =
        text.parse::<toml::Table>().map(toml::Value::Table).with_context(|| format!("{} is not TOML", cfg_path.display()))?;
    let field = |path: &str| -> anyhow::Result<&toml::Value> {
        path.split('.').try_fold(&cfg, |v, k| v.get(k)).with_context(|| format!("{} lacks {path}", cfg_path.display()))
    };
    let task = field("train.task")?.as_str().with_context(|| format!("{}: train.task is not a string", cfg_path.display()))?.to_string();
    let algo = field("agent.algo")?.as_str().with_context(|| format!("{}: agent.algo is not a string", cfg_path.display()))?.to_string();
    let seed = field("train.seed")?.as_integer().and_then(|s| u64::try_from(s).ok());
    let seed = seed.with_context(|| format!("{}: train.seed is not a non-negative integer", cfg_path.display()))?;
    let mut flat = BTreeMap::new();
    nspg_agents::config::flatten_toml("", &cfg, &mut flat);
    let dataset = cfg.get("train").and_then(|t| t.get("dataset")).and_then(toml::Value::as_str).map(Path::new);
    let label = dataset.and_then(|d| ogbench_task_name(&task, d)).unwrap_or_else(|| task.clone());
    let summary_path = dir.join("summary.json");
    let summary: Option<serde_json::Value> = match std::fs::read(&summary_path) {
        Ok(b) => Some(serde_json::from_slice(&b).with_context(|| format!("{} is not JSON", summary_path.display()))?),
        Err(_) => None,
    };
    let final_score = match &summary {
        Some(s) => Some(
            s.get("final_score").with_context(|| format!("{} lacks final_score", summary_path.display()))?.as_f64().unwrap_or(f64::NAN),
        ),
        None => None,
    };
    let rows: Vec<serde_json::Value> = std::fs::read_to_string(dir.join("metrics.jsonl"))
        .unwrap_or_default()
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .collect();
    let mut evals: Vec<(i64, f64)> = rows.iter().filter_map(|r| Some((r["step"].as_i64()?, r.get("eval/score")?.as_f64()?))).collect();
    let last_metrics: BTreeMap<String, f64> = rows
        .iter()
        .rev()
        .find_map(|r| r.get("losses/bc").is_some().then(|| r.as_object()))
        .flatten()
        .map(|o| {
            o.iter()
                .filter(|(k, _)| k.starts_with("stats/") || k.starts_with("losses/"))
                .filter_map(|(k, v)| Some((k.clone(), v.as_f64()?)))
                .collect()
        })
        .unwrap_or_default();
    if let Some(list) = summary.as_ref().and_then(|s| s["evals"].as_array()).filter(|_| evals.is_empty()) {
        evals = list.iter().filter_map(|p| Some((p.get(0)?.as_i64()?, p.get(1)?.as_f64()?))).collect();
    }
    Ok(RunRecord { dir: dir.to_path_buf(), task, label, algo, seed, final_score, evals, last_metrics, flat })
}

/// Every folder under `root` (itself included) that holds a `config.toml`, checkpoints and
/// hidden folders left out.
pub fn find_runs(root: &Path) -> anyhow::Result<Vec<PathBuf>> {
    anyhow::ensure!(root.is_dir(), "{} is not a folder", root.display());
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        if d.join("config.toml").is_file() {
            out.push(d.clone());
            continue;
        }
        let mut subs: Vec<PathBuf> = std::fs::read_dir(&d)
            .with_context(|| format!("reading {}", d.display()))?
            .filter_map(|e| e.ok())
            .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
            .map(|e| e.path())
            .filter(|p| p.file_name().is_some_and(|n| !n.to_string_lossy().starts_with('.') && n != "checkpoints"))
            .collect();
        subs.sort();
        stack.extend(subs.into_iter().rev());
    }
    out.sort();
    Ok(out)
}

/// The paper's final score for (task, algo), where agents.md §6.6 lists it (NSAC and DAC;
/// D4RL-normalised, AntMaze v0 ×100, OGBench visual success %).
pub fn paper_score(task: &str, algo: &str) -> Option<f64> {
    let (nsac, dac) = match task {
        "halfcheetah-medium-v2" => (64.9, 59.1),
        "hopper-medium-v2" => (103.7, 101.2),
        "walker2d-medium-v2" => (97.6, 96.8),
        "halfcheetah-medium-replay-v2" => (59.4, 55.0),
        "hopper-medium-replay-v2" => (104.5, 103.1),
        "walker2d-medium-replay-v2" => (98.0, 96.8),
        "halfcheetah-medium-expert-v2" => (104.4, 99.1),
        "hopper-medium-expert-v2" => (113.0, 111.7),
        "walker2d-medium-expert-v2" => (116.1, 113.6),
        "antmaze-medium-play-v0" => (92.4, 85.8),
        "antmaze-medium-diverse-v0" => (89.0, 84.0),
        "antmaze-large-play-v0" => (77.8, 50.3),
        "antmaze-large-diverse-v0" => (78.0, 55.3),
        "visual-cube-single-singletask-task1-v0" => (88.0, 83.7),
        "visual-cube-double-singletask-task1-v0" => (36.0, 34.0),
        "visual-puzzle-3x3-singletask-task1-v0" => (100.0, 98.2),
        "visual-puzzle-4x4-singletask-task1-v0" => (47.5, 40.0),
        _ => return None,
    };
    match algo {
        "nsac" => Some(nsac),
        "dac" => Some(dac),
        _ => None,
    }
}

/// A published number for (task, algo) and where it comes from: the NSAC paper's tables for NSAC
/// and DAC ([`paper_score`]) and for the baselines where it lists them (its visual table credits
/// FQL's evaluations; its AntMaze FQL column is FQL's D4RL v2 number), and FQL's paper (Table 2)
/// for the state cube-single tasks (the mean of cube-single's five tasks, so a single task is
/// compared with an average; FQL's BC is a Gaussian policy, the suite's `bc` diffusion BC).
pub fn published_score(task: &str, algo: &str) -> Option<(f64, &'static str)> {
    if let Some(v) = paper_score(task, algo) {
        return Some((v, "NSAC paper"));
    }
    let cube_single = task.strip_prefix("cube-single-singletask").is_some_and(|t| t == "-v0" || t.starts_with("-task"));
    if cube_single {
        let v = match algo {
            "bc" => 5.0,
            "iql" => 83.0,
            "rebrac" => 91.0,
            "fql" => 96.0,
            _ => return None,
        };
        return Some((v, "FQL paper Table 2 (mean of 5 tasks; its BC is Gaussian)"));
    }
    let visual = match (task, algo) {
        ("visual-cube-single-singletask-task1-v0", "iql") => 70.0,
        ("visual-cube-single-singletask-task1-v0", "rebrac") => 83.0,
        ("visual-cube-single-singletask-task1-v0", "fql") => 81.0,
        ("visual-cube-double-singletask-task1-v0", "iql") => 34.0,
        ("visual-cube-double-singletask-task1-v0", "rebrac") => 4.0,
        ("visual-cube-double-singletask-task1-v0", "fql") => 21.0,
        ("visual-puzzle-3x3-singletask-task1-v0", "iql") => 7.0,
        ("visual-puzzle-3x3-singletask-task1-v0", "rebrac") => 88.0,
        ("visual-puzzle-3x3-singletask-task1-v0", "fql") => 94.0,
        ("visual-puzzle-4x4-singletask-task1-v0", "iql") => 0.0,
        ("visual-puzzle-4x4-singletask-task1-v0", "rebrac") => 26.0,
        ("visual-puzzle-4x4-singletask-task1-v0", "fql") => 33.0,
        _ => f64::NAN,
    };
    if !visual.is_nan() {
        return Some((visual, "NSAC paper Table 2 (FQL's evaluations)"));
    }
    let antmaze = match (task, algo) {
        ("antmaze-medium-play-v0", "fql") => 72.0,
        ("antmaze-medium-diverse-v0", "fql") => 68.0,
        ("antmaze-large-play-v0", "fql") => 42.0,
        ("antmaze-large-diverse-v0", "fql") => 48.0,
        _ => return None,
    };
    Some((antmaze, "NSAC paper Table 1 (FQL's D4RL v2 number)"))
}

/// One row of the report: a task × algorithm × variant over its seeds.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ReportRow {
    /// The task, as [`RunRecord::label`] names it.
    pub task: String,
    /// The algorithm.
    pub algo: String,
    /// The varied overrides of this row, `KEY=VALUE` (empty when nothing varies).
    pub variant: Vec<String>,
    /// Mean final score over finished seeds.
    pub mean: Option<f64>,
    /// Sample standard deviation over finished seeds (n − 1; 0 for one seed).
    pub std: Option<f64>,
    /// Finished seeds.
    pub seeds: usize,
    /// Runs not finished yet (left out of mean and std).
    pub unfinished: usize,
    /// The published number, where listed ([`published_score`]).
    pub paper: Option<f64>,
    /// Where that number comes from.
    pub paper_source: Option<String>,
    /// The run folders.
    pub runs: Vec<PathBuf>,
    /// [`DIAGNOSTICS`]: the mean over the finished runs (all runs while none has finished) of
    /// each one's last logged value, where logged.
    pub diagnostics: BTreeMap<String, f64>,
}

/// Mean and sample standard deviation over seeds (`n − 1`).
pub fn mean_std(xs: &[f64]) -> (f64, f64) {
    nspg_envs::stats::mean_std(xs, Divisor::Sample)
}

/// The keys whose values differ among `runs` (seeds and bookkeeping left out).
fn varied_keys(runs: &[&RunRecord]) -> Vec<String> {
    let keys: BTreeSet<&String> = runs.iter().flat_map(|r| r.flat.keys()).collect();
    keys.into_iter()
        .filter(|k| !NOT_A_VARIANT.contains(&k.as_str()))
        .filter(|k| runs.iter().map(|r| r.flat.get(*k)).collect::<BTreeSet<_>>().len() > 1)
        .cloned()
        .collect()
}

/// The report's rows: runs grouped by task, algorithm and the values of their varied keys.
pub fn rows(runs: &[RunRecord]) -> Vec<ReportRow> {
    let mut by_ta: BTreeMap<(&str, &str, &str), Vec<&RunRecord>> = BTreeMap::new();
    for r in runs {
        by_ta.entry((&r.label, &r.task, &r.algo)).or_default().push(r);
    }
    let mut out = Vec::new();
    for ((label, task, algo), group) in by_ta {
        let keys = varied_keys(&group);
        // The published OGBench numbers are for the play data: a row named by other data has none.
        let published = published_score(task, algo).filter(|_| label == task || label.contains("-play-"));
        let mut variants: BTreeMap<Vec<String>, Vec<&RunRecord>> = BTreeMap::new();
        for r in group {
            let v: Vec<String> = keys.iter().map(|k| format!("{k}={}", r.flat.get(k).map_or("(unset)", String::as_str))).collect();
            variants.entry(v).or_default().push(r);
        }
        for (variant, rs) in variants {
            let scores: Vec<f64> = rs.iter().filter_map(|r| r.final_score).filter(|s| s.is_finite()).collect();
            let (mean, std) = if scores.is_empty() {
                (None, None)
            } else {
                let (m, s) = mean_std(&scores);
                (Some(m), Some(s))
            };
            out.push(ReportRow {
                task: label.to_string(),
                algo: algo.to_string(),
                variant,
                mean,
                std,
                seeds: scores.len(),
                unfinished: rs.iter().filter(|r| r.final_score.is_none()).count(),
                paper: published.map(|p| p.0),
                paper_source: published.map(|p| p.1.to_string()),
                runs: rs.iter().map(|r| r.dir.clone()).collect(),
                diagnostics: DIAGNOSTICS
                    .iter()
                    .filter_map(|k| {
                        // The runs the score is over (the finished ones), else all of them.
                        let finished = rs.iter().any(|r| r.final_score.is_some());
                        let vs: Vec<f64> = rs
                            .iter()
                            .filter(|r| !finished || r.final_score.is_some())
                            .filter_map(|r| r.last_metrics.get(*k).copied())
                            .filter(|v| v.is_finite())
                            .collect();
                        (!vs.is_empty()).then(|| (k.to_string(), vs.iter().sum::<f64>() / vs.len() as f64))
                    })
                    .collect(),
            });
        }
    }
    out
}

/// A diagnostic value in a table: three decimals in [0.01, 10⁴), else scientific.
fn short(v: f64) -> String {
    if v == 0.0 || (0.01..1e4).contains(&v.abs()) { format!("{v:.3}") } else { format!("{v:.2e}") }
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{x:.1}"))
}

/// A file-name-safe form of a label.
fn slug(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || "._-".contains(c) { c } else { '_' }).collect()
}

/// The learning curves of one task: per line (algorithm and variant), (step, mean, std).
pub type Curves = BTreeMap<String, Vec<(f64, f64, f64)>>;

/// What `nspg report` wrote.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Report {
    /// The rows.
    pub rows: Vec<ReportRow>,
    /// Run folders left out, each with the reason.
    pub skipped: Vec<(PathBuf, String)>,
    /// The figures written.
    pub figures: Vec<PathBuf>,
    /// The learning curves drawn: per task, per line (algorithm and variant), (step, mean, std)
    /// of the evaluation score over the runs that evaluated at that step.
    pub curves: BTreeMap<String, Curves>,
}

/// The per-step (mean, std) of the evaluations of `runs` (steps where at least one run has one).
fn curve(runs: &[&RunRecord]) -> Vec<(f64, f64, f64)> {
    let mut at: BTreeMap<i64, Vec<f64>> = BTreeMap::new();
    for r in runs {
        for &(s, v) in &r.evals {
            at.entry(s).or_default().push(v);
        }
    }
    at.into_iter()
        .map(|(s, vs)| {
            let (m, d) = mean_std(&vs);
            (s as f64, m, d)
        })
        .collect()
}

/// A value as a number for an ablation's x axis (booleans 0/1); None for other values.
fn numeric(v: &str) -> Option<f64> {
    match v {
        "true" => Some(1.0),
        "false" => Some(0.0),
        _ => v.parse().ok(),
    }
}

/// Reads the runs under `args.dirs` and writes the report into `args.out`.
pub fn report(args: &ReportArgs) -> anyhow::Result<Report> {
    let mut dirs = Vec::new();
    for d in &args.dirs {
        dirs.extend(find_runs(d)?);
    }
    let mut runs = Vec::new();
    let mut skipped = Vec::new();
    for d in dirs {
        match read_run(&d) {
            Ok(r) => runs.push(r),
            Err(e) => skipped.push((d, format!("{e:#}"))),
        }
    }
    for (d, why) in &skipped {
        eprintln!("skipped {}: {why}", d.display());
    }
    let names: Vec<String> = args.dirs.iter().map(|d| d.display().to_string()).collect();
    anyhow::ensure!(!runs.is_empty(), "no readable run folder (a folder with config.toml) under {}", names.join(", "));
    let rows = rows(&runs);
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let mut figures = Vec::new();
    let mut curves: BTreeMap<String, Curves> = BTreeMap::new();
    // Learning curves: one figure per task, a line per algorithm × variant.
    let tasks: BTreeSet<&str> = rows.iter().map(|r| r.task.as_str()).collect();
    let by_dir: BTreeMap<&Path, &RunRecord> = runs.iter().map(|r| (r.dir.as_path(), r)).collect();
    for task in &tasks {
        let series: Vec<MeanStdSeries> = rows
            .iter()
            .filter(|r| r.task == *task)
            .map(|r| {
                let rs: Vec<&RunRecord> = r.runs.iter().filter_map(|d| by_dir.get(d.as_path()).copied()).collect();
                let label = if r.variant.is_empty() { r.algo.clone() } else { format!("{} {}", r.algo, r.variant.join(" ")) };
                MeanStdSeries { label, points: curve(&rs) }
            })
            .filter(|s| !s.points.is_empty())
            .collect();
        if series.is_empty() {
            continue;
        }
        curves.insert(task.to_string(), series.iter().map(|s| (s.label.clone(), s.points.clone())).collect());
        let png = args.out.join(format!("curves-{}.png", slug(task)));
        mean_std_chart(&png, task, "gradient step", "score (mean ± std over seeds)", &series, Spread::Band)
            .map_err(|e| anyhow::anyhow!("drawing {}: {e}", png.display()))?;
        figures.push(png);
    }
    // Ablations: per task and varied key, the final score against the key's value.
    for task in &tasks {
        let keys: BTreeSet<String> = rows
            .iter()
            .filter(|r| r.task == *task)
            .flat_map(|r| r.variant.iter().filter_map(|v| v.split_once('=').map(|(k, _)| k.to_string())))
            .collect();
        for key in keys {
            let mut lines: BTreeMap<String, Vec<(f64, f64, f64)>> = BTreeMap::new();
            for r in rows.iter().filter(|r| r.task == *task) {
                let Some(val) = r.variant.iter().find_map(|v| v.split_once('=').filter(|(k, _)| *k == key).map(|(_, v)| v)) else {
                    continue;
                };
                let (Some(x), Some(m)) = (numeric(val), r.mean) else { continue };
                let rest: Vec<&String> = r.variant.iter().filter(|v| !v.starts_with(&format!("{key}="))).collect();
                let label = if rest.is_empty() {
                    r.algo.clone()
                } else {
                    format!("{} {}", r.algo, rest.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(" "))
                };
                lines.entry(label).or_default().push((x, m, r.std.unwrap_or(0.0)));
            }
            let series: Vec<MeanStdSeries> = lines
                .into_iter()
                .filter(|(_, p)| p.len() > 1)
                .map(|(label, mut points)| {
                    points.sort_by(|a, b| a.0.total_cmp(&b.0));
                    MeanStdSeries { label, points }
                })
                .collect();
            if series.is_empty() {
                continue;
            }
            let png = args.out.join(format!("ablation-{}-{}.png", slug(task), slug(&key)));
            mean_std_chart(
                &png,
                &format!("{task}: final score against {key}"),
                &key,
                "final score (mean ± std over seeds)",
                &series,
                Spread::ErrorBars,
            )
            .map_err(|e| anyhow::anyhow!("drawing {}: {e}", png.display()))?;
            figures.push(png);
        }
    }
    let report = Report { rows, skipped, figures, curves };
    write_tables(&report, &args.out)?;
    Ok(report)
}

/// report.md, report.csv and report.json.
fn write_tables(report: &Report, out: &Path) -> anyhow::Result<()> {
    let mut scores = Table::new(["task", "algo", "variant", "final score (mean ± std)", "seeds", "published", "source"]);
    let mut csv = Table::new(["task", "algo", "variant", "mean", "std", "seeds", "unfinished", "published", "source"]);
    for r in &report.rows {
        let variant = if r.variant.is_empty() { "-".to_string() } else { r.variant.join(", ") };
        let score = match (r.mean, r.std) {
            (Some(m), Some(s)) => format!("{m:.1} ± {s:.1}"),
            _ => "-".into(),
        };
        let seeds = if r.unfinished > 0 { format!("{} (+{} unfinished)", r.seeds, r.unfinished) } else { r.seeds.to_string() };
        let source = r.paper_source.clone().unwrap_or_else(|| "-".into());
        scores.row([r.task.clone(), r.algo.clone(), variant, score, seeds, fmt_opt(r.paper), source.clone()]);
        let num = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
        csv.row([
            r.task.clone(),
            r.algo.clone(),
            r.variant.join("; "),
            num(r.mean),
            num(r.std),
            r.seeds.to_string(),
            r.unfinished.to_string(),
            num(r.paper),
            r.paper_source.clone().unwrap_or_default(),
        ]);
    }
    let mut md = scores.markdown();
    let shown: Vec<&str> = DIAGNOSTICS.iter().copied().filter(|k| report.rows.iter().any(|r| r.diagnostics.contains_key(*k))).collect();
    if !shown.is_empty() {
        let _ = writeln!(md, "\nTraining diagnostics (the last logged value of each run, mean over the row's finished runs):\n");
        let mut diag = Table::new(["task", "algo", "variant"].into_iter().chain(shown.iter().copied()));
        for r in &report.rows {
            let variant = if r.variant.is_empty() { "-".to_string() } else { r.variant.join(", ") };
            let cells = shown.iter().map(|k| r.diagnostics.get(*k).map_or("-".into(), |v| short(*v)));
            diag.row([r.task.clone(), r.algo.clone(), variant].into_iter().chain(cells));
        }
        md += &diag.markdown();
    }
    md += "\nFinal score: the mean of a run's evaluations in its final window (`train.final_window`), D4RL-normalised \
           for D4RL tasks, success ×100 for OGBench; mean and sample standard deviation over finished seeds. Published: \
           the number for this task and algorithm where one is listed, with its source; it was measured at the \
           source's budget (the NSAC paper: 2M steps; FQL: 1M, or 500k on pixels and D4RL), not this sweep's.\n";
    if !report.figures.is_empty() {
        md += "\n";
        for f in &report.figures {
            let name = f.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            let _ = writeln!(md, "![{name}]({name})");
        }
    }
    if !report.skipped.is_empty() {
        md += "\nSkipped run folders:\n";
        for (d, why) in &report.skipped {
            let _ = writeln!(md, "- {}: {why}", d.display());
        }
    }
    nspg_agents::checkpoint::write_atomic(&out.join("report.md"), md.as_bytes())?;
    nspg_agents::checkpoint::write_atomic(&out.join("report.csv"), csv.csv().as_bytes())?;
    Ok(nspg_agents::checkpoint::write_atomic(&out.join("report.json"), &serde_json::to_vec_pretty(report)?)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_sample_std() {
        let (m, s) = mean_std(&[1.0, 2.0, 3.0]);
        assert!((m - 2.0).abs() < 1e-12 && (s - 1.0).abs() < 1e-12);
        assert_eq!(mean_std(&[5.0]), (5.0, 0.0));
    }

    fn run(algo: &str, seed: u64, lambda: &str, score: Option<f64>) -> RunRecord {
        let mut flat = BTreeMap::new();
        flat.insert("train.task".to_string(), "\"hopper-medium-v2\"".to_string());
        flat.insert("train.seed".to_string(), seed.to_string());
        flat.insert("agent.lambda".to_string(), lambda.to_string());
        RunRecord {
            dir: PathBuf::from(format!("/r/{algo}-{lambda}-{seed}")),
            task: "hopper-medium-v2".into(),
            label: "hopper-medium-v2".into(),
            algo: algo.into(),
            seed,
            final_score: score,
            evals: vec![],
            last_metrics: BTreeMap::new(),
            flat,
        }
    }

    #[test]
    fn ogbench_runs_are_named_by_their_data() {
        let name = |task: &str, data: &str| ogbench_task_name(task, Path::new(data));
        assert_eq!(
            name("cube-single-singletask-task2-v0", "/d/cube-single-play-v0.npz").as_deref(),
            Some("cube-single-play-singletask-task2-v0")
        );
        assert_eq!(name("puzzle-3x3-singletask-v0", "puzzle-3x3-noisy-v0.npz").as_deref(), Some("puzzle-3x3-noisy-singletask-v0"));
        assert_eq!(
            name("antmaze-large-singletask-task1-v0", "antmaze-large-stitch-v0.npz").as_deref(),
            Some("antmaze-large-stitch-singletask-task1-v0")
        );
        // Not OGBench data of that env: the env id stands.
        assert_eq!(name("cube-single-singletask-task2-v0", "cube-double-play-v0.npz"), None);
        assert_eq!(name("cube-single-singletask-task2-v0", "mydata.npz"), None);
        assert_eq!(name("antmaze-medium-play-v0", "antmaze-medium-play-v0.hdf5"), None);
        assert_eq!(name("hopper-medium-v2", "hopper-medium-v2.hdf5"), None);
        // A run folder gets its name from its config's dataset.
        let dir = tempfile::tempdir().expect("tempdir");
        let cfg = "[train]\ntask = \"cube-single-singletask-task2-v0\"\ndataset = \"/d/cube-single-noisy-v0.npz\"\nseed = 1\n[agent]\nalgo = \"iql\"\n";
        std::fs::write(dir.path().join("config.toml"), cfg).expect("write");
        let r = read_run(dir.path()).expect("read_run");
        assert_eq!((r.task.as_str(), r.label.as_str()), ("cube-single-singletask-task2-v0", "cube-single-noisy-singletask-task2-v0"));
        // Play and noisy runs of one env are two rows, each named by its data.
        let mut play = run("iql", 0, "1.0", Some(10.0));
        let mut noisy = run("iql", 0, "1.0", Some(30.0));
        for (r, kind) in [(&mut play, "play"), (&mut noisy, "noisy")] {
            r.task = "cube-single-singletask-task2-v0".into();
            r.label = format!("cube-single-{kind}-singletask-task2-v0");
        }
        let rows = rows(&[play, noisy]);
        let names: Vec<(&str, Option<f64>)> = rows.iter().map(|r| (r.task.as_str(), r.mean)).collect();
        assert_eq!(names, [("cube-single-noisy-singletask-task2-v0", Some(30.0)), ("cube-single-play-singletask-task2-v0", Some(10.0))]);
        // The published number (FQL's, on the play data) is found by the env id, for the play row only.
        let sources: Vec<Option<&str>> = rows.iter().map(|r| r.paper_source.as_deref()).collect();
        assert_eq!(sources, [None, Some("FQL paper Table 2 (mean of 5 tasks; its BC is Gaussian)")]);
    }

    #[test]
    fn rows_group_seeds_and_split_varied_values() {
        let runs = vec![
            run("nsac", 0, "1.0", Some(10.0)),
            run("nsac", 1, "1.0", Some(20.0)),
            run("nsac", 0, "3.0", Some(30.0)),
            run("nsac", 1, "3.0", None),
            run("bc", 0, "1.0", Some(5.0)),
            run("bc", 1, "1.0", Some(7.0)),
        ];
        let rows = rows(&runs);
        assert_eq!(rows.len(), 3);
        let bc = rows.iter().find(|r| r.algo == "bc").expect("bc");
        assert!(bc.variant.is_empty(), "bc's lambda does not vary: {:?}", bc.variant);
        assert_eq!((bc.mean, bc.seeds, bc.paper), (Some(6.0), 2, None));
        let n1 = rows.iter().find(|r| r.variant == ["agent.lambda=1.0"]).expect("lambda 1");
        assert_eq!((n1.mean, n1.seeds, n1.paper), (Some(15.0), 2, Some(103.7)));
        assert!((n1.std.expect("std") - 50f64.sqrt()).abs() < 1e-9);
        let n3 = rows.iter().find(|r| r.variant == ["agent.lambda=3.0"]).expect("lambda 3");
        assert_eq!((n3.mean, n3.seeds, n3.unfinished), (Some(30.0), 1, 1));
    }

    #[test]
    fn published_numbers_name_their_source() {
        let (v, src) = published_score("cube-single-singletask-task2-v0", "fql").expect("fql cube");
        assert_eq!(v, 96.0);
        assert!(src.contains("FQL paper") && src.contains("mean of 5 tasks"), "{src}");
        assert_eq!(published_score("cube-single-singletask-v0", "iql").map(|p| p.0), Some(83.0));
        assert_eq!(published_score("hopper-medium-v2", "nsac"), Some((103.7, "NSAC paper")));
        assert_eq!(published_score("visual-puzzle-3x3-singletask-task1-v0", "rebrac").map(|p| p.0), Some(88.0));
        assert!(published_score("antmaze-medium-play-v0", "fql").is_some_and(|p| p.1.contains("v2")));
        assert_eq!(published_score("cube-single-singletask-task2-v0", "nsac"), None);
        assert_eq!(published_score("cube-double-singletask-task2-v0", "fql"), None);
    }
}
