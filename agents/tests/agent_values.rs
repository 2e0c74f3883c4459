//! The agent's production paths checked against values recomputed with plain loops from the same
//! random draws: the Bellman LCB target on a non-terminal batch and the argmax selection of
//! `act()`. The libtorch generator is process-global, so these tests hold one lock.

use std::sync::Mutex;

use nspg_agents::algo::agent::{AgentConfig, Algo, Batch, DiffusionAgent, TargetReduction};
use tch::{Device, Kind, Tensor};

static RNG: Mutex<()> = Mutex::new(());

fn small(algo: Algo) -> AgentConfig {
    AgentConfig { algo, hidden_dims: vec![16, 16], num_critics: 3, num_target_samples: 4, eval_candidates: 6, ..AgentConfig::default() }
}

fn to_vec(t: &Tensor) -> Vec<f64> {
    Vec::<f64>::try_from(t.to_kind(Kind::Double).reshape([-1])).expect("vec")
}

#[test]
fn bellman_lcb_target_on_a_non_terminal_batch() {
    let _g = RNG.lock().unwrap_or_else(|e| e.into_inner());
    let f = (Kind::Float, Device::Cpu);
    let cases = [(0.0, TargetReduction::Mean), (1.5, TargetReduction::Mean), (0.0, TargetReduction::Max), (1.5, TargetReduction::Max)];
    for (rho, red) in cases {
        let cfg = AgentConfig { rho, target_reduction: red, gamma: 0.9, ..small(Algo::Nsac) };
        let (n, h) = (cfg.num_target_samples as usize, cfg.num_critics as usize);
        // A fresh agent: the target actor equals the online one, so `sample_policy` redraws its samples.
        let agent = DiffusionAgent::new(cfg, 3, 2, Device::Cpu, 1).expect("agent");
        tch::manual_seed(9);
        let bsz = 5usize;
        let b = Batch {
            obs: Tensor::randn([5, 3], f),
            actions: Tensor::randn([5, 2], f).clamp(-0.9, 0.9),
            rewards: Tensor::randn([5], f),
            next_obs: Tensor::randn([5, 3], f),
            masks: Tensor::from_slice(&[1.0f32, 1.0, 0.0, 1.0, 1.0]),
            next_actions: None,
        };
        tch::manual_seed(21);
        let y = to_vec(&agent.bellman_target(&b));
        tch::manual_seed(21);
        let s_rep = b.next_obs.repeat_interleave_self_int(n as i64, 0, None);
        let a = agent.sample_policy(&s_rep);
        let q = to_vec(&agent.target_q_heads(&s_rep, &a)); // (H, B·N), row i·N + j = sample j of state i
        let (r, m) = (to_vec(&b.rewards), to_vec(&b.masks));
        for i in 0..bsz {
            let per_head: Vec<f64> = (0..h)
                .map(|hh| {
                    let row = &q[hh * bsz * n + i * n..][..n];
                    match red {
                        TargetReduction::Mean => row.iter().sum::<f64>() / n as f64,
                        TargetReduction::Max => row.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                    }
                })
                .collect();
            let mean = per_head.iter().sum::<f64>() / h as f64;
            let std = (per_head.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / h as f64).sqrt();
            let want = r[i] + 0.9 * m[i] * (mean - rho * std);
            assert!((y[i] - want).abs() < 1e-5, "rho {rho} {red:?} row {i}: {} vs {want}", y[i]);
            if m[i] > 0.0 {
                assert!((y[i] - r[i]).abs() > 1e-4, "a non-terminal row bootstraps");
            }
        }
        assert!((y[2] - r[2]).abs() < 1e-6, "the terminal row keeps only its reward");
    }
}

#[test]
fn act_returns_the_argmax_candidate_of_each_state() {
    let _g = RNG.lock().unwrap_or_else(|e| e.into_inner());
    let agent = DiffusionAgent::new(small(Algo::Nsac), 3, 2, Device::Cpu, 2).expect("agent");
    let n = agent.cfg.eval_candidates as usize;
    tch::manual_seed(3);
    let obs = Tensor::randn([8, 3], (Kind::Float, Device::Cpu)) * 2.0;
    tch::manual_seed(17);
    let got = to_vec(&agent.act(&obs));
    tch::manual_seed(17);
    let s_rep = obs.repeat_interleave_self_int(n as i64, 0, None);
    let cand = agent.sample_policy(&s_rep);
    let q = to_vec(&agent.q_value(&s_rep, &cand));
    let c = to_vec(&cand);
    let mut non_first = 0;
    for i in 0..8usize {
        let row = &q[i * n..][..n];
        let best = (0..n).fold(0, |b, j| if row[j] > row[b] { j } else { b });
        non_first += usize::from(best != 0);
        for d in 0..2 {
            let want = c[(i * n + best) * 2 + d].clamp(-1.0, 1.0);
            assert!((got[i * 2 + d] - want).abs() < 1e-6, "state {i} dim {d}: {} vs {want} (best {best})", got[i * 2 + d]);
        }
    }
    assert!(non_first > 0, "the check needs states whose best candidate is not the first");
}

#[test]
fn bc_acts_with_one_policy_sample() {
    let _g = RNG.lock().unwrap_or_else(|e| e.into_inner());
    let agent = DiffusionAgent::new(small(Algo::Bc), 3, 2, Device::Cpu, 3).expect("agent");
    tch::manual_seed(4);
    let obs = Tensor::randn([5, 3], (Kind::Float, Device::Cpu));
    tch::manual_seed(8);
    let a = agent.act(&obs);
    tch::manual_seed(8);
    let one = agent.sample_policy(&obs).clamp(-1.0, 1.0);
    assert_eq!(a.size(), vec![5, 2]);
    assert!((a - one).abs().max().double_value(&[]) < 1e-7, "BC acts with one sample, not the best of several");
}

#[test]
fn update_statistics_have_their_defined_values() {
    let _g = RNG.lock().unwrap_or_else(|e| e.into_inner());
    let f = (Kind::Float, Device::Cpu);
    tch::manual_seed(12);
    let b = Batch {
        obs: Tensor::randn([32, 3], f),
        actions: Tensor::randn([32, 2], f).clamp(-0.9, 0.9),
        rewards: Tensor::randn([32], f),
        next_obs: Tensor::randn([32, 3], f),
        masks: Tensor::ones([32], f),
        next_actions: None,
    };
    for algo in [Algo::Nsac, Algo::Dac] {
        let run = |lambda: f64, eta: f64| {
            let mut agent = DiffusionAgent::new(AgentConfig { lambda, eta, ..small(algo) }, 3, 2, Device::Cpu, 5).expect("agent");
            let m = agent.update(&b).expect("update");
            (m, agent)
        };
        let (m1, agent) = run(1.0, 1.0);
        // q_data: the target critic (as it is after the update) on the batch's own actions.
        let q_data = agent.q_value(&b.obs, &b.actions).mean(Kind::Float).double_value(&[]);
        assert!((m1["stats/q_data"] - q_data).abs() < 1e-6, "{algo:?}: {} vs {q_data}", m1["stats/q_data"]);
        assert!(m1["stats/q_policy"].is_finite() && m1["stats/q_policy"] != m1["stats/q_data"]);
        // guidance_to_bc = ‖λ·sqrt(1 − ᾱ_k)·g‖ / ‖2η(ε̂ − ε)‖: the first update draws the same noise
        // and starts from the same weights whatever λ and η are, so the ratio scales as λ/η.
        let (m2, _) = run(2.0, 1.0);
        let (m3, _) = run(1.0, 4.0);
        let r = m1["stats/guidance_to_bc"];
        assert!(r > 0.0, "{algo:?}: {r}");
        assert!((m2["stats/guidance_to_bc"] / r - 2.0).abs() < 1e-4, "{algo:?}: {} vs 2·{r}", m2["stats/guidance_to_bc"]);
        assert!((m3["stats/guidance_to_bc"] / r - 0.25).abs() < 1e-4, "{algo:?}: {} vs {r}/4", m3["stats/guidance_to_bc"]);
    }
}
