//! ReBRAC, IQL and FQL against hand computations and the reference's rules (`baselines.md`): each
//! loss on a tiny batch, gradients that reach only the network a loss trains, targets that are
//! EMAs of the pre-step weights, ReBRAC's delayed actor and targets, and every baseline building,
//! updating and acting on states and on frames.

use std::collections::BTreeMap;

use nspg_agents::algo::agent::{AgentConfig, Algo, Batch};
use nspg_agents::algo::baseline::OnlineNets;
use nspg_agents::algo::{Agent, build, fql, iql, rebrac};
use nspg_agents::nn::encoder::EncoderKind;
use tch::nn::VarStore;
use tch::{Device, Kind, Tensor};

/// libtorch's generator is process-global: every test here seeds or draws from it, so each
/// takes this lock (a reloaded agent's update is compared with the original's under one seed).
static TORCH_RNG: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn lock() -> std::sync::MutexGuard<'static, ()> {
    TORCH_RNG.lock().unwrap_or_else(|e| e.into_inner())
}

fn t2(v: &[f32], rows: i64) -> Tensor {
    Tensor::from_slice(v).view([rows, -1])
}

fn vec(t: &Tensor) -> Vec<f64> {
    Vec::<f64>::try_from(t.to_kind(Kind::Double).reshape([-1])).expect("vec")
}

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < tol)
}

#[test]
fn each_loss_matches_a_hand_computation() {
    let _guard = lock();
    // IQL's expectile: residuals 1 (weight τ) and −2 (weight 1 − τ).
    let l = iql::expectile_loss(&Tensor::from_slice(&[1.0f32, -2.0]), 0.9).double_value(&[]);
    assert!((l - (0.9 * 1.0 + 0.1 * 4.0) / 2.0).abs() < 1e-6, "{l}");
    // AWR: μ = 0, a = (1, 0), A = 0.1, α = 10: w = e, log π = −½ − log 2π.
    let mu = t2(&[0.0, 0.0], 1);
    let a = t2(&[1.0, 0.0], 1);
    let (loss, w) = iql::awr_loss(&mu, &a, &Tensor::from_slice(&[0.1f32]), 10.0);
    let want = std::f64::consts::E * (0.5 + (2.0 * std::f64::consts::PI).ln());
    assert!((loss.double_value(&[]) - want).abs() < 1e-4, "{} vs {want}", loss.double_value(&[]));
    assert!((w.double_value(&[0]) - std::f64::consts::E).abs() < 1e-5);
    // The weight, not the advantage, is clipped at 100.
    let (_, w) = iql::awr_loss(&mu, &a, &Tensor::from_slice(&[1.0f32]), 10.0);
    assert_eq!(w.double_value(&[0]), iql::MAX_WEIGHT);
    // ReBRAC's target: min over the heads (1, 0), minus α_c·‖ã − a'‖² (0.25, 1) with α_c = 2,
    // r = 1, masks (1, 0), γ = 0.9.
    let q = Tensor::from_slice(&[1.0f32, 3.0, 2.0, 0.0]).view([2, 2]);
    let (at, an) = (t2(&[0.5, 0.0], 2), t2(&[0.0, 1.0], 2));
    let (r, m) = (Tensor::from_slice(&[1.0f32, 1.0]), Tensor::from_slice(&[1.0f32, 0.0]));
    let y = rebrac::critic_target(&q, &at, Some(&an), &r, &m, 0.9, 2.0);
    assert!(close(&vec(&y), &[1.0 + 0.9 * (1.0 - 0.5), 1.0], 1e-6), "{:?}", vec(&y));
    // α_c = 0 ignores the next actions.
    let y0 = rebrac::critic_target(&q, &at, None, &r, &m, 0.9, 0.0);
    assert!(close(&vec(&y0), &[1.9, 1.0], 1e-6), "{:?}", vec(&y0));
    // ReBRAC's actor: −mean(q)/mean|q| = 1 for q = (−2, −4); BC Σ_j over dims, mean over rows = 0.625.
    let (loss, bc) =
        rebrac::actor_loss(&Tensor::from_slice(&[-2.0f32, -4.0]), &t2(&[0.5, 0.0, 0.0, 0.0], 2), &t2(&[0.0, 0.0, 0.0, 1.0], 2), 2.0);
    assert!((bc.double_value(&[]) - 0.625).abs() < 1e-6 && (loss.double_value(&[]) - 2.25).abs() < 1e-6);
    // FQL's flow path and matching loss: x_t at t = 1/4, the exact velocity a − x₀ has loss 0.
    let (x0, a, t) = (t2(&[0.0, 1.0], 1), t2(&[1.0, 0.0], 1), t2(&[0.25], 1));
    assert!(close(&vec(&fql::flow_path(&x0, &a, &t)), &[0.25, 0.75], 1e-7));
    assert_eq!(fql::flow_matching_loss(&t2(&[1.0, -1.0], 1), &x0, &a).double_value(&[]), 0.0);
    assert!((fql::flow_matching_loss(&t2(&[0.0, 0.0], 1), &x0, &a).double_value(&[]) - 1.0).abs() < 1e-7);
}

#[test]
fn a_term_trains_its_own_network_and_targets_mix_the_pre_step_weights() {
    let _guard = lock();
    let vs = VarStore::new(Device::Cpu);
    let wa = vs.root().sub("a").var("w", &[1], tch::nn::Init::Const(2.0));
    let wb = vs.root().sub("b").var("w", &[1], tch::nn::Init::Const(3.0));
    let tvs = VarStore::new(Device::Cpu);
    let _tb = tvs.root().sub("b").var("w", &[1], tch::nn::Init::Const(0.0));
    let mut nets = OnlineNets::new(vs, tvs, 0.1).expect("nets");
    // The target starts as a copy of the online net it shadows.
    let target = |n: &OnlineNets| n.named_tensors().into_iter().find(|(k, _)| k == "target/b.w").expect("target").1.double_value(&[0]);
    assert_eq!(target(&nets), 3.0);
    // x → b(a(x)) = wb·wa·x owned by a: a gets ∂/∂wa = wb·x, b gets nothing from it;
    // (wb − 1)² owned by b: b gets 2(wb − 1).
    let x = Tensor::from_slice(&[1.5f32]);
    let through = (&wb * &wa * &x).sum(Kind::Float);
    let own = (&wb - 1.0).square().sum(Kind::Float);
    let g = nets.gradients(&[(&through, "a"), (&own, "b")]).expect("gradients");
    let names = nets.opt.names().to_vec();
    let grad = |n: &str| g[names.iter().position(|k| k == n).expect("name")].double_value(&[0]);
    assert_eq!((grad("a.w"), grad("b.w")), (3.0 * 1.5, 2.0 * 2.0));
    // The EMA mixes the weights from before the step: τ·3 + (1 − τ)·3 = 3 however far Adam moves b.
    nets.step(g, &["b"], 0.5);
    assert_eq!(target(&nets), 3.0);
    assert!(wb.double_value(&[0]) < 3.0 && wa.double_value(&[0]) < 2.0, "both stepped");
    let wb1 = wb.double_value(&[0]);
    let g = nets.gradients(&[(&(&wb - 1.0).square().sum(Kind::Float), "b")]).expect("gradients");
    nets.step(g, &["b"], 0.5);
    // A loss with no graph is an error, not a panic inside libtorch.
    assert!(nets.gradients(&[(&Tensor::from_slice(&[1.0f32]).sum(Kind::Float), "a")]).is_err());
    assert!((target(&nets) - (0.5 * wb1 + 0.5 * 3.0)).abs() < 1e-6, "{} vs {}", target(&nets), 0.5 * wb1 + 1.5);
}

fn tiny(algo: Algo) -> AgentConfig {
    let mut cfg = AgentConfig { algo, ..AgentConfig::default() };
    cfg.rebrac.hidden_dims = vec![16, 16];
    cfg.iql.hidden_dims = vec![16, 16];
    cfg.fql.hidden_dims = vec![16, 16];
    cfg.fql.flow_steps = 3;
    cfg.rebrac.alpha_actor = 0.1;
    cfg.rebrac.alpha_critic = 0.1;
    cfg
}

fn batch(obs: Tensor, next_obs: Tensor, rows: i64, d: i64) -> Batch {
    let f = (Kind::Float, Device::Cpu);
    Batch {
        obs,
        actions: Tensor::rand([rows, d], f) * 1.8 - 0.9,
        rewards: -Tensor::rand([rows], f),
        next_obs,
        masks: Tensor::ones([rows], f),
        next_actions: Some(Tensor::rand([rows, d], f) * 1.8 - 0.9),
    }
}

fn state_batch(rows: i64, ds: i64, d: i64) -> Batch {
    let f = (Kind::Float, Device::Cpu);
    batch(Tensor::randn([rows, ds], f), Tensor::randn([rows, ds], f), rows, d)
}

fn tensors(agent: &dyn Agent, prefix: &str) -> BTreeMap<String, Tensor> {
    agent.named_tensors().into_iter().filter(|(k, _)| k.starts_with(prefix)).map(|(k, t)| (k, t.copy())).collect()
}

fn moved(a: &BTreeMap<String, Tensor>, b: &BTreeMap<String, Tensor>) -> bool {
    a.iter().any(|(k, t)| (t - &b[k]).abs().max().double_value(&[]) > 0.0)
}

#[test]
fn rebrac_updates_its_actor_and_targets_every_second_iteration_only() {
    let _guard = lock();
    tch::manual_seed(0);
    let mut agent = build(tiny(Algo::Rebrac), &[3], 2, Device::Cpu, 1).expect("agent");
    let b = state_batch(8, 3, 2);
    let (actor0, targets0) = (tensors(agent.as_ref(), "online/actor"), tensors(agent.as_ref(), "target/"));
    // Iteration 1: critic only; the targets stay, the actor has no gradient and no momentum yet.
    let m = agent.update_reporting(&b, true).expect("1");
    assert!(m.contains_key("losses/critic") && !m.contains_key("losses/actor"), "{m:?}");
    assert!(!moved(&targets0, &tensors(agent.as_ref(), "target/")) && !moved(&actor0, &tensors(agent.as_ref(), "online/actor")));
    // Iteration 2: the actor and both targets move.
    let m = agent.update_reporting(&b, true).expect("2");
    assert!(m.contains_key("losses/actor") && m.contains_key("losses/bc"), "{m:?}");
    let (actor2, targets2) = (tensors(agent.as_ref(), "online/actor"), tensors(agent.as_ref(), "target/"));
    assert!(moved(&targets0, &targets2) && moved(&actor0, &actor2));
    // Iteration 3: critic only, the targets stay, but Adam's momentum still moves the actor.
    let m = agent.update_reporting(&b, true).expect("3");
    assert!(!m.contains_key("losses/actor"), "{m:?}");
    assert!(!moved(&targets2, &tensors(agent.as_ref(), "target/")));
    assert!(moved(&actor2, &tensors(agent.as_ref(), "online/actor")), "momentum moves the actor on critic-only steps");
    // α_c > 0 without the dataset's next actions is an error naming the field, not a wrong target.
    let mut no_next = state_batch(8, 3, 2);
    no_next.next_actions = None;
    let e = agent.update_reporting(&no_next, false).expect_err("needs next actions").to_string();
    assert!(e.contains("alpha_critic"), "{e}");
}

#[test]
fn every_baseline_trains_acts_and_round_trips_on_states_and_frames() {
    let _guard = lock();
    for algo in [Algo::Rebrac, Algo::Iql, Algo::Fql] {
        for pixels in [false, true] {
            tch::manual_seed(2);
            let mut cfg = tiny(algo);
            let (shape, b) = if pixels {
                cfg.encoder = EncoderKind::ImpalaSmall;
                let u8s = || Tensor::randint(256, [6, 16, 16, 6], (Kind::Uint8, Device::Cpu));
                (vec![16, 16, 6], batch(u8s(), u8s(), 6, 2))
            } else {
                (vec![5], state_batch(6, 5, 2))
            };
            let mut agent = build(cfg.clone(), &shape, 2, Device::Cpu, 3).expect("agent");
            let critic0 = tensors(agent.as_ref(), "online/critic");
            for _ in 0..3 {
                let m = agent.update_reporting(&b, true).expect("update");
                assert!(
                    m.values().all(|v| v.is_finite()) && m.contains_key("losses/critic") && m.contains_key("stats/q_data"),
                    "{algo:?}: {m:?}"
                );
            }
            assert!(moved(&critic0, &tensors(agent.as_ref(), "online/critic")), "{algo:?}: the critic trains");
            assert_eq!(agent.steps_done(), 3);
            let a = agent.act(&b.obs);
            assert_eq!(a.size(), vec![6, 2]);
            assert!(vec(&a).iter().all(|x| (-1.0..=1.0).contains(x)), "{algo:?}: actions in the box");
            // A fresh agent loaded from the state is the same agent: same tensors, same next update.
            let mut copy = build(cfg, &shape, 2, Device::Cpu, 3).expect("copy");
            copy.load(&agent.named_tensors().into_iter().collect(), &agent.scalars()).expect("load");
            assert_eq!(copy.steps_done(), 3);
            tch::manual_seed(9);
            let ma = agent.update_reporting(&b, true).expect("a");
            tch::manual_seed(9);
            let mb = copy.update_reporting(&b, true).expect("b");
            assert_eq!(ma, mb, "{algo:?} pixels={pixels}: a reloaded agent updates identically");
            // A batch of the wrong shape is an error naming the shapes.
            let bad = state_batch(6, 4, 2);
            assert!(agent.update_reporting(&bad, false).expect_err("shape").to_string().contains("agent expects"));
        }
    }
}

#[test]
fn evaluation_actions_follow_each_reference() {
    let _guard = lock();
    let obs = Tensor::randn([4, 5], (Kind::Float, Device::Cpu));
    // ReBRAC's tanh(μ) and IQL's clip(μ) are deterministic; FQL samples fresh noise each call.
    for (algo, deterministic) in [(Algo::Rebrac, true), (Algo::Iql, true), (Algo::Fql, false)] {
        let agent = build(tiny(algo), &[5], 2, Device::Cpu, 4).expect("agent");
        let (a, b) = (agent.act(&obs), agent.act(&obs));
        let same = (&a - &b).abs().max().double_value(&[]) == 0.0;
        assert_eq!(same, deterministic, "{algo:?}");
    }
}
