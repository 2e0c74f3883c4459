//! The production tensor NSPG estimator (`nsac::nspg_estimate`, both forms) against the toy's
//! analytic ∇Q_noisy, with clean actions drawn from the analytic posterior p̃_k(a | x_k).

use nspg_agents::algo::nsac::{GradientForm, nspg_estimate};
use nspg_cli::toy::{Toy, probe_points};
use nspg_envs::Rng;
use tch::{Device, Kind, Tensor};

/// n draws from the two-component Gaussian posterior of the toy at (x, k).
fn posterior_draws(toy: &Toy, x: &[f64; 2], k: usize, n: usize, rng: &mut Rng) -> Vec<[f64; 2]> {
    let comps = toy.posterior(x, k);
    (0..n)
        .map(|_| {
            let (_, m, s) = if rng.next_f64() < comps[0].0 { comps[0] } else { comps[1] };
            let l00 = s[0][0].sqrt();
            let l10 = s[1][0] / l00;
            let l11 = (s[1][1] - l10 * l10).max(0.0).sqrt();
            let (z0, z1) = (rng.standard_normal(), rng.standard_normal());
            [m[0] + l00 * z0, m[1] + l10 * z0 + l11 * z1]
        })
        .collect()
}

#[test]
fn tensor_estimator_matches_the_analytic_gradient_at_every_probe_point() {
    let toy = Toy::default();
    let mut rng = Rng::seed_from_u64(3);
    let n = 16_384usize;
    for form in [GradientForm::Simplified, GradientForm::Score] {
        let mut sq = 0.0;
        let pts = probe_points(&toy);
        for (x, k) in &pts {
            let a = posterior_draws(&toy, x, *k, n, &mut rng);
            let q: Vec<f32> = a.iter().map(|ai| toy.q(ai) as f32).collect();
            let flat: Vec<f32> = a.iter().flat_map(|ai| [ai[0] as f32, ai[1] as f32]).collect();
            let q = Tensor::from_slice(&q).view([1, n as i64]);
            let a = Tensor::from_slice(&flat).view([1, n as i64, 2]);
            let xt = Tensor::from_slice(&[x[0] as f32, x[1] as f32]).view([1, 2]);
            let kt = Tensor::from_slice(&[*k as i64]).view([1, 1]);
            let sqrt_ah = toy.sched.sqrt_alpha_hat(&kt);
            let oma = toy.sched.gather(&kt, |t| 1.0 - toy.sched.alpha_hats[t]);
            let g = nspg_estimate(&q.to_kind(Kind::Float), &a, &xt, &sqrt_ah, &oma, form).to_device(Device::Cpu);
            let g = [g.double_value(&[0, 0]), g.double_value(&[0, 1])];
            let want = toy.grad_q_noisy(x, *k);
            let wn = want[0].hypot(want[1]);
            let rel = (g[0] - want[0]).hypot(g[1] - want[1]) / wn;
            assert!(rel < 0.12, "{form:?} k = {k} x = {x:?}: ĝ {g:?} vs ∇Q_noisy {want:?} (rel {rel:.3})");
            sq += rel * rel;
        }
        let rms = (sq / pts.len() as f64).sqrt();
        // 1/√N scaling of the f64 check (0.031 at N = 4096) predicts ≈ 0.016 at N = 16384.
        assert!(rms < 0.035, "{form:?}: RMS relative error {rms:.4}");
    }
}
