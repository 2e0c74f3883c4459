//! Fuzzing of the run files a user or a disk can corrupt: a checkpoint's `state.json` (read by
//! `--resume` and by `load_policy`) and a `--config` TOML file. Valid files are mutated (bit
//! flips, truncations, byte overwrites, numbers swapped for extreme or ill-typed values) with a
//! fixed seed (`FUZZ_SEED` to hunt with another, `FUZZ_CASES` for more); every read must return
//! Ok or Err, never panic (an abort would end this test binary).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use nspg_agents::algo::agent::{AgentConfig, Algo, DiffusionAgent};
use nspg_agents::checkpoint::{load_checkpoint, load_policy, save_checkpoint};
use nspg_agents::config::resolve_config;
use nspg_agents::data::EpochSampler;
use nspg_envs::Rng;
use tch::Device;

fn cases() -> usize {
    std::env::var("FUZZ_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(150)
}

fn rng() -> Rng {
    Rng::seed_from_u64(std::env::var("FUZZ_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(11))
}

const SWAPS: [&str; 12] = ["-1", "0", "1e308", "-1e308", "NaN", "1e400", "99999999999999999999", "\"x\"", "null", "[]", "{}", "3.5"];

/// One mutation of `bytes`.
fn mutate(bytes: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut b = bytes.to_vec();
    let pick = |rng: &mut Rng, n: usize| (rng.next_f64() * n as f64) as usize % n.max(1);
    match pick(rng, 4) {
        0 => {
            for _ in 0..1 + pick(rng, 3) {
                let i = pick(rng, b.len());
                b[i] ^= 1 << pick(rng, 8);
            }
        }
        1 => b.truncate(pick(rng, b.len())),
        2 => {
            let i = pick(rng, b.len());
            b[i] = b" -0123456789.e\"[]{},:=\n#x"[pick(rng, 25)];
        }
        _ => {
            // Swap one number token for an extreme or ill-typed value.
            let text = String::from_utf8_lossy(&b).into_owned();
            let starts: Vec<usize> = text
                .char_indices()
                .filter(|&(i, c)| c.is_ascii_digit() && (i == 0 || !text.as_bytes()[i - 1].is_ascii_alphanumeric()))
                .map(|(i, _)| i)
                .collect();
            if let Some(&s) = starts.get(pick(rng, starts.len())) {
                let e = text[s..].find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-')).map_or(text.len(), |k| s + k);
                b = format!("{}{}{}", &text[..s], SWAPS[pick(rng, SWAPS.len())], &text[e..]).into_bytes();
            }
        }
    }
    b
}

fn small() -> AgentConfig {
    AgentConfig {
        algo: Algo::Nsac,
        hidden_dims: vec![8, 8],
        num_critics: 2,
        num_target_samples: 2,
        eval_candidates: 2,
        ..AgentConfig::default()
    }
}

#[test]
fn corrupted_checkpoint_state_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = dir.path();
    let agent = DiffusionAgent::new(small(), 3, 2, Device::Cpu, 0).expect("agent");
    let ck = save_checkpoint(run, &agent, &EpochSampler::new(10, 0), &[(1, 0.5)]).expect("save");
    let state = ck.join("state.json");
    let valid = std::fs::read(&state).expect("read");
    assert!(load_policy(run).is_ok(), "the valid checkpoint loads");
    let mut rng = rng();
    let (mut ok, mut err) = (0, 0);
    for case in 0..cases() {
        let bad = mutate(&valid, &mut rng);
        std::fs::write(&state, &bad).expect("write");
        let r = catch_unwind(AssertUnwindSafe(|| {
            let policy = load_policy(run).map(|_| ());
            let mut fresh = DiffusionAgent::new(small(), 3, 2, Device::Cpu, 0).expect("agent");
            let resumed = load_checkpoint(run, &mut fresh, &mut EpochSampler::new(10, 0)).map(|_| ());
            (policy, resumed)
        }));
        match r {
            Ok((p, q)) => {
                for x in [p, q] {
                    match x {
                        Ok(()) => ok += 1,
                        Err(e) => {
                            assert!(!e.to_string().is_empty());
                            err += 1;
                        }
                    }
                }
            }
            Err(_) => panic!("case {case}: reading this state.json panicked:\n{}", String::from_utf8_lossy(&bad)),
        }
    }
    assert!(err > 0, "the mutations produced no invalid file ({ok} loads)");
    // A dimension that would build gigabyte networks is refused before anything is allocated.
    let mut doc: serde_json::Value = serde_json::from_slice(&valid).expect("json");
    doc["agent"]["obs_shape"] = serde_json::json!([1 << 24]);
    std::fs::write(&state, serde_json::to_vec(&doc).expect("json")).expect("write");
    let e = load_policy(run).expect_err("huge obs_shape");
    assert!(e.to_string().contains("obs_shape"), "{e}");
    doc["agent"]["obs_shape"] = serde_json::json!([3]);
    doc["agent"]["act_dim"] = serde_json::json!(1i64 << 30);
    std::fs::write(&state, serde_json::to_vec(&doc).expect("json")).expect("write");
    let e = load_policy(run).expect_err("huge act_dim");
    assert!(e.to_string().contains("act_dim"), "{e}");
}

#[test]
fn corrupted_config_toml_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("run.toml");
    let valid = std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/nsac/hopper-medium-v2.toml")).expect("preset");
    std::fs::write(&path, &valid).expect("write");
    assert!(resolve_config(Algo::Nsac, "hopper-medium-v2", Some(&path), &[]).is_ok(), "the preset itself resolves");
    let mut rng = rng();
    let mut err = 0;
    for case in 0..cases() * 2 {
        let bad = mutate(&valid, &mut rng);
        std::fs::write(&path, &bad).expect("write");
        match catch_unwind(AssertUnwindSafe(|| resolve_config(Algo::Nsac, "hopper-medium-v2", Some(&path), &[]))) {
            Ok(Ok(cfg)) => {
                // Whatever resolves passed validation: sizes a run can be built from.
                assert!(cfg.train.steps >= 1 && cfg.agent.hidden_dims.iter().all(|&h| h >= 1), "case {case}");
            }
            Ok(Err(_)) => err += 1,
            Err(_) => panic!("case {case}: resolving this config panicked:\n{}", String::from_utf8_lossy(&bad)),
        }
    }
    assert!(err > 0, "the mutations produced no invalid config");
}
