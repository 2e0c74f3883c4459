//! The OGBench dataset library functions from the command line, for the Python parity tests
//! (`tests/parity/test_ogbench_dataset.py`) until `nspg dataset` wires them:
//!
//! ```text
//! ogbench_dataset load FILE OUT.npz [--compact] [--add-info] [--task SINGLETASK_ENV_ID]
//! ogbench_dataset generate DATASET OUT.npz [--episodes N] [--val-episodes N] [--steps N] [--seed N] [--threads N] [--quality fast|reference]
//! ogbench_dataset info FILE
//! ogbench_dataset zip64 OUT.npz
//! ```
//!
//! `load` writes the dict `ogbench.load_dataset` returns (plus `rewards` and `masks` of the
//! singletask relabelling with `--task`) as an uncompressed npz.

use std::path::PathBuf;

use nspg_datasets::Array;
use nspg_datasets::ogbench::{LoadOptions, load, relabel};

type Res<T> = Result<T, Box<dyn std::error::Error>>;

fn flag(args: &[String], name: &str) -> bool {
    args.iter().any(|a| a == name)
}

fn value(args: &[String], name: &str) -> Option<String> {
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned()
}

fn number(args: &[String], name: &str, default: u64) -> Res<u64> {
    Ok(match value(args, name) {
        Some(v) => v.parse().map_err(|_| format!("{name} {v}: not a number"))?,
        None => default,
    })
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("load") if args.len() >= 3 => {
            let opts = LoadOptions { compact: flag(&args, "--compact"), add_info: flag(&args, "--add-info"), ..Default::default() };
            let ds = load(&PathBuf::from(&args[1]), &opts)?;
            if args[2] == "-" {
                // Load only (for peak-memory measurements).
                println!("{} transitions", ds.len());
                return Ok(());
            }
            let mut arrays = ds.to_arrays()?;
            if let Some(task) = value(&args, "--task") {
                let r = relabel(&ds, &nspg_envs::manipulation::singletask_goal(&task)?)?;
                arrays.insert("rewards".into(), Array::F32(ndarray::Array1::from(r.rewards).into_dyn()));
                arrays.insert("masks".into(), Array::F32(ndarray::Array1::from(r.masks).into_dyn()));
            }
            let list: Vec<(&str, Array)> = arrays.iter().map(|(k, a)| (k.as_str(), a.clone())).collect();
            nspg_datasets::write_npz(&PathBuf::from(&args[2]), &list, false)?;
        }
        Some("generate") if args.len() >= 3 => {
            use nspg_behaviour::play::{PlayConfig, generate_play};
            let mut cfg = PlayConfig::new(&args[1], &PathBuf::from(&args[2]));
            cfg.episodes = number(&args, "--episodes", 1000)? as usize;
            cfg.val_episodes = number(&args, "--val-episodes", cfg.episodes as u64 / 10)? as usize;
            cfg.episode_steps = number(&args, "--steps", 1001)? as usize;
            cfg.seed = number(&args, "--seed", 0)?;
            cfg.threads = number(&args, "--threads", cfg.threads as u64)? as usize;
            if let Some(q) = value(&args, "--quality") {
                cfg.render_quality = nspg_envs::Quality::parse(&q)?;
            }
            let s = generate_play(&cfg, &mut |_| {})?;
            println!("{}", serde_json::to_string(&s)?);
        }
        Some("zip64") if args.len() >= 2 => {
            // A small file whose entries are all in ZIP64 form, as those of a > 4 GiB array are.
            use nspg_datasets::npz_stream::{NpyDtype, NpzStreamWriter};
            let mut w = NpzStreamWriter::create(&PathBuf::from(&args[1]), true)?.force_zip64();
            w.start_array("observations", NpyDtype::U8, &[3, 64, 64, 3])?;
            for r in 0..3u8 {
                w.write_u8(&vec![r; 64 * 64 * 3])?;
            }
            w.start_array("terminals", NpyDtype::Bool, &[3])?;
            w.write_bool(&[false, false, true])?;
            w.finish("{\"zip64\": true}")?;
        }
        Some("info") if args.len() >= 2 => {
            let info = nspg_datasets::dataset_info(&PathBuf::from(&args[1]), None)?;
            println!("{}", serde_json::to_string(&info)?);
        }
        _ => return Err(
            "usage: ogbench_dataset load FILE OUT.npz [--compact] [--add-info] [--task ID] | generate DATASET OUT.npz [...] | info FILE"
                .into(),
        ),
    }
    Ok(())
}
