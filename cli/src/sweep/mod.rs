//! Sweeps: a TOML file names a grid of `nspg train` runs (algorithms × tasks × seeds × varied
//! overrides); [`plan`] expands it into cells, each one run folder with a stable name and the
//! `nspg train … --resume` arguments that run it. The cells run on a local process pool
//! ([`pool`]) or as a Slurm job array ([`slurm`]); [`status`] reads their folders.
//!
//! ```toml
//! algos = ["nsac", "dac", "bc"]
//! seeds = [0, 1, 2]
//! checkpoint_every = 5000        # a sweep setting: how much a killed cell can lose
//! [[tasks]]
//! task = "hopper-medium-v2"
//! dataset = "data/hopper-medium-v2.hdf5"
//! [grid]                         # every combination of these
//! "agent.lambda" = [1.0, 3.0, 10.0]
//! [grid.bc]                      # a per-algorithm grid replaces [grid] for that algorithm
//! [set]                          # the same for every cell ([set.ALGO] adds per algorithm)
//! "train.steps" = 200000
//! ```
//!
//! Planning checks every cell before anything runs and reports all the bad ones at once: an
//! unknown or invalid override, and a cell of any algorithm but BC on a task without a preset
//! (unless the file sets `allow_defaults = true`). `nspg sweep run` and `slurm` also name every missing
//! dataset.

pub mod pool;
pub mod slurm;
pub mod status;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Context;

use nspg_agents::algo::agent::Algo;
use nspg_agents::config::{needs_preset, preset_for, resolve_config, task_env_id};

/// Whether an algorithm's cells need a tuned preset (BC has no task settings to tune; ReBRAC's
/// defaults α = 0 are plain TD3, and IQL's and FQL's α are per task).
/// One task of a sweep (`[[tasks]]`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepTask {
    /// The task id (`--task` of `nspg train`).
    pub task: String,
    /// Its dataset file (relative paths are taken from the current folder).
    pub dataset: Option<PathBuf>,
    /// The name used in cell folders (default: the task id); two tasks with the same id need one.
    pub name: Option<String>,
}

/// A sweep file as written.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Algorithms: nsac, dac, bc, rebrac, iql, fql.
    pub algos: Vec<String>,
    /// Seeds of every cell.
    pub seeds: Vec<u64>,
    /// Checkpoint interval of every cell (`train.checkpoint_every`): a killed cell loses at most
    /// this many steps. Default 5000.
    pub checkpoint_every: Option<i64>,
    /// The tasks.
    pub tasks: Vec<SweepTask>,
    /// Overrides to vary: `"KEY" = [values]`, every combination; `[grid.ALGO]` replaces it for
    /// that algorithm.
    #[serde(default)]
    pub grid: toml::Table,
    /// Overrides for every cell: `"KEY" = value`; `[set.ALGO]` adds (and wins) for that algorithm.
    #[serde(default)]
    pub set: toml::Table,
    /// Lets cells of every algorithm but BC train with the library's defaults on tasks that have no preset
    /// (`agents/configs/ALGO/`). Default false: such a cell is a planning error, since the
    /// defaults are nobody's tuned settings for that task.
    #[serde(default)]
    pub allow_defaults: bool,
}

/// The default checkpoint interval of sweep cells.
pub const DEFAULT_SWEEP_CHECKPOINT_EVERY: i64 = 5000;

/// One run of a sweep.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Cell {
    /// Folder name under the sweep's output folder (stable: derived from the cell).
    pub name: String,
    /// The algorithm.
    pub algo: String,
    /// The task id.
    pub task: String,
    /// The dataset (absolute).
    pub dataset: PathBuf,
    /// The seed.
    pub seed: u64,
    /// The varied overrides of this cell, `KEY=VALUE`.
    pub varied: Vec<String>,
    /// Every override given to `nspg train --set`, fixed ones first.
    pub overrides: Vec<String>,
}

impl Cell {
    /// The `nspg train` arguments that run (or resume) this cell in `out/<name>`.
    pub fn train_args(&self, out: &Path) -> Vec<String> {
        let mut a = vec![
            "train".to_string(),
            "--algo".into(),
            self.algo.clone(),
            "--task".into(),
            self.task.clone(),
            "--dataset".into(),
            self.dataset.display().to_string(),
            "--seed".into(),
            self.seed.to_string(),
        ];
        for o in &self.overrides {
            a.push("--set".into());
            a.push(o.clone());
        }
        a.extend(["--out".into(), out.join(&self.name).display().to_string(), "--resume".into(), "--quiet".into()]);
        a
    }
}

/// A sweep expanded into its cells.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Plan {
    /// The cells, in a stable order (task, seed, algorithm, varied values).
    pub cells: Vec<Cell>,
}

pub use nspg_agents::config::ignored_by;

/// Reads and expands a sweep file.
pub fn load(path: &Path) -> anyhow::Result<(SweepFile, Plan)> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading the sweep file {}", path.display()))?;
    let file: SweepFile = toml::from_str(&text).with_context(|| format!("{} is not a valid sweep file", path.display()))?;
    let plan = plan(&file).with_context(|| format!("sweep {}", path.display()))?;
    Ok((file, plan))
}

/// The `KEY=VALUE` override string of a TOML value.
fn override_of(key: &str, v: &toml::Value) -> String {
    format!("{key}={v}")
}

/// A value as it appears in a folder name: the TOML literal without quotes or spaces, anything
/// but `[A-Za-z0-9._+-]` as `_`.
fn name_part(v: &toml::Value) -> String {
    let raw = match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    };
    raw.chars().filter(|c| !c.is_whitespace()).map(|c| if c.is_ascii_alphanumeric() || "._+-".contains(c) { c } else { '_' }).collect()
}

/// The per-algorithm tables of `[grid]`/`[set]` and the plain keys, checked.
fn split_table(what: &str, t: &toml::Table, algos: &[Algo]) -> anyhow::Result<(toml::Table, BTreeMap<String, toml::Table>)> {
    let mut plain = toml::Table::new();
    let mut per = BTreeMap::new();
    for (k, v) in t {
        match v {
            toml::Value::Table(sub) => {
                let algo: Algo = k.parse().map_err(|_| {
                    anyhow::anyhow!(
                        "[{what}.{k}]: '{k}' is not an algorithm (nsac, dac, bc, rebrac, iql, fql); quote dotted keys: \"{k}.FIELD\" = …"
                    )
                })?;
                anyhow::ensure!(algos.contains(&algo), "[{what}.{k}]: {k} is not in algos");
                per.insert(algo.name().to_string(), sub.clone());
            }
            _ => {
                plain.insert(k.clone(), v.clone());
            }
        }
    }
    Ok((plain, per))
}

/// Expands a sweep into its cells, resolving every cell's config (so an unknown field or a bad
/// value is an error naming the cell before anything runs).
pub fn plan(file: &SweepFile) -> anyhow::Result<Plan> {
    anyhow::ensure!(!file.algos.is_empty(), "algos is empty: name at least one of nsac, dac, bc");
    anyhow::ensure!(!file.seeds.is_empty(), "seeds is empty: give at least one seed");
    anyhow::ensure!(!file.tasks.is_empty(), "no [[tasks]]: give at least one task with its dataset");
    let mut algos = Vec::new();
    for a in &file.algos {
        let algo: Algo = a.parse().map_err(|_| anyhow::anyhow!("algos: '{a}' is not an algorithm (nsac, dac, bc)"))?;
        anyhow::ensure!(!algos.contains(&algo), "algos names {a} twice");
        algos.push(algo);
    }
    let mut seen_seeds = file.seeds.clone();
    seen_seeds.sort_unstable();
    seen_seeds.dedup();
    anyhow::ensure!(seen_seeds.len() == file.seeds.len(), "seeds repeats a seed: {:?}", file.seeds);
    let every = file.checkpoint_every.unwrap_or(DEFAULT_SWEEP_CHECKPOINT_EVERY);
    anyhow::ensure!(every >= 1, "checkpoint_every = {every}: must be at least 1");
    let (grid, grid_per) = split_table("grid", &file.grid, &algos)?;
    let (set, set_per) = split_table("set", &file.set, &algos)?;
    for (k, v) in grid.iter().chain(grid_per.values().flatten()) {
        let vals = v.as_array().with_context(|| format!("[grid] \"{k}\" = {v}: a grid entry is a list of values"))?;
        anyhow::ensure!(!vals.is_empty(), "[grid] \"{k}\" is an empty list: the grid would have no cells");
    }
    for (k, _) in set.iter().chain(set_per.values().flatten()) {
        anyhow::ensure!(
            k != "train.seed" && k != "train.dataset" && k != "train.task",
            "[set] \"{k}\": give seeds, tasks and datasets at the top level"
        );
    }
    let mut cells = Vec::new();
    let mut problems: Vec<String> = Vec::new();
    for t in &file.tasks {
        let dataset = t.dataset.as_ref().with_context(|| format!("task {}: no dataset (add dataset = \"PATH\")", t.task))?;
        let dataset = std::path::absolute(dataset).with_context(|| format!("task {}: dataset path {}", t.task, dataset.display()))?;
        let task_name = t.name.clone().unwrap_or_else(|| t.task.clone());
        anyhow::ensure!(
            !task_name.is_empty() && !task_name.contains('/') && task_name != "." && task_name != "..",
            "task {}: name '{task_name}' cannot be a folder name",
            t.task
        );
        // Seeds outermost: a sweep stopped half-way has whole comparisons for its first seeds.
        for &seed in &file.seeds {
            for &algo in &algos {
                let a = algo.name();
                // The algorithm's grid: its own table, else [grid] less what it never reads.
                let g: Vec<(String, Vec<toml::Value>)> = match grid_per.get(a) {
                    Some(own) => own.iter().map(|(k, v)| (k.clone(), v.as_array().cloned().unwrap_or_default())).collect(),
                    None => grid
                        .iter()
                        .filter(|(k, _)| !ignored_by(algo, k))
                        .map(|(k, v)| (k.clone(), v.as_array().cloned().unwrap_or_default()))
                        .collect(),
                };
                let mut fixed: Vec<String> = vec![format!("train.checkpoint_every={every}")];
                fixed.extend(set.iter().map(|(k, v)| override_of(k, v)));
                if let Some(own) = set_per.get(a) {
                    fixed.extend(own.iter().map(|(k, v)| override_of(k, v)));
                }
                for combo in combinations(&g) {
                    let varied: Vec<String> = combo.iter().map(|(k, v)| override_of(k, v)).collect();
                    let label: String = combo.iter().map(|(k, v)| format!("-{k}={}", name_part(v))).collect();
                    let mut overrides = fixed.clone();
                    overrides.extend(varied.iter().cloned());
                    let name = format!("{task_name}-{a}{label}-s{seed}");
                    let mut all = overrides.clone();
                    all.push(format!("train.seed={seed}"));
                    all.push(format!("train.dataset={}", toml::Value::String(dataset.display().to_string())));
                    if let Err(e) = resolve_config(algo, &t.task, None, &all) {
                        problems.push(format!("cell {name}: {e:#}"));
                    } else if needs_preset(algo) && !file.allow_defaults && preset_for(algo, &task_env_id(&t.task)).is_none() {
                        problems.push(format!(
                            "cell {name}: {a} has no preset for {} (agents/configs/{a}/); add one, or set allow_defaults = true \
                             to train it with the library's defaults",
                            t.task
                        ));
                    }
                    cells.push(Cell {
                        name,
                        algo: a.into(),
                        task: t.task.clone(),
                        dataset: dataset.clone(),
                        seed,
                        varied: varied.clone(),
                        overrides,
                    });
                }
            }
        }
    }
    if !problems.is_empty() {
        anyhow::bail!("{} of {} cells cannot run:\n  {}", problems.len(), cells.len(), problems.join("\n  "));
    }
    let mut by_name: BTreeMap<&str, &Cell> = BTreeMap::new();
    for c in &cells {
        if let Some(other) = by_name.insert(&c.name, c) {
            anyhow::bail!(
                "two cells map to the folder {}: {} on {} {:?} and {} on {} {:?} (give one of the tasks a name = \"…\", or \
                 values that differ in a folder name)",
                c.name,
                other.algo,
                other.dataset.display(),
                other.varied,
                c.algo,
                c.dataset.display(),
                c.varied
            );
        }
    }
    Ok(Plan { cells })
}

/// Every combination of the grid's values (one empty combination for an empty grid).
fn combinations(grid: &[(String, Vec<toml::Value>)]) -> Vec<Vec<(String, toml::Value)>> {
    let mut out: Vec<Vec<(String, toml::Value)>> = vec![Vec::new()];
    for (k, vals) in grid {
        out = out.into_iter().flat_map(|c| vals.iter().map(move |v| [c.clone(), vec![(k.clone(), v.clone())]].concat())).collect();
    }
    out
}

/// The plan file a sweep's output folder keeps (`cells.json`), read by `status` and `report`.
pub const PLAN_FILE: &str = "cells.json";

/// Writes the plan (and a copy of the sweep file) into `out`.
pub fn write_plan(out: &Path, file: &Path, plan: &Plan) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    nspg_agents::checkpoint::write_atomic(&out.join(PLAN_FILE), &serde_json::to_vec_pretty(plan)?)?;
    let text = std::fs::read(file).with_context(|| format!("reading {}", file.display()))?;
    Ok(nspg_agents::checkpoint::write_atomic(&out.join("sweep.toml"), &text)?)
}

/// Reads the plan of a sweep's output folder.
pub fn read_plan(out: &Path) -> anyhow::Result<Plan> {
    let p = out.join(PLAN_FILE);
    let text = std::fs::read_to_string(&p).with_context(|| format!("{} is not a sweep folder (no {PLAN_FILE})", out.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{} is not a sweep plan", p.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(text: &str) -> SweepFile {
        toml::from_str(text).expect("sweep toml")
    }

    const BASE: &str = r#"
algos = ["nsac", "dac", "bc"]
seeds = [0, 1]
[[tasks]]
task = "hopper-medium-v2"
dataset = "/data/h.hdf5"
"#;

    #[test]
    fn the_grid_multiplies_only_the_algorithms_that_read_it() {
        let f = file(&format!("{BASE}\n[grid]\n\"agent.lambda\" = [1.0, 3.0]\n[set]\n\"train.steps\" = 100\n"));
        let p = plan(&f).expect("plan");
        let count = |a: &str| p.cells.iter().filter(|c| c.algo == a).count();
        assert_eq!((count("nsac"), count("dac"), count("bc")), (4, 4, 2));
        let names: Vec<&str> = p.cells.iter().map(|c| c.name.as_str()).collect();
        assert!(names.contains(&"hopper-medium-v2-nsac-agent.lambda=3.0-s1"), "{names:?}");
        assert!(names.contains(&"hopper-medium-v2-bc-s0"), "{names:?}");
        let c = &p.cells[0];
        assert_eq!(c.overrides, vec!["train.checkpoint_every=5000", "train.steps=100", "agent.lambda=1.0"]);
        let args = c.train_args(Path::new("/out"));
        assert_eq!(&args[..3], ["train", "--algo", "nsac"]);
        assert!(args.ends_with(&[
            "--out".into(),
            "/out/hopper-medium-v2-nsac-agent.lambda=1.0-s0".into(),
            "--resume".into(),
            "--quiet".into()
        ]));
    }

    #[test]
    fn a_per_algorithm_grid_replaces_the_common_one() {
        let f = file(&format!(
            "checkpoint_every = 7\n{BASE}[grid]\n\"agent.lambda\" = [1.0, 3.0]\n\"agent.rho\" = [0.5, 1.0]\n[grid.bc]\n\"agent.eta\" = [1.0, 2.0, 4.0]\n[grid.dac]\n[set.dac]\n\"agent.dac.eta_lr\" = 0.0\n"
        ));
        let p = plan(&f).expect("plan");
        let count = |a: &str| p.cells.iter().filter(|c| c.algo == a).count();
        assert_eq!((count("nsac"), count("dac"), count("bc")), (8, 2, 6));
        let dac = p.cells.iter().find(|c| c.algo == "dac").expect("dac");
        assert_eq!(dac.overrides, vec!["train.checkpoint_every=7", "agent.dac.eta_lr=0.0"]);
    }

    #[test]
    fn bad_sweeps_are_errors_naming_the_cause() {
        let err = |text: &str| format!("{:#}", plan(&file(text)).expect_err(text));
        assert!(err(&format!("{BASE}[grid]\n\"agent.lambda\" = []\n")).contains("empty list"));
        assert!(err(&format!("{BASE}[grid]\n\"agent.lamda\" = [1.0]\n")).contains("lamda"));
        assert!(err(&format!("{BASE}[set]\n\"train.stepz\" = 3\n")).contains("stepz"));
        assert!(err("algos = []\nseeds = [0]\n[[tasks]]\ntask = \"x\"\ndataset = \"d\"\n").contains("algos is empty"));
        assert!(err("algos = [\"nsac\"]\nseeds = [0]\n[[tasks]]\ntask = \"hopper-medium-v2\"\n").contains("no dataset"));
        assert!(err("algos = [\"sac\"]\nseeds = [0]\n[[tasks]]\ntask = \"x\"\ndataset = \"d\"\n").contains("'sac' is not an algorithm"));
        let twice = format!("{BASE}[[tasks]]\ntask = \"hopper-medium-v2\"\ndataset = \"/data/other.hdf5\"\n");
        assert!(err(&twice).contains("two cells map to the folder hopper-medium-v2-nsac-s0"), "{}", err(&twice));
        let named = format!("{BASE}[[tasks]]\ntask = \"hopper-medium-v2\"\nname = \"hopper-mine\"\ndataset = \"/data/other.hdf5\"\n");
        assert_eq!(plan(&file(&named)).expect("named").cells.len(), 12);
        let unknown: Result<SweepFile, _> = toml::from_str(&format!("{BASE}seed = 3\n"));
        assert!(unknown.expect_err("unknown").to_string().contains("seed"));
        assert!(err(&format!("{BASE}[grid.sac]\n\"agent.eta\" = [1.0]\n")).contains("not an algorithm"));
        // Every bad cell at once: two tasks without NSAC/DAC presets, and a bad value on another.
        let no_preset = "algos = [\"nsac\", \"dac\", \"bc\"]\nseeds = [0]\n[[tasks]]\ntask = \"Hopper-v5\"\ndataset = \"d\"\n\
                         [[tasks]]\ntask = \"hopper-random-v2\"\ndataset = \"e\"\n";
        let e = err(no_preset);
        assert!(e.starts_with("4 of 6 cells cannot run"), "{e}");
        for cell in ["Hopper-v5-nsac-s0", "Hopper-v5-dac-s0", "hopper-random-v2-nsac-s0", "hopper-random-v2-dac-s0"] {
            assert!(e.contains(&format!("cell {cell}: ")), "{cell}: {e}");
        }
        assert!(e.contains("no preset for Hopper-v5") && e.contains("allow_defaults = true") && !e.contains("-bc-"), "{e}");
        let allowed = plan(&file(&format!("allow_defaults = true\n{no_preset}"))).expect("defaults allowed");
        assert_eq!(allowed.cells.len(), 6);
        let bad_values = format!("{BASE}[set.nsac]\n\"agent.mc_samples\" = 1\n[set.dac]\n\"agent.rho\" = \"x\"\n");
        let e = err(&bad_values);
        assert!(e.starts_with("4 of 6 cells cannot run") && e.contains("mc_samples") && e.contains("hopper-medium-v2-dac-s1"), "{e}");
    }

    #[test]
    fn the_shipped_sweep_files_plan() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps");
        let count = |name: &str| load(&dir.join(name)).expect(name).1.cells.len();
        assert_eq!(count("cpu-hopper.toml"), 2 * 3 * 3);
        assert_eq!(count("paper-locomotion.toml"), 9 * 3 * 4);
        // The OGBench state study: 3 tasks × NSAC, BC, DAC × 3 seeds, each at its family's preset.
        let (_, plan) = load(&dir.join("cpu-ogbench.toml")).expect("ogbench study");
        assert_eq!(plan.cells.len(), 3 * 3 * 3);
        let cube = plan.cells.iter().find(|c| c.algo == "nsac" && c.task.starts_with("cube-single")).expect("an nsac cube cell");
        let cfg = resolve_config(Algo::Nsac, &cube.task, None, &cube.overrides).expect("config");
        assert_eq!((cfg.train.task.as_str(), cfg.agent.lambda, cfg.train.steps), ("cube-single-singletask-task2-v0", 0.3, 30_000));
        assert_eq!(cfg.final_evaluations(), 3);
        // FQL's published configuration on the suite's cube data: the preset unchanged.
        let (_, plan) = load(&dir.join("cpu-fql-cube.toml")).expect("fql cube");
        assert_eq!(plan.cells.len(), 1);
        let cfg = resolve_config(Algo::Fql, &plan.cells[0].task, None, &plan.cells[0].overrides).expect("config");
        assert_eq!((cfg.agent.fql.alpha, cfg.agent.fql.hidden_dims.len(), cfg.train.steps), (300.0, 4, 1_000_000));
        let (_, plan) = load(&dir.join("cpu-hopper.toml")).expect("cpu");
        let cfg = resolve_config(Algo::Nsac, "hopper-medium-v2", None, &plan.cells[0].overrides).expect("config");
        assert_eq!((cfg.train.steps, cfg.agent.num_critics, cfg.agent.lambda), (15000, 5, 30.0), "the preset's lambda is kept");
        // The ablations: one change per cell over the study's settings ([set.dac] over [set]).
        assert_eq!(count("cpu-hopper-ablation-1.toml"), 2 * 2);
        let (_, plan) = load(&dir.join("cpu-hopper-ablation-2.toml")).expect("ablation 2");
        assert_eq!(plan.cells.len(), 2);
        let dac = plan.cells.iter().find(|c| c.algo == "dac").expect("a dac cell");
        let cfg = resolve_config(Algo::Dac, "hopper-medium-v2", None, &dac.overrides).expect("config");
        assert_eq!((cfg.agent.num_critics, cfg.agent.num_target_samples, cfg.train.steps), (10, 10, 15000));
        let nsac = plan.cells.iter().find(|c| c.algo == "nsac").expect("an nsac cell");
        let cfg = resolve_config(Algo::Nsac, "hopper-medium-v2", None, &nsac.overrides).expect("config");
        assert_eq!(
            (cfg.agent.guidance_norm, cfg.agent.num_target_samples, cfg.agent.lambda),
            (nspg_agents::algo::agent::GuidanceNorm::None, 4, 30.0)
        );
    }
}
