//! Updates that do not report their metrics (the training loop's steps between logging) train
//! exactly like reporting ones. Its own test binary: libtorch's generator is process-global, so
//! no other test may draw from it meanwhile.

use nspg_agents::algo::agent::{AgentConfig, Algo, Batch, DiffusionAgent};
use tch::{Device, Kind, Tensor};

fn batch(rows: i64) -> Batch {
    let f = (Kind::Float, Device::Cpu);
    Batch {
        obs: Tensor::randn([rows, 3], f),
        actions: Tensor::randn([rows, 2], f).clamp(-0.9, 0.9),
        rewards: Tensor::randn([rows], f),
        next_obs: Tensor::randn([rows, 3], f),
        masks: Tensor::ones([rows], f),
        next_actions: None,
    }
}

#[test]
fn quiet_updates_train_exactly_like_reporting_ones() {
    for algo in [Algo::Nsac, Algo::Dac] {
        let cfg = AgentConfig {
            algo,
            hidden_dims: vec![16, 16],
            num_critics: 3,
            num_target_samples: 4,
            eval_candidates: 6,
            ..AgentConfig::default()
        };
        tch::manual_seed(9);
        let batches: Vec<Batch> = (0..3).map(|_| batch(16)).collect();
        let mut loud = DiffusionAgent::new(cfg.clone(), 3, 2, Device::Cpu, 7).expect("agent");
        let mut quiet = DiffusionAgent::new(cfg, 3, 2, Device::Cpu, 7).expect("agent");
        for b in &batches {
            assert!(!loud.update(b).expect("update").is_empty());
            assert!(quiet.update_reporting(b, false).expect("update").is_empty());
        }
        for ((n, a), (_, b)) in loud.named_tensors().iter().zip(quiet.named_tensors().iter()) {
            assert!(a.equal(b), "{algo:?}: {n} differs between reporting and quiet updates");
        }
    }
}
