//! The paper's toy example: the NSPG Monte-Carlo estimator against the analytic gradient, and the
//! ordering of the high-value-mode share that is observed robustly (guided > BC).

use nspg_agents::algo::agent::Algo;
use nspg_agents::algo::nsac::{McLastStep, NsacConfig};
use nspg_cli::toy::{Toy, ToyTrainConfig, estimator_error, mc_check, train_toy, train_toy_run};

#[test]
fn estimator_matches_the_analytic_gradient_and_error_falls_like_one_over_sqrt_n() {
    let toy = Toy::default();
    let ns = [64usize, 256, 1024, 4096];
    let errs: Vec<f64> = ns.iter().map(|&n| estimator_error(&toy, n, 20, 11).expect("estimate")).collect();
    assert!(errs[3] < 0.05, "relative error at N = 4096: {}", errs[3]);
    // Each 4× more samples halves the error (1/√N), within Monte-Carlo slack.
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        assert!((1.5..2.7).contains(&ratio), "error ratio per 4× N: {ratio} ({errs:?})");
    }
}

#[test]
fn analytic_posterior_is_consistent() {
    let toy = Toy::default();
    // At k = 1 the latent of a clean action a is close to sqrt(ᾱ)a, and Q_noisy is near Q there.
    let a = toy.means[1];
    let s = toy.sched.alpha_hats[1].sqrt();
    let x = [s * a[0], s * a[1]];
    let post = toy.posterior(&x, 1);
    assert!((post[0].0 + post[1].0 - 1.0).abs() < 1e-12);
    assert!(post[1].0 > 0.5, "the latent of the high mode's mean belongs mostly to it");
    assert!(toy.q_noisy(&x, 1) > 0.2 * toy.q(&a));
    // The gradient of Q_noisy points from the dense mode's latent toward the high mode.
    let x0 = [s * toy.means[0][0], s * toy.means[0][1]];
    let g = toy.grad_q_noisy(&[0.5 * (x0[0] + x[0]), 0.5 * (x0[1] + x[1])], 1);
    assert!(g[0] * (x[0] - x0[0]) + g[1] * (x[1] - x0[1]) > 0.0);
}

#[test]
fn guided_agents_put_more_actions_in_the_high_value_mode_than_bc() {
    tch::set_num_threads(1);
    let toy = Toy::default();
    let cfg = ToyTrainConfig {
        steps: 600,
        dataset_size: 8000,
        seeds: vec![0],
        hidden_dims: vec![64, 64, 64],
        lambdas: vec![10.0],
        eval_samples: 1000,
        num_critics: 4,
    };
    let bc_run = train_toy_run(&toy, Algo::Bc, 0.0, &NsacConfig::default(), &cfg, 0).expect("bc");
    let bc = bc_run.share;
    assert!(!bc_run.mean_metrics.contains_key("losses/critic"), "BC trains no critic");
    let dac = train_toy(&toy, Algo::Dac, 10.0, &cfg, 0).expect("dac");
    let nsac = train_toy(&toy, Algo::Nsac, 10.0, &cfg, 0).expect("nsac");
    // BC reproduces the prior's 20 % (within training noise).
    assert!((0.05..0.35).contains(&bc), "bc share {bc}");
    assert!(dac > bc + 0.25, "dac {dac} vs bc {bc}");
    assert!(nsac > bc + 0.25, "nsac {nsac} vs bc {bc}");
    // The Monte-Carlo pass of the BC actor (a model of μ) from latents at k = 1: the plain chain
    // gives ĝ = 0 up to f32 rounding (relative error 1); σ² = β_1 at the last step gives a
    // non-zero ĝ.
    let plain = mc_check(&toy, &bc_run.agent, 1, McLastStep::Deterministic, 64, 8).expect("check");
    assert!((plain.relative_error - 1.0).abs() < 1e-6 && plain.g_abs < 1e-6, "{plain:?}");
    let beta = mc_check(&toy, &bc_run.agent, 1, McLastStep::Beta, 64, 8).expect("check");
    // `nspg toy`'s own check (1,500 steps, 3×128) measured |ĝ| 0.81 against |∇Q_noisy| 4.32 here,
    // cosine 0.999: the direction is right, the magnitude low (σ² = β_1 over-disperses the draws).
    assert!(beta.g_abs > 0.02 * beta.analytic_abs && beta.cosine > 0.5, "{beta:?}");
}
