//! `nspg sweep` and `nspg report` from outside, on tiny runs: the local pool trains every cell,
//! skips finished ones and resumes a killed one from its checkpoint; status tells done, stale,
//! failed and not started apart; the Slurm script runs a cell as an array task would; sbatch
//! missing or refusing is an error; the report's tables and figures; bad sweep files.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn nspg_in(dir: &Path, args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_nspg")).current_dir(dir).env("RUST_BACKTRACE", "0").args(args).output().expect("run nspg");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// A 600-transition random-policy Hopper dataset in `dir`, written by a child `nspg` process: a
/// file this test process had open could leak its HDF5 lock into a child that another test
/// thread spawns at that moment (open descriptors are inherited by fork), and the cells' own
/// `nspg train` children could then not open it.
fn dataset(dir: &Path) -> PathBuf {
    let (code, _, err) =
        nspg_in(dir, &["dataset", "generate", "--env", "Hopper-v5", "--steps", "600", "--seed", "0", "--out", "hopper.hdf5"]);
    assert_eq!(code, 0, "{err}");
    dir.join("hopper.hdf5")
}

/// A sweep file of tiny cells on `Hopper-v5` (no preset: the cells take the library's defaults).
fn sweep_file(dir: &Path, name: &str, head: &str, steps: i64, extra: &str) -> PathBuf {
    let text = format!(
        r#"{head}
allow_defaults = true
[[tasks]]
task = "Hopper-v5"
dataset = "hopper.hdf5"
{extra}
[set]
"train.steps" = {steps}
"train.batch_size" = 16
"train.eval_every" = {steps}
"train.eval_episodes" = 1
"train.final_window" = {steps}
"train.log_every" = 10
"train.cuda_if_available" = false
"agent.hidden_dims" = [16, 16]
"agent.num_critics" = 2
"agent.num_target_samples" = 2
"agent.eval_candidates" = 2
"agent.actor_ema_start" = 5
"#
    );
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write sweep");
    p
}

fn mtime(p: &Path) -> std::time::SystemTime {
    std::fs::metadata(p).and_then(|m| m.modified()).expect("mtime")
}

fn status_json(dir: &Path, out: &str, stale_after: &str) -> Vec<serde_json::Value> {
    let (code, stdout, err) = nspg_in(dir, &["sweep", "status", out, "--json", "--stale-after", stale_after]);
    assert_eq!(code, 0, "{err}");
    serde_json::from_str::<Vec<serde_json::Value>>(&stdout).expect("status json")
}

#[test]
fn the_pool_trains_every_cell_then_skips_them_and_the_report_reads_them() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path();
    dataset(dir);
    let file = sweep_file(
        dir,
        "s.toml",
        "algos = [\"nsac\", \"bc\"]\nseeds = [0, 1]\ncheckpoint_every = 10",
        20,
        "[grid]\n\"agent.lambda\" = [1.0, 3.0]",
    );
    let f = file.to_str().expect("utf8");
    let (code, out, err) = nspg_in(dir, &["sweep", "run", f, "--out", "sw", "--jobs", "2", "--threads-per-job", "1"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("6 cells trained, 0 already done"), "{out}\n{err}");
    let names: Vec<String> = status_json(dir, "sw", "60").iter().map(|r| r["name"].as_str().expect("name").to_string()).collect();
    assert_eq!(names.len(), 6, "BC has no lambda, so 4 NSAC cells and 2 BC cells: {names:?}");
    assert!(
        names.contains(&"Hopper-v5-nsac-agent.lambda=3.0-s1".to_string()) && names.contains(&"Hopper-v5-bc-s0".to_string()),
        "{names:?}"
    );
    for r in status_json(dir, "sw", "60") {
        assert_eq!(r["state"], "done", "{r}");
        assert!(r["last_eval"][0].as_i64() == Some(20), "{r}");
    }
    let cfg = std::fs::read_to_string(dir.join("sw/Hopper-v5-nsac-agent.lambda=3.0-s1/config.toml")).expect("config");
    assert!(cfg.contains("lambda = 3.0") && cfg.contains("seed = 1") && cfg.contains("checkpoint_every = 10"), "{cfg}");
    let summary = dir.join("sw/Hopper-v5-bc-s0/summary.json");
    let before = mtime(&summary);
    let (code, out, err) = nspg_in(dir, &["sweep", "run", f, "--out", "sw", "--jobs", "2"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("0 cells trained, 6 already done"), "{out}");
    assert_eq!(mtime(&summary), before, "a finished cell was trained again");

    // The report: a row per algorithm × lambda, tables in three formats, curves and the ablation.
    let (code, out, err) = nspg_in(dir, &["report", "sw", "--out", "rep"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("| Hopper-v5 | nsac | agent.lambda=1.0 |") && out.contains("| Hopper-v5 | bc | - |"), "{out}");
    let csv = std::fs::read_to_string(dir.join("rep/report.csv")).expect("csv");
    assert_eq!(csv.lines().count(), 4, "{csv}");
    assert!(csv.lines().skip(1).all(|l| l.split(',').nth(5) == Some("2")), "two seeds per row:\n{csv}");
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("rep/report.json")).expect("json")).expect("json");
    let mean = json["rows"][0]["mean"].as_f64().expect("mean");
    let runs: Vec<f64> = json["rows"][0]["runs"]
        .as_array()
        .expect("runs")
        .iter()
        .map(|d| {
            let s: serde_json::Value =
                serde_json::from_slice(&std::fs::read(dir.join(d.as_str().expect("dir")).join("summary.json")).expect("summary"))
                    .expect("summary json");
            s["final_score"].as_f64().expect("score")
        })
        .collect();
    assert!((mean - runs.iter().sum::<f64>() / runs.len() as f64).abs() < 1e-9, "{mean} vs {runs:?}");
    let md = std::fs::read_to_string(dir.join("rep/report.md")).expect("md");
    assert!(md.contains("Training diagnostics") && md.contains("stats/guidance_to_bc"), "{md}");
    let bc_loss = json["rows"][0]["diagnostics"]["losses/bc"].as_f64().expect("the rows carry the last BC loss");
    assert!(bc_loss.is_finite() && bc_loss > 0.0, "{bc_loss}");
    for png in ["curves-Hopper-v5.png", "ablation-Hopper-v5-agent.lambda.png"] {
        let bytes = std::fs::read(dir.join("rep").join(png)).expect(png);
        assert!(bytes.starts_with(b"\x89PNG"), "{png}");
    }
    // A folder from an older suite that lacks a field is named, not fatal.
    let old = dir.join("sw/old-run");
    std::fs::create_dir_all(&old).expect("mkdir");
    std::fs::write(old.join("config.toml"), "[train]\ntask = \"Hopper-v5\"\n[agent]\nalgo = \"nsac\"\n").expect("write");
    let (code, _, err) = nspg_in(dir, &["report", "sw", "--out", "rep2"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("old-run") && err.contains("lacks train.seed"), "{err}");
    let (code, _, err) = nspg_in(dir, &["report", "rep"]);
    assert_ne!(code, 0);
    assert!(err.contains("no readable run folder"), "{err}");
}

#[test]
fn a_killed_pool_resumes_its_cell_from_the_checkpoint() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path();
    dataset(dir);
    let file = sweep_file(dir, "k.toml", "algos = [\"nsac\"]\nseeds = [0]\ncheckpoint_every = 20", 3000, "");
    use std::os::unix::process::CommandExt as _;
    let mut pool = Command::new(env!("CARGO_BIN_EXE_nspg"))
        .current_dir(dir)
        .args(["sweep", "run", file.to_str().expect("utf8"), "--out", "sw", "--threads-per-job", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .process_group(0)
        .spawn()
        .expect("spawn pool");
    let cell = dir.join("sw/Hopper-v5-nsac-s0");
    let t0 = Instant::now();
    while !cell.join("checkpoints/latest").is_file() {
        assert!(t0.elapsed() < Duration::from_secs(120), "no checkpoint after 2 minutes");
        std::thread::sleep(Duration::from_millis(20));
    }
    // Kill the pool and its child at once, as a machine restart would.
    let pgid = pool.id() as i32;
    // SAFETY: kill(2) with a negative pid signals the process group this test created.
    let rc = unsafe { libc::kill(-pgid, libc::SIGKILL) };
    assert_eq!(rc, 0, "kill failed");
    let _ = pool.wait();
    std::thread::sleep(Duration::from_millis(300));
    assert!(!cell.join("summary.json").exists(), "the cell finished before it could be killed; make it longer");
    let st = status_json(dir, "sw", "0.2");
    assert_eq!(st[0]["state"], "stale", "{st:?}");
    let (code, out, err) = nspg_in(dir, &["sweep", "run", file.to_str().expect("utf8"), "--out", "sw", "--threads-per-job", "1"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("1 cells trained"), "{out}");
    let events: Vec<serde_json::Value> = std::fs::read_to_string(cell.join("run.jsonl"))
        .expect("run.jsonl")
        .lines()
        .map(|l| serde_json::from_str(l).expect("json"))
        .collect();
    let resumed = events.iter().find(|e| e["event"] == "resume").expect("a resume event");
    let step = resumed["step"].as_i64().expect("step");
    assert!((20..3000).contains(&step) && step % 20 == 0, "resumed at {step}");
    assert_eq!(events.iter().filter(|e| e["event"] == "start").count(), 1, "the run started over: {events:?}");
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(cell.join("summary.json")).expect("summary")).expect("json");
    assert_eq!(s["steps"], 3000);
    assert_eq!(status_json(dir, "sw", "60")[0]["state"], "done");
}

#[test]
fn status_tells_failed_and_not_started_and_slurm_scripts_run_a_cell() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path();
    dataset(dir);
    // Hopper data for a Walker2d task: the cell fails (the recorded env is another body).
    let file = sweep_file(dir, "f.toml", "algos = [\"bc\", \"nsac\"]\nseeds = [3]", 10, "");
    let text = std::fs::read_to_string(&file).expect("read").replacen("task = \"Hopper-v5\"", "task = \"Walker2d-v5\"", 1);
    std::fs::write(&file, text).expect("write");
    let f = file.to_str().expect("utf8");
    let (code, _, err) = nspg_in(
        dir,
        &[
            "sweep",
            "slurm",
            f,
            "--out",
            "sw",
            "--dry-run",
            "--partition",
            "debug",
            "--time",
            "00:10:00",
            "--max-parallel",
            "1",
            "--gpus-per-task",
            "1",
            "--sbatch-arg=--mem=1G",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let script = std::fs::read_to_string(dir.join("sw/sweep.sbatch")).expect("script");
    for line in [
        "#SBATCH --array=0-1%1",
        "#SBATCH --partition=debug",
        "#SBATCH --time=00:10:00",
        "#SBATCH --gpus-per-task=1",
        "#SBATCH --mem=1G",
        "#SBATCH --requeue",
    ] {
        assert!(script.contains(line), "{line} missing:\n{script}");
    }
    assert_eq!(script.matches("--resume").count(), 2, "{script}");
    let st = status_json(dir, "sw", "60");
    assert!(st.iter().all(|r| r["state"] == "not_started"), "{st:?}");
    // Run array task 1 (nsac) as Slurm would: bash with SLURM_ARRAY_TASK_ID set.
    let run = Command::new("bash")
        .arg(dir.join("sw/sweep.sbatch"))
        .env("SLURM_ARRAY_TASK_ID", "1")
        .env("RUST_BACKTRACE", "1")
        .env("SLURM_ARRAY_JOB_ID", "77")
        .output()
        .expect("bash");
    assert_eq!(run.status.code(), Some(1), "{}", String::from_utf8_lossy(&run.stderr));
    let st = status_json(dir, "sw", "60");
    assert_eq!((st[0]["state"].as_str(), st[1]["state"].as_str()), (Some("not_started"), Some("failed")), "{st:?}");
    let failure = st[1]["failure"].as_str().expect("failure lines");
    assert!(failure.contains("Walker2d-v5"), "{failure}");
    let exit: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("sw/Walker2d-v5-nsac-s3/exit.json")).expect("exit")).expect("json");
    assert_eq!((exit["code"].as_i64(), exit["job"].as_str()), (Some(1), Some("77_1")));
    // The pool reports the failures and names the logs.
    let (code, _, err) = nspg_in(dir, &["sweep", "run", f, "--out", "sw"]);
    assert_eq!(code, 1);
    assert!(err.contains("2 of 2 cells failed") && err.contains("train.log"), "{err}");

    // A Hopper sweep's array task trains its cell to the end; a done task exits at once.
    let ok = sweep_file(dir, "ok.toml", "algos = [\"bc\"]\nseeds = [0]", 10, "");
    let (code, _, err) = nspg_in(dir, &["sweep", "slurm", ok.to_str().expect("utf8"), "--out", "ok", "--dry-run"]);
    assert_eq!(code, 0, "{err}");
    for _ in 0..2 {
        let run = Command::new("bash").arg(dir.join("ok/sweep.sbatch")).env("SLURM_ARRAY_TASK_ID", "0").output().expect("bash");
        assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    }
    assert_eq!(status_json(dir, "ok", "60")[0]["state"], "done");
    let log = std::fs::read_to_string(dir.join("ok/Hopper-v5-bc-s0/train.log")).expect("log");
    assert!(log.contains("\"final_score\""), "{log}");

    // sbatch: missing, refusing, accepting.
    let o = ok.to_str().expect("utf8");
    let (code, _, err) = nspg_in(dir, &["sweep", "slurm", o, "--out", "ok", "--sbatch", "/nonexistent/sbatch"]);
    assert_ne!(code, 0);
    assert!(err.contains("/nonexistent/sbatch not found") && err.contains("--dry-run"), "{err}");
    let fake = |name: &str, body: &str| {
        let p = dir.join(name);
        std::fs::write(&p, format!("#!/bin/sh\n{body}\n")).expect("fake");
        use std::os::unix::fs::PermissionsExt as _;
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).expect("chmod");
        p.display().to_string()
    };
    let refuse = fake("refuse", "echo 'sbatch: error: invalid partition specified: gpu' >&2; exit 1");
    let (code, _, err) = nspg_in(dir, &["sweep", "slurm", o, "--out", "ok", "--sbatch", &refuse]);
    assert_ne!(code, 0);
    assert!(err.contains("refused") && err.contains("invalid partition specified"), "{err}");
    let accept = fake("accept", "test \"$1\" = --parsable && test -f \"$2\" && echo '4242;cluster'");
    let (code, out, err) = nspg_in(dir, &["sweep", "slurm", o, "--out", "ok", "--sbatch", &accept]);
    assert_eq!((code, out.trim()), (0, "4242"), "{err}");
}

#[test]
fn bad_sweep_files_are_errors_before_anything_starts() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path();
    dataset(dir);
    let cases: Vec<(&str, String, &str)> = vec![
        ("unknown field", "algos = [\"bc\"]\nseeds = [0]\njobs = 3".into(), "jobs"),
        ("empty grid", "algos = [\"nsac\"]\nseeds = [0]".into(), "empty list"),
        ("missing dataset file", "algos = [\"bc\"]\nseeds = [0]".into(), "does not exist"),
    ];
    for (what, head, want) in cases {
        let extra = if what == "empty grid" { "[grid]\n\"agent.lambda\" = []" } else { "" };
        let file = sweep_file(dir, "bad.toml", &head, 10, extra);
        if what == "missing dataset file" {
            let t = std::fs::read_to_string(&file).expect("read").replace("hopper.hdf5", "nope.hdf5");
            std::fs::write(&file, t).expect("write");
        }
        for cmd in [&["sweep", "run"][..], &["sweep", "slurm"][..]] {
            let mut args: Vec<&str> = cmd.to_vec();
            args.extend([file.to_str().expect("utf8"), "--out", "never", "--dry-run"]);
            if cmd[1] == "run" {
                args.pop();
            }
            let (code, _, err) = nspg_in(dir, &args);
            assert_ne!(code, 0, "{what}");
            assert!(err.contains(want) && !err.contains("panicked"), "{what}: {err}");
            assert!(!dir.join("never").exists(), "{what}: the sweep folder was created");
        }
    }
    // A task named twice maps two cells to one folder.
    let file =
        sweep_file(dir, "twice.toml", "algos = [\"bc\"]\nseeds = [0]", 10, "[[tasks]]\ntask = \"Hopper-v5\"\ndataset = \"other.hdf5\"");
    let (code, _, err) = nspg_in(dir, &["sweep", "run", file.to_str().expect("utf8"), "--out", "never"]);
    assert_ne!(code, 0);
    assert!(err.contains("two cells map to the folder Hopper-v5-bc-s0"), "{err}");
}

#[test]
fn train_resume_starts_a_fresh_folder_and_refuses_another_runs_config() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path();
    dataset(dir);
    let base = [
        "train",
        "--algo",
        "bc",
        "--task",
        "Hopper-v5",
        "--dataset",
        "hopper.hdf5",
        "--steps",
        "10",
        "--set",
        "train.eval_episodes=0",
        "--set",
        "agent.hidden_dims=[16]",
        "--set",
        "train.batch_size=8",
        "--quiet",
    ];
    let with = |extra: &[&str]| {
        let mut a: Vec<&str> = base.to_vec();
        a.extend(extra);
        nspg_in(dir, &a)
    };
    let (code, _, err) = with(&["--out", "fresh", "--resume"]);
    assert_eq!(code, 0, "--resume on a new folder starts the run: {err}");
    assert!(dir.join("fresh/summary.json").exists());
    // A folder killed before its first checkpoint: config.toml but no checkpoint.
    std::fs::create_dir_all(dir.join("early")).expect("mkdir");
    std::fs::copy(dir.join("fresh/config.toml"), dir.join("early/config.toml")).expect("copy");
    let (code, _, err) = with(&["--out", "early", "--resume"]);
    assert_eq!(code, 0, "{err}");
    std::fs::create_dir_all(dir.join("other")).expect("mkdir");
    let cfg = std::fs::read_to_string(dir.join("fresh/config.toml")).expect("cfg").replace("steps = 10", "steps = 11");
    std::fs::write(dir.join("other/config.toml"), &cfg).expect("write");
    let (code, _, err) = with(&["--out", "other", "--resume"]);
    assert_ne!(code, 0);
    assert!(err.contains("differs from the requested config"), "{err}");
    assert_eq!(std::fs::read_to_string(dir.join("other/config.toml")).expect("cfg"), cfg, "the other run's config was touched");
    let (code, _, err) = with(&["--out", "fresh"]);
    assert_ne!(code, 0, "a plain run into a finished folder still refuses");
    assert!(err.contains("--resume") && err.contains("--force"), "{err}");
}

#[test]
fn a_second_pool_leaves_cells_that_another_process_is_training() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path();
    dataset(dir);
    let file = sweep_file(dir, "p.toml", "algos = [\"bc\"]\nseeds = [0, 1]", 10, "");
    let f = file.to_str().expect("utf8");
    let (code, _, err) = nspg_in(dir, &["sweep", "slurm", f, "--out", "sw", "--dry-run"]);
    assert_eq!(code, 0, "{err}");
    // This test process plays the other trainer of cell s1: a fresh heartbeat with a live pid.
    let cell = dir.join("sw/Hopper-v5-bc-s1");
    std::fs::create_dir_all(&cell).expect("mkdir");
    let rec = nspg_agents::train::HeartbeatRecord {
        time: nspg_agents::train::unix_now(),
        step: 3,
        pid: std::process::id(),
        host: nspg_agents::train::host_name(),
    };
    std::fs::write(cell.join("heartbeat.json"), serde_json::to_vec(&rec).expect("json")).expect("write");
    let (code, out, err) = nspg_in(dir, &["sweep", "run", f, "--out", "sw"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("1 cells trained, 0 already done, 1 running elsewhere"), "{out}\n{err}");
    assert!(!cell.join("config.toml").exists(), "the pool trained a cell another process holds");
    // A heartbeat whose process is gone (a pid that cannot exist) is stale at once: the cell runs.
    let dead = nspg_agents::train::HeartbeatRecord { pid: u32::MAX, ..rec };
    std::fs::write(cell.join("heartbeat.json"), serde_json::to_vec(&dead).expect("json")).expect("write");
    let (code, out, err) = nspg_in(dir, &["sweep", "run", f, "--out", "sw"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("1 cells trained, 1 already done, 0 running elsewhere"), "{out}\n{err}");
}

#[test]
fn every_committed_sweep_file_plans_and_names_the_command_that_runs_it() {
    // The study sweeps under cli/sweeps/ are what the results pages cite: each must still plan
    // (its keys exist, its values pass validation, its algorithms have presets or say
    // allow_defaults) and its header must give the command that runs it.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps");
    let mut counts = std::collections::BTreeMap::new();
    for entry in std::fs::read_dir(&dir).expect("cli/sweeps") {
        let path = entry.expect("entry").path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let name = path.file_name().and_then(|n| n.to_str()).expect("name").to_string();
        let (_, plan) = nspg_cli::sweep::load(&path).unwrap_or_else(|e| panic!("{name}: {e:#}"));
        let text = std::fs::read_to_string(&path).expect("read");
        let runs = ["run", "slurm"].iter().any(|how| text.contains(&format!("nspg sweep {how} cli/sweeps/{name}")));
        assert!(runs, "{name}: its header names no `nspg sweep run|slurm cli/sweeps/{name}`");
        counts.insert(name, plan.cells.len());
    }
    // Some of them, with the cells their pages describe.
    assert_eq!(counts.get("cpu-pen.toml"), Some(&18), "3 algorithms x 3 seeds x 2 tasks: {counts:?}");
    assert_eq!(counts.get("cpu-ogbench-baselines.toml"), Some(&13), "6 ReBRAC + 6 IQL alphas and one FQL cell: {counts:?}");
    assert_eq!(counts.get("cpu-ogbench-nsac-guidance.toml"), Some(&4), "NSAC, lambda 300 and 30 x both last steps: {counts:?}");
    assert_eq!(counts.get("cpu-ogbench-cube-tasks.toml"), Some(&10), "IQL and BC on the five cube tasks: {counts:?}");
    assert_eq!(counts.get("cpu-ogbench-nsac-pessimism.toml"), Some(&2), "NSAC with rho 1, lambda 300 and 30: {counts:?}");
    assert_eq!(counts.get("cpu-antmaze-baselines.toml"), Some(&2), "IQL and FQL on AntMaze, seed 0: {counts:?}");
    assert_eq!(counts.get("cpu-antmaze-iql-long.toml"), Some(&1), "IQL on AntMaze for 300k steps: {counts:?}");
    assert_eq!(counts.get("cpu-antmaze-nsac-long.toml"), Some(&1), "NSAC on AntMaze for 300k steps: {counts:?}");
    assert_eq!(counts.get("cpu-puzzle-baselines.toml"), Some(&13), "6 IQL + 6 ReBRAC alphas and one FQL cell on puzzle-3x3: {counts:?}");
    assert_eq!(counts.get("cpu-rebrac-long.toml"), Some(&1), "ReBRAC on cube-single for 300k steps: {counts:?}");
    assert_eq!(counts.get("cpu-puzzle-fql-long.toml"), Some(&1), "FQL on puzzle-3x3 for 300k steps: {counts:?}");
    assert_eq!(counts.get("cpu-cube-long.toml"), Some(&2), "NSAC and FQL on cube-single for 300k steps: {counts:?}");
}
