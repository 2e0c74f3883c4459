//! The paper's toy example (appendix "Toy Example: Noisy-Space Value Gradients"): a bimodal
//! behaviour prior μ(a) = 0.8·N(μ0, Σ0) + 0.2·N(μ1, Σ1) over a ∈ R², a value landscape
//! Q(a) = 0.55·N(μ0, Σ0) + 2.35·N(μ1, Σ1) (the dense mode is worth less), the analytic
//! diffusion-induced posterior p̃_k(a | x_k) ∝ μ(a) q_k(x_k | a), Q_noisy and its gradient, the
//! decoded-gradient baseline ∇ Q(x_k / sqrt(ᾱ_k)), the NSPG Monte-Carlo estimator, a figure, and
//! NSAC/DAC/BC trained on an offline dataset drawn from μ with reward Q.

use std::path::Path;

use nspg_envs::Rng;
use plotters::prelude::*;
use tch::Device;

use crate::agent::{AgentConfig, Algo, DiffusionAgent};
use crate::data::{bandit, EpochSampler};
use crate::diffusion::VpSchedule;

type V2 = [f64; 2];
type M2 = [[f64; 2]; 2];

fn inv(m: &M2) -> M2 {
    let d = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    [[m[1][1] / d, -m[0][1] / d], [-m[1][0] / d, m[0][0] / d]]
}
fn det(m: &M2) -> f64 {
    m[0][0] * m[1][1] - m[0][1] * m[1][0]
}
fn mv(m: &M2, v: &V2) -> V2 {
    [m[0][0] * v[0] + m[0][1] * v[1], m[1][0] * v[0] + m[1][1] * v[1]]
}
fn add(a: &M2, b: &M2) -> M2 {
    [[a[0][0] + b[0][0], a[0][1] + b[0][1]], [a[1][0] + b[1][0], a[1][1] + b[1][1]]]
}
fn scale(a: &M2, s: f64) -> M2 {
    [[a[0][0] * s, a[0][1] * s], [a[1][0] * s, a[1][1] * s]]
}
const I2: M2 = [[1.0, 0.0], [0.0, 1.0]];

/// The Gaussian density N(x; m, S) in 2-D.
pub fn gauss(x: &V2, m: &V2, s: &M2) -> f64 {
    let d = [x[0] - m[0], x[1] - m[1]];
    let si = inv(s);
    let q = d[0] * (si[0][0] * d[0] + si[0][1] * d[1]) + d[1] * (si[1][0] * d[0] + si[1][1] * d[1]);
    (-0.5 * q).exp() / (2.0 * std::f64::consts::PI * det(s).sqrt())
}

/// The toy problem: two components shared by μ and Q.
#[derive(Debug, Clone)]
pub struct Toy {
    /// Component means.
    pub means: [V2; 2],
    /// Component covariances.
    pub covs: [M2; 2],
    /// Prior weights (0.8, 0.2).
    pub prior: [f64; 2],
    /// Value coefficients (0.55, 2.35).
    pub value: [f64; 2],
    /// The diffusion schedule (T = 5, VP).
    pub sched: VpSchedule,
}

impl Default for Toy {
    fn default() -> Self {
        Self {
            means: [[-0.4, -0.3], [0.5, 0.45]],
            covs: [[[0.04, 0.01], [0.01, 0.03]], [[0.02, 0.0], [0.0, 0.02]]],
            prior: [0.8, 0.2],
            value: [0.55, 2.35],
            sched: VpSchedule::new(5),
        }
    }
}

/// A posterior component: weight, mean, covariance.
type Component = (f64, V2, M2);

impl Toy {
    /// Q(a).
    pub fn q(&self, a: &V2) -> f64 {
        (0..2).map(|j| self.value[j] * gauss(a, &self.means[j], &self.covs[j])).sum()
    }

    /// Whether `a` belongs to the high-value (second) component rather than the dense one.
    pub fn in_high_mode(&self, a: &V2) -> bool {
        gauss(a, &self.means[1], &self.covs[1]) > gauss(a, &self.means[0], &self.covs[0])
    }

    /// The analytic posterior p̃_k(a | x) as a two-component Gaussian mixture.
    pub fn posterior(&self, x: &V2, k: usize) -> [Component; 2] {
        let ah = self.sched.alpha_hats[k];
        let mut comps = [(0.0, [0.0; 2], I2); 2];
        let mut total = 0.0;
        for m in 0..2 {
            let pred = add(&scale(&self.covs[m], ah), &scale(&I2, 1.0 - ah));
            let mean_x = [ah.sqrt() * self.means[m][0], ah.sqrt() * self.means[m][1]];
            let w = self.prior[m] * gauss(x, &mean_x, &pred);
            let prec = add(&inv(&self.covs[m]), &scale(&I2, ah / (1.0 - ah)));
            let p = inv(&prec);
            let rhs = mv(&inv(&self.covs[m]), &self.means[m]);
            let c = ah.sqrt() / (1.0 - ah);
            let nu = mv(&p, &[rhs[0] + c * x[0], rhs[1] + c * x[1]]);
            comps[m] = (w, nu, p);
            total += w;
        }
        for c in &mut comps {
            c.0 /= total.max(f64::MIN_POSITIVE);
        }
        comps
    }

    /// Q_noisy(x, k) = E_{a ~ p̃_k(·|x)} Q(a), analytically.
    pub fn q_noisy(&self, x: &V2, k: usize) -> f64 {
        self.posterior(x, k)
            .iter()
            .map(|(w, nu, p)| w * (0..2).map(|j| self.value[j] * gauss(nu, &self.means[j], &add(&self.covs[j], p))).sum::<f64>())
            .sum()
    }

    /// ∇_x Q_noisy by central differences of the analytic field.
    pub fn grad_q_noisy(&self, x: &V2, k: usize) -> V2 {
        let h = 1e-5;
        let f = |d: V2| self.q_noisy(&[x[0] + d[0], x[1] + d[1]], k);
        [(f([h, 0.0]) - f([-h, 0.0])) / (2.0 * h), (f([0.0, h]) - f([0.0, -h])) / (2.0 * h)]
    }

    /// The decoded baseline's field Q(x / sqrt(ᾱ_k)) and its gradient.
    pub fn decoded(&self, x: &V2, k: usize) -> (f64, V2) {
        let s = self.sched.alpha_hats[k].sqrt();
        let f = |d: V2| self.q(&[(x[0] + d[0]) / s, (x[1] + d[1]) / s]);
        let h = 1e-5;
        (f([0.0, 0.0]), [(f([h, 0.0]) - f([-h, 0.0])) / (2.0 * h), (f([0.0, h]) - f([0.0, -h])) / (2.0 * h)])
    }

    /// A draw from a Gaussian mixture.
    fn sample_mixture(comps: &[Component], rng: &mut Rng) -> V2 {
        let u = rng.next_f64();
        let c = if u < comps[0].0 { &comps[0] } else { &comps[1] };
        let (m, s) = (c.1, c.2);
        // Cholesky of the 2×2 covariance.
        let l00 = s[0][0].sqrt();
        let l10 = s[1][0] / l00;
        let l11 = (s[1][1] - l10 * l10).max(0.0).sqrt();
        let (z0, z1) = (rng.standard_normal(), rng.standard_normal());
        [m[0] + l00 * z0, m[1] + l10 * z0 + l11 * z1]
    }

    /// The NSPG Monte-Carlo estimate with N actions drawn from the analytic posterior.
    pub fn nspg_estimate(&self, x: &V2, k: usize, n: usize, rng: &mut Rng) -> V2 {
        let comps = self.posterior(x, k);
        let a: Vec<V2> = (0..n).map(|_| Self::sample_mixture(&comps, rng)).collect();
        let q: Vec<f64> = a.iter().map(|ai| self.q(ai)).collect();
        let qbar = q.iter().sum::<f64>() / n as f64;
        let ah = self.sched.alpha_hats[k];
        let c = ah.sqrt() / (1.0 - ah) / n as f64;
        let mut g = [0.0; 2];
        for (ai, qi) in a.iter().zip(&q) {
            g[0] += c * (qi - qbar) * ai[0];
            g[1] += c * (qi - qbar) * ai[1];
        }
        g
    }

    /// Draws n actions from μ.
    pub fn sample_prior(&self, n: usize, rng: &mut Rng) -> Vec<V2> {
        let comps = [(self.prior[0], self.means[0], self.covs[0]), (self.prior[1], self.means[1], self.covs[1])];
        (0..n).map(|_| Self::sample_mixture(&comps, rng)).collect()
    }
}

/// Evaluation points of the estimator test: latents between the modes at k = 1..4.
pub fn probe_points(toy: &Toy) -> Vec<(V2, usize)> {
    let mut out = Vec::new();
    for k in 1..=4 {
        let s = toy.sched.alpha_hats[k].sqrt();
        for a in [[0.05, 0.1], [0.3, 0.2], [-0.1, 0.3]] {
            out.push(([s * a[0], s * a[1]], k));
        }
    }
    out
}

/// RMS relative error ‖ĝ − ∇Q_noisy‖ / ‖∇Q_noisy‖ over the probe points and `reps` replicates.
pub fn estimator_error(toy: &Toy, n: usize, reps: usize, seed: u64) -> f64 {
    let mut rng = Rng::seed_from_u64(seed);
    let pts = probe_points(toy);
    let mut acc = 0.0;
    for (x, k) in &pts {
        let g = toy.grad_q_noisy(x, *k);
        let gn = (g[0] * g[0] + g[1] * g[1]).sqrt();
        for _ in 0..reps {
            let e = toy.nspg_estimate(x, *k, n, &mut rng);
            let d = ((e[0] - g[0]).powi(2) + (e[1] - g[1]).powi(2)).sqrt() / gn;
            acc += d * d;
        }
    }
    (acc / (pts.len() * reps) as f64).sqrt()
}

/// Settings of the toy training runs.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ToyTrainConfig {
    /// Gradient steps per run.
    pub steps: i64,
    /// Dataset size.
    pub dataset_size: usize,
    /// Seeds per algorithm.
    pub seeds: Vec<u64>,
    /// Hidden widths (smaller than the paper's so the toy runs in seconds).
    pub hidden_dims: Vec<i64>,
    /// Guidance weights λ tried for NSAC and DAC (their guidance scales differ, so one shared λ
    /// would favour one of them; BC has none).
    pub lambdas: Vec<f64>,
    /// Actions sampled to measure the high-mode share.
    pub eval_samples: i64,
    /// Critic heads.
    pub num_critics: i64,
}

impl Default for ToyTrainConfig {
    fn default() -> Self {
        Self { steps: 1500, dataset_size: 20_000, seeds: vec![0, 1, 2], hidden_dims: vec![128, 128, 128], lambdas: vec![1.0, 10.0], eval_samples: 2000, num_critics: 10 }
    }
}

/// Trains `algo` on the toy bandit and returns the share of policy samples in the high-value mode.
pub fn train_toy(toy: &Toy, algo: Algo, lambda: f64, cfg: &ToyTrainConfig, seed: u64) -> anyhow::Result<f64> {
    let mut rng = Rng::seed_from_u64(1000 + seed);
    let acts = toy.sample_prior(cfg.dataset_size, &mut rng);
    let lim = 1.0 - 1e-5;
    let flat: Vec<f32> = acts.iter().flat_map(|a| [a[0].clamp(-lim, lim) as f32, a[1].clamp(-lim, lim) as f32]).collect();
    let rewards: Vec<f32> = acts.iter().map(|a| toy.q(a) as f32).collect();
    let data = bandit(1, 2, flat, rewards);
    let agent_cfg = AgentConfig {
        algo,
        hidden_dims: cfg.hidden_dims.clone(),
        num_critics: cfg.num_critics,
        rho: 0.0,
        lambda,
        actor_ema_start: 200,
        ..AgentConfig::default()
    };
    let device = Device::Cpu;
    let mut agent = DiffusionAgent::new(agent_cfg, 1, 2, device, seed)?;
    let dev = data.to_device(device);
    let mut sampler = EpochSampler::new(data.len(), seed);
    for _ in 0..cfg.steps {
        let m = agent.update(&dev.batch(&sampler.next_batch(256)))?;
        if let Some((k, v)) = m.iter().find(|(_, v)| !v.is_finite()) {
            anyhow::bail!("toy {algo:?} seed {seed}: non-finite {k} = {v} at step {}", agent.step);
        }
    }
    let obs = tch::Tensor::zeros([cfg.eval_samples, 1], (tch::Kind::Float, device));
    let a: Vec<f32> = Vec::try_from(agent.sample_policy(&obs).view([-1]))?;
    let high = a.chunks(2).filter(|c| toy.in_high_mode(&[f64::from(c[0]), f64::from(c[1])])).count();
    Ok(high as f64 / cfg.eval_samples as f64)
}

/// Draws the figure: for k in `steps`, the NSPG field (top) and the decoded field (bottom).
pub fn figure(toy: &Toy, path: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let font = crate::plot::ensure_font();
    let ks = [5usize, 3, 2, 1];
    let (cell, lim, grid) = (300u32, 1.5f64, 60usize);
    let root = BitMapBackend::new(path, (cell * ks.len() as u32, 2 * cell + 20)).into_drawing_area();
    root.fill(&WHITE)?;
    let rows = root.split_evenly((2, ks.len()));
    for (row, nspg) in [(0usize, true), (1, false)] {
        for (col, &k) in ks.iter().enumerate() {
            let area = &rows[row * ks.len() + col];
            let field = |x: &V2| if nspg { (toy.q_noisy(x, k), toy.grad_q_noisy(x, k)) } else { toy.decoded(x, k) };
            let mut builder = ChartBuilder::on(area);
            builder.margin(6);
            if font {
                let name = if nspg { "NSPG: grad Q_noisy" } else { "decoded: grad Q(x/sqrt(abar))" };
                builder.caption(format!("{name}, k={k}"), ("sans-serif", 13));
            }
            let mut chart = builder.build_cartesian_2d(-lim..lim, -lim..lim)?;
            // Background: the scalar field, normalised per panel.
            let h = 2.0 * lim / grid as f64;
            let vals: Vec<(V2, f64)> = (0..grid * grid)
                .map(|i| {
                    let x = [-lim + (i % grid) as f64 * h + h / 2.0, -lim + (i / grid) as f64 * h + h / 2.0];
                    (x, field(&x).0)
                })
                .collect();
            let vmax = vals.iter().map(|v| v.1).fold(1e-12, f64::max);
            chart.draw_series(vals.iter().map(|(x, v)| {
                let t = (v / vmax).clamp(0.0, 1.0);
                let c = RGBColor((255.0 * (1.0 - 0.7 * t)) as u8, (255.0 * (1.0 - 0.5 * t)) as u8, 255);
                Rectangle::new([(x[0] - h / 2.0, x[1] - h / 2.0), (x[0] + h / 2.0, x[1] + h / 2.0)], c.filled())
            }))?;
            // Arrows: normalised gradient directions on a coarse grid.
            let n = 12;
            for i in 0..n * n {
                let x = [-lim + (i % n) as f64 * 2.0 * lim / n as f64 + lim / n as f64, -lim + (i / n) as f64 * 2.0 * lim / n as f64 + lim / n as f64];
                let g = field(&x).1;
                let gn = (g[0] * g[0] + g[1] * g[1]).sqrt();
                if gn > 1e-9 {
                    let l = 0.9 * lim / n as f64;
                    chart.draw_series(std::iter::once(PathElement::new(vec![(x[0], x[1]), (x[0] + l * g[0] / gn, x[1] + l * g[1] / gn)], BLACK)))?;
                }
            }
            // Ascent rollouts from fixed starts (normalised steps).
            for start in [[-1.2, -1.2], [-1.2, 1.0], [1.2, -1.2], [0.0, -0.2], [-0.6, 0.6]] {
                let mut x: V2 = start;
                let mut path_pts = vec![(x[0], x[1])];
                for _ in 0..80 {
                    let g = field(&x).1;
                    let gn = (g[0] * g[0] + g[1] * g[1]).sqrt();
                    if gn < 1e-9 {
                        break;
                    }
                    x = [x[0] + 0.03 * g[0] / gn, x[1] + 0.03 * g[1] / gn];
                    path_pts.push((x[0], x[1]));
                }
                chart.draw_series(std::iter::once(PathElement::new(path_pts, RED.stroke_width(2))))?;
            }
            // The clean modes, scaled into latent space.
            let s = toy.sched.alpha_hats[k].sqrt();
            for (m, c) in toy.means.iter().zip([BLUE, GREEN]) {
                chart.draw_series(std::iter::once(Circle::new((s * m[0], s * m[1]), 4, c.filled())))?;
            }
        }
    }
    root.present()?;
    Ok(())
}

/// The whole `nspg toy` command: figure, estimator errors, training shares, metrics.json.
pub fn run_toy(out: &Path, cfg: &ToyTrainConfig) -> anyhow::Result<serde_json::Value> {
    std::fs::create_dir_all(out)?;
    let toy = Toy::default();
    figure(&toy, &out.join("toy_fields.png")).map_err(|e| anyhow::anyhow!("drawing the figure: {e}"))?;
    let ns = [16usize, 64, 256, 1024, 4096];
    let errs: Vec<f64> = ns.iter().map(|&n| estimator_error(&toy, n, 50, 7)).collect();
    let slope = {
        let xs: Vec<f64> = ns.iter().map(|&n| (n as f64).ln()).collect();
        let ys: Vec<f64> = errs.iter().map(|e| e.ln()).collect();
        let (mx, my) = (xs.iter().sum::<f64>() / 5.0, ys.iter().sum::<f64>() / 5.0);
        xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum::<f64>() / xs.iter().map(|x| (x - mx).powi(2)).sum::<f64>()
    };
    let mut rng = Rng::seed_from_u64(5);
    let prior_share = toy.sample_prior(20000, &mut rng).iter().filter(|a| toy.in_high_mode(a)).count() as f64 / 20000.0;
    let mut shares = serde_json::Map::new();
    let run = |algo: Algo, lambda: f64| -> anyhow::Result<serde_json::Value> {
        let per_seed: Vec<f64> = cfg.seeds.iter().map(|&s| train_toy(&toy, algo, lambda, cfg, s)).collect::<anyhow::Result<_>>()?;
        let mean = per_seed.iter().sum::<f64>() / per_seed.len().max(1) as f64;
        Ok(serde_json::json!({"lambda": lambda, "mean": mean, "per_seed": per_seed}))
    };
    shares.insert("bc".into(), serde_json::json!([run(Algo::Bc, 0.0)?]));
    for algo in [Algo::Dac, Algo::Nsac] {
        let rows: Vec<serde_json::Value> = cfg.lambdas.iter().map(|&l| run(algo, l)).collect::<anyhow::Result<_>>()?;
        shares.insert(format!("{algo:?}").to_lowercase(), serde_json::Value::Array(rows));
    }
    let metrics = serde_json::json!({
        "estimator": {"n": ns, "relative_error": errs, "log_log_slope": slope},
        "high_mode_share": shares,
        "prior_high_mode_share": prior_share,
        "train": cfg,
        "toy": {"means": toy.means, "covs": toy.covs, "prior": toy.prior, "value": toy.value},
    });
    std::fs::write(out.join("metrics.json"), serde_json::to_string_pretty(&metrics)?)?;
    Ok(metrics)
}
