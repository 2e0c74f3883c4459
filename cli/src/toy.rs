//! The paper's toy example (appendix "Toy Example: Noisy-Space Value Gradients"): a bimodal
//! behaviour prior μ(a) = 0.8·N(μ0, Σ0) + 0.2·N(μ1, Σ1) over a ∈ R², a value landscape
//! Q(a) = 0.55·N(μ0, Σ0) + 2.35·N(μ1, Σ1) (the dense mode is worth less), the analytic
//! diffusion-induced posterior p̃_k(a | x_k) ∝ μ(a) q_k(x_k | a), Q_noisy and its gradient, the
//! decoded-gradient baseline ∇ Q(x_k / sqrt(ᾱ_k)), the NSPG Monte-Carlo estimator (the
//! production tensor code of `nsac.rs`), a figure, and NSAC/DAC/BC trained on an offline dataset
//! drawn from μ with reward Q.

use std::collections::BTreeMap;
use std::path::Path;

use nspg_envs::Rng;
use plotters::prelude::*;
use tch::{Device, Kind, Tensor};

use nspg_agents::algo::agent::{AgentConfig, Algo, DiffusionAgent, Metrics};
use nspg_agents::algo::nsac::{GradientForm, McLastStep, NsacConfig, mc_actions, nspg_estimate};
use nspg_agents::data::{DeviceData, EpochSampler, bandit};
use nspg_agents::nn::diffusion::{ReverseOptions, Sampler, VpSchedule};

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
        for (comp, ((mean, cov), prior)) in comps.iter_mut().zip(self.means.iter().zip(&self.covs).zip(&self.prior)) {
            let pred = add(&scale(cov, ah), &scale(&I2, 1.0 - ah));
            let mean_x = [ah.sqrt() * mean[0], ah.sqrt() * mean[1]];
            let w = prior * gauss(x, &mean_x, &pred);
            let prec = add(&inv(cov), &scale(&I2, ah / (1.0 - ah)));
            let p = inv(&prec);
            let rhs = mv(&inv(cov), mean);
            let c = ah.sqrt() / (1.0 - ah);
            let nu = mv(&p, &[rhs[0] + c * x[0], rhs[1] + c * x[1]]);
            *comp = (w, nu, p);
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

    /// The NSPG Monte-Carlo estimate with N actions drawn from the analytic posterior, computed
    /// by the production estimator [`nspg_agents::algo::nsac::nspg_estimate`].
    pub fn nspg_estimate(&self, x: &V2, k: usize, n: usize, rng: &mut Rng) -> anyhow::Result<V2> {
        let comps = self.posterior(x, k);
        let a: Vec<V2> = (0..n).map(|_| Self::sample_mixture(&comps, rng)).collect();
        let flat: Vec<f32> = a.iter().flat_map(|ai| [ai[0] as f32, ai[1] as f32]).collect();
        let g = self.estimate_from_draws(&[*x], k, &Tensor::from_slice(&flat).view([1, n as i64, 2]))?;
        Ok(g[0])
    }

    /// ĝ by [`nspg_agents::algo::nsac::nspg_estimate`] for latents `xs` at step k from clean draws `a`
    /// (B, N, 2), each scored with the analytic Q.
    pub fn estimate_from_draws(&self, xs: &[V2], k: usize, a: &Tensor) -> anyhow::Result<Vec<V2>> {
        let (b, n) = (xs.len() as i64, a.size()[1]);
        let av: Vec<f32> = Vec::try_from(a.to_kind(Kind::Float).reshape([-1]))?;
        let q: Vec<f32> = av.chunks(2).map(|c| self.q(&[f64::from(c[0]), f64::from(c[1])]) as f32).collect();
        let xf: Vec<f32> = xs.iter().flat_map(|x| [x[0] as f32, x[1] as f32]).collect();
        let kt = Tensor::full([b, 1], k as i64, (Kind::Int64, Device::Cpu));
        let sqrt_ah = self.sched.sqrt_alpha_hat(&kt);
        let oma = self.sched.one_minus_alpha_hat(&kt);
        let g = nspg_estimate(
            &Tensor::from_slice(&q).view([b, n]),
            &a.to_kind(Kind::Float),
            &Tensor::from_slice(&xf).view([b, 2]),
            &sqrt_ah,
            &oma,
            GradientForm::Simplified,
        );
        let gv: Vec<f32> = Vec::try_from(g.reshape([-1]))?;
        Ok(gv.chunks(2).map(|c| [f64::from(c[0]), f64::from(c[1])]).collect())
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
pub fn estimator_error(toy: &Toy, n: usize, reps: usize, seed: u64) -> anyhow::Result<f64> {
    let mut rng = Rng::seed_from_u64(seed);
    let pts = probe_points(toy);
    let mut acc = 0.0;
    for (x, k) in &pts {
        let g = toy.grad_q_noisy(x, *k);
        let gn = (g[0] * g[0] + g[1] * g[1]).sqrt();
        for _ in 0..reps {
            let e = toy.nspg_estimate(x, *k, n, &mut rng)?;
            let d = ((e[0] - g[0]).powi(2) + (e[1] - g[1]).powi(2)).sqrt() / gn;
            acc += d * d;
        }
    }
    Ok((acc / (pts.len() * reps) as f64).sqrt())
}

/// The estimator with the agent's own Monte-Carlo pass at one step k.
#[derive(Debug, Clone, serde::Serialize)]
pub struct McCheck {
    /// The diffusion step.
    pub k: usize,
    /// Last-step noise of the Monte-Carlo pass.
    pub last_step: McLastStep,
    /// RMS over probe points and replicates of ‖ĝ − ∇Q_noisy‖ / ‖∇Q_noisy‖.
    pub relative_error: f64,
    /// Mean |ĝ| per coordinate.
    pub g_abs: f64,
    /// Mean |∇Q_noisy| per coordinate (analytic).
    pub analytic_abs: f64,
    /// Cosine between the replicate-mean ĝ and ∇Q_noisy, averaged over the probe points.
    pub cosine: f64,
}

/// Runs the production Monte-Carlo pass ([`nspg_agents::algo::nsac::mc_actions`], N draws per latent) of
/// `agent`'s online actor from the probe latents at step `k`, scores the draws with the analytic
/// Q and compares ĝ with the analytic ∇Q_noisy (`reps` replicates per probe point).
pub fn mc_check(toy: &Toy, agent: &DiffusionAgent, k: usize, last_step: McLastStep, n: i64, reps: i64) -> anyhow::Result<McCheck> {
    let s = toy.sched.alpha_hats[k].sqrt();
    let xs: Vec<V2> = [[0.05, 0.1], [0.3, 0.2], [-0.1, 0.3], [0.5, 0.45], [-0.4, -0.3]].iter().map(|a| [s * a[0], s * a[1]]).collect();
    let rows: Vec<V2> = xs.iter().flat_map(|x| std::iter::repeat_n(*x, reps as usize)).collect();
    let b = rows.len() as i64;
    let xf: Vec<f32> = rows.iter().flat_map(|x| [x[0] as f32, x[1] as f32]).collect();
    let x_k = Tensor::from_slice(&xf).view([b, 2]);
    let obs = Tensor::zeros([b, 1], (Kind::Float, Device::Cpu));
    let mut counts = vec![0i64; toy.sched.steps + 1];
    counts.iter_mut().take(k + 1).for_each(|c| *c = b);
    let cfg = NsacConfig { mc_samples: n, mc_last_step: last_step, ..NsacConfig::default() };
    let opts = ReverseOptions::new(Sampler::Ddpm, true, 1.0);
    let a = mc_actions(agent.actor(), &toy.sched, &obs, &x_k, &counts, &cfg, opts)?;
    let g = toy.estimate_from_draws(&rows, k, &a)?;
    let (mut sq, mut gabs, mut aabs, mut cos) = (0.0, 0.0, 0.0, 0.0);
    for (i, x) in xs.iter().enumerate() {
        let want = toy.grad_q_noisy(x, k);
        let wn = want[0].hypot(want[1]);
        aabs += 0.5 * (want[0].abs() + want[1].abs()) / xs.len() as f64;
        let mut mean = [0.0; 2];
        for e in &g[i * reps as usize..(i + 1) * reps as usize] {
            sq += ((e[0] - want[0]).powi(2) + (e[1] - want[1]).powi(2)) / (wn * wn);
            gabs += 0.5 * (e[0].abs() + e[1].abs());
            mean = [mean[0] + e[0] / reps as f64, mean[1] + e[1] / reps as f64];
        }
        let mn = mean[0].hypot(mean[1]);
        cos += if mn > 0.0 { (mean[0] * want[0] + mean[1] * want[1]) / (mn * wn) } else { 0.0 } / xs.len() as f64;
    }
    Ok(McCheck { k, last_step, relative_error: (sq / b as f64).sqrt(), g_abs: gabs / b as f64, analytic_abs: aabs, cosine: cos })
}

/// Settings of the toy training runs (those with a flag are `nspg toy`'s arguments).
#[derive(Debug, Clone, serde::Serialize, clap::Args)]
pub struct ToyTrainConfig {
    /// Gradient steps per training run.
    #[arg(long, default_value_t = ToyTrainConfig::default().steps)]
    pub steps: i64,
    /// Dataset size.
    #[arg(skip = ToyTrainConfig::default().dataset_size)]
    pub dataset_size: usize,
    /// Seeds per algorithm and λ (repeatable).
    #[arg(long = "seed", default_values_t = ToyTrainConfig::default().seeds)]
    pub seeds: Vec<u64>,
    /// Hidden widths (smaller than the paper's so the toy runs in seconds).
    #[arg(skip = ToyTrainConfig::default().hidden_dims)]
    pub hidden_dims: Vec<i64>,
    /// Guidance weights λ tried for NSAC and DAC (repeatable; their guidance scales differ, so
    /// one shared λ would favour one of them; BC has none).
    #[arg(long = "lambda", default_values_t = ToyTrainConfig::default().lambdas)]
    pub lambdas: Vec<f64>,
    /// Actions sampled to measure the high-mode share.
    #[arg(skip = ToyTrainConfig::default().eval_samples)]
    pub eval_samples: i64,
    /// Critic heads.
    #[arg(skip = ToyTrainConfig::default().num_critics)]
    pub num_critics: i64,
}

impl Default for ToyTrainConfig {
    fn default() -> Self {
        Self {
            steps: 1500,
            dataset_size: 20_000,
            seeds: vec![0, 1, 2],
            hidden_dims: vec![128, 128, 128],
            lambdas: vec![1.0, 10.0],
            eval_samples: 2000,
            num_critics: 10,
        }
    }
}

/// One toy training run.
#[derive(Debug)]
pub struct ToyRun {
    /// Share of policy samples in the high-value mode.
    pub share: f64,
    /// Each metric averaged over the steps that reported it.
    pub mean_metrics: Metrics,
    /// The trained agent.
    pub agent: DiffusionAgent,
}

/// Trains `algo` on the toy bandit and returns the share of policy samples in the high-value mode.
pub fn train_toy(toy: &Toy, algo: Algo, lambda: f64, cfg: &ToyTrainConfig, seed: u64) -> anyhow::Result<f64> {
    Ok(train_toy_run(toy, algo, lambda, &NsacConfig::default(), cfg, seed)?.share)
}

/// [`train_toy`] with NSAC settings `nsac`, returning the agent and the run-mean metrics too.
pub fn train_toy_run(toy: &Toy, algo: Algo, lambda: f64, nsac: &NsacConfig, cfg: &ToyTrainConfig, seed: u64) -> anyhow::Result<ToyRun> {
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
        nsac: nsac.clone(),
        ..AgentConfig::default()
    };
    let device = Device::Cpu;
    let mut agent = DiffusionAgent::new(agent_cfg, 1, 2, device, seed)?;
    let dev = DeviceData::new(&data, device);
    let mut sampler = EpochSampler::new(data.len(), seed);
    let mut sums: BTreeMap<String, (f64, f64)> = BTreeMap::new();
    for _ in 0..cfg.steps {
        let m = agent.update(&dev.batch(&sampler.next_batch(256)))?;
        if let Some((k, v)) = m.iter().find(|(_, v)| !v.is_finite()) {
            anyhow::bail!("toy {algo:?} seed {seed}: non-finite {k} = {v} at step {}", agent.step);
        }
        for (k, v) in m {
            let e = sums.entry(k).or_insert((0.0, 0.0));
            *e = (e.0 + v, e.1 + 1.0);
        }
    }
    let share = high_mode_share(toy, &agent, cfg.eval_samples)?;
    let mean_metrics = sums.into_iter().map(|(k, (s, n))| (k, s / n)).collect();
    Ok(ToyRun { share, mean_metrics, agent })
}

/// The share of `n` raw policy samples (one per state, no critic selection) in the high-value mode.
pub fn high_mode_share(toy: &Toy, agent: &DiffusionAgent, n: i64) -> anyhow::Result<f64> {
    let obs = Tensor::zeros([n, 1], (Kind::Float, agent.device));
    let a: Vec<f32> = Vec::try_from(agent.sample_policy(&obs).to_device(Device::Cpu).view([-1]))?;
    let high = a.chunks(2).filter(|c| toy.in_high_mode(&[f64::from(c[0]), f64::from(c[1])])).count();
    Ok(high as f64 / n as f64)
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
                let x = [
                    -lim + (i % n) as f64 * 2.0 * lim / n as f64 + lim / n as f64,
                    -lim + (i / n) as f64 * 2.0 * lim / n as f64 + lim / n as f64,
                ];
                let g = field(&x).1;
                let gn = (g[0] * g[0] + g[1] * g[1]).sqrt();
                if gn > 1e-9 {
                    let l = 0.9 * lim / n as f64;
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![(x[0], x[1]), (x[0] + l * g[0] / gn, x[1] + l * g[1] / gn)],
                        BLACK,
                    )))?;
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
    let errs: Vec<f64> = ns.iter().map(|&n| estimator_error(&toy, n, 50, 7)).collect::<anyhow::Result<_>>()?;
    let slope = {
        let xs: Vec<f64> = ns.iter().map(|&n| (n as f64).ln()).collect();
        let ys: Vec<f64> = errs.iter().map(|e| e.ln()).collect();
        let (mx, my) = (xs.iter().sum::<f64>() / 5.0, ys.iter().sum::<f64>() / 5.0);
        xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum::<f64>() / xs.iter().map(|x| (x - mx).powi(2)).sum::<f64>()
    };
    let mut rng = Rng::seed_from_u64(5);
    let prior_share = toy.sample_prior(20000, &mut rng).iter().filter(|a| toy.in_high_mode(a)).count() as f64 / 20000.0;
    let mut shares = serde_json::Map::new();
    let mut bc_agent = None;
    let mut run = |algo: Algo, lambda: f64, nsac: &NsacConfig| -> anyhow::Result<serde_json::Value> {
        let mut per_seed = Vec::new();
        let mut g_abs_k: BTreeMap<String, f64> = BTreeMap::new();
        for &s in &cfg.seeds {
            let r = train_toy_run(&toy, algo, lambda, nsac, cfg, s)?;
            per_seed.push(r.share);
            for (k, v) in r.mean_metrics.iter().filter(|(k, _)| k.starts_with("stats/g_abs_k")) {
                *g_abs_k.entry(k.trim_start_matches("stats/").to_string()).or_insert(0.0) += v / cfg.seeds.len() as f64;
            }
            if algo == Algo::Bc && bc_agent.is_none() {
                bc_agent = Some(r.agent);
            }
        }
        let mean = per_seed.iter().sum::<f64>() / per_seed.len().max(1) as f64;
        Ok(serde_json::json!({"lambda": lambda, "mean": mean, "per_seed": per_seed, "mean_g_abs_per_k": g_abs_k}))
    };
    let plain = NsacConfig::default();
    shares.insert("bc".into(), serde_json::json!([run(Algo::Bc, 0.0, &plain)?]));
    for (name, algo, nsac) in [("dac", Algo::Dac, &plain), ("nsac", Algo::Nsac, &plain)] {
        let rows: Vec<serde_json::Value> = cfg.lambdas.iter().map(|&l| run(algo, l, nsac)).collect::<anyhow::Result<_>>()?;
        shares.insert(name.into(), serde_json::Value::Array(rows));
    }
    // The production Monte-Carlo pass (BC actor of the first seed, i.e. a model of μ) against the
    // analytic ∇Q_noisy, per k, with and without the stochastic last step.
    let mut mc = Vec::new();
    if let Some(agent) = &bc_agent {
        for last in [McLastStep::Deterministic, McLastStep::Beta] {
            for k in 1..=toy.sched.steps {
                mc.push(mc_check(&toy, agent, k, last, 256, 32)?);
            }
        }
    }
    let metrics = serde_json::json!({
        "estimator": {"n": ns, "relative_error": errs, "log_log_slope": slope},
        "mc_pass_vs_analytic": mc,
        "high_mode_share": shares,
        "prior_high_mode_share": prior_share,
        "train": cfg,
        "toy": {"means": toy.means, "covs": toy.covs, "prior": toy.prior, "value": toy.value},
    });
    std::fs::write(out.join("metrics.json"), serde_json::to_string_pretty(&metrics)?)?;
    Ok(metrics)
}
