//! The VP noise schedule, the forward process and the reverse DDPM/DDIM samplers that can start
//! from any (x_k, k), with a different k per row.

use tch::{Device, Kind, Tensor};

use crate::nn::nets::EpsNet;

/// DAC's VP schedule: `beta_t = 1 - exp(-b_min/T - (b_max - b_min)(2t - 1)/(2T^2))`, t = 1..T,
/// with index 0 prepended (β_0 = 0, ᾱ_0 = 1), so arrays are indexed by the integer step.
#[derive(Debug)]
pub struct VpSchedule {
    /// Number of diffusion steps T.
    pub steps: usize,
    /// β_t, length T + 1.
    pub betas: Vec<f64>,
    /// α_t = 1 − β_t.
    pub alphas: Vec<f64>,
    /// ᾱ_t = Π α, with ᾱ_0 = 1.
    pub alpha_hats: Vec<f64>,
    /// The per-step coefficient tables (rows: sqrt(ᾱ), sqrt(1 − ᾱ), 1 − ᾱ), made once per
    /// device, so a lookup copies nothing to the device (a host-to-device copy waits for it).
    tables: std::sync::Mutex<Vec<(Device, Tensor)>>,
}

impl Clone for VpSchedule {
    fn clone(&self) -> Self {
        Self::new(self.steps)
    }
}

/// Rows of the cached coefficient table.
const SQRT_AH: i64 = 0;
const SQRT_ONE_MINUS_AH: i64 = 1;
const ONE_MINUS_AH: i64 = 2;

impl VpSchedule {
    /// The schedule for `steps` steps with DAC's b_min = 0.1, b_max = 10.
    pub fn new(steps: usize) -> Self {
        let (b_min, b_max, t_f) = (0.1, 10.0, steps as f64);
        let mut betas = vec![0.0];
        for t in 1..=steps {
            let tt = t as f64;
            betas.push(1.0 - (-b_min / t_f - 0.5 * (b_max - b_min) * (2.0 * tt - 1.0) / (t_f * t_f)).exp());
        }
        let alphas: Vec<f64> = betas.iter().map(|b| 1.0 - b).collect();
        let mut alpha_hats = Vec::with_capacity(steps + 1);
        let mut acc = 1.0;
        for a in &alphas {
            acc *= a;
            alpha_hats.push(acc);
        }
        Self { steps, betas, alphas, alpha_hats, tables: std::sync::Mutex::new(Vec::new()) }
    }

    /// Row `row` of the coefficient table looked up per row of `k` (B, 1) int64 → (B, 1).
    fn lookup(&self, k: &Tensor, row: i64) -> Tensor {
        let device = k.device();
        let mut tables = self.tables.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let table = match tables.iter().find(|(d, _)| *d == device) {
            Some((_, t)) => t.shallow_clone(),
            None => {
                let ah = &self.alpha_hats;
                let mut flat: Vec<f32> = ah.iter().map(|a| a.sqrt() as f32).collect();
                flat.extend(ah.iter().map(|a| (1.0 - a).sqrt() as f32));
                flat.extend(ah.iter().map(|a| (1.0 - a) as f32));
                let t = Tensor::from_slice(&flat).view([3, self.steps as i64 + 1]).to_device(device);
                tables.push((device, t.shallow_clone()));
                t
            }
        };
        table.get(row).index_select(0, &k.view([-1])).view([-1, 1])
    }

    /// sqrt(ᾱ_t) per row for integer steps `k` (B, 1) → (B, 1).
    pub fn sqrt_alpha_hat(&self, k: &Tensor) -> Tensor {
        self.lookup(k, SQRT_AH)
    }

    /// sqrt(1 − ᾱ_t) per row.
    pub fn sqrt_one_minus_alpha_hat(&self, k: &Tensor) -> Tensor {
        self.lookup(k, SQRT_ONE_MINUS_AH)
    }

    /// 1 − ᾱ_t per row.
    pub fn one_minus_alpha_hat(&self, k: &Tensor) -> Tensor {
        self.lookup(k, ONE_MINUS_AH)
    }

    /// Any per-step coefficient, looked up per row of `k` (B, 1) int64 (its table is made and
    /// copied to `k`'s device at each call; the common ones above are cached).
    pub fn gather(&self, k: &Tensor, f: impl Fn(usize) -> f64) -> Tensor {
        let table: Vec<f32> = (0..=self.steps).map(|t| f(t) as f32).collect();
        Tensor::from_slice(&table).to_device(k.device()).index_select(0, &k.view([-1])).view([-1, 1])
    }

    /// The forward process x_k = sqrt(ᾱ_k) a + sqrt(1 − ᾱ_k) ε.
    pub fn noise(&self, a: &Tensor, k: &Tensor, eps: &Tensor) -> Tensor {
        self.sqrt_alpha_hat(k) * a + self.sqrt_one_minus_alpha_hat(k) * eps
    }
}

/// Which reverse sampler to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Sampler {
    /// DDPM ancestral sampling with noise scale sqrt(β_t) (DAC's choice).
    Ddpm,
    /// Deterministic DDIM (η = 0).
    Ddim,
}

/// Options of the reverse process.
#[derive(Debug, Clone, Copy)]
pub struct ReverseOptions {
    /// DDPM or DDIM.
    pub sampler: Sampler,
    /// Clip x̂0 to [-1, 1] at every step.
    pub clip: bool,
    /// Scale of the injected noise (1 = DDPM, 0 = its mean path).
    pub temperature: f64,
    /// DDPM only: also add noise at t = 1, with σ² = β_1. The plain chain is DDPM's sampler with
    /// σ_t² = β_t for t > 1 and no noise at t = 1, so its last step returns the posterior mean.
    /// With `clip` the result is clipped to [-1, 1]. Meant for NSAC's Monte-Carlo passes only.
    pub last_step_noise: bool,
}

impl ReverseOptions {
    /// The plain chain: no noise at t = 1.
    pub fn new(sampler: Sampler, clip: bool, temperature: f64) -> Self {
        Self { sampler, clip, temperature, last_step_noise: false }
    }
}

/// An inconsistent input to the reverse sampler.
#[derive(Debug, thiserror::Error)]
pub enum DiffusionError {
    /// The per-step row counts do not describe rows sorted by k descending.
    #[error("invalid step counts {counts:?} for {rows} rows and T = {steps}: {why}")]
    Counts {
        /// The counts given.
        counts: Vec<i64>,
        /// Rows of the latents.
        rows: i64,
        /// Diffusion steps T.
        steps: usize,
        /// What is wrong.
        why: &'static str,
    },
    /// A libtorch error.
    #[error("libtorch: {0}")]
    Torch(#[from] tch::TchError),
}

/// Checks that `counts` has T + 1 entries, is non-increasing and lies within 0..=rows.
pub fn check_counts(counts: &[i64], rows: i64, steps: usize) -> Result<(), DiffusionError> {
    let bad = |why| Err(DiffusionError::Counts { counts: counts.to_vec(), rows, steps, why });
    if counts.len() != steps + 1 {
        return bad("need one count per step t = 0..=T");
    }
    if counts.iter().any(|&c| c < 0 || c > rows) {
        return bad("each count must lie in 0..=rows");
    }
    if counts.windows(2).any(|w| w[0] < w[1]) {
        return bad("counts must not increase with t (rows sorted by k descending)");
    }
    if counts[0] != rows {
        return bad("counts[0] must equal the number of rows (every row has k >= 0)");
    }
    Ok(())
}

/// Runs the reverse process on rows **sorted by k descending** (`counts[t]` = number of rows with
/// k ≥ t, so rows `0..counts[t]` are active at step t), from x_k down to x_0. Counts that do not
/// fit (see [`check_counts`]) are an error.
pub fn reverse_sorted(
    net: &EpsNet,
    sched: &VpSchedule,
    s: &Tensor,
    x_k: &Tensor,
    counts: &[i64],
    opts: ReverseOptions,
) -> Result<Tensor, DiffusionError> {
    check_counts(counts, x_k.size()[0], sched.steps)?;
    Ok(reverse_unchecked(net, sched, s, x_k, counts, opts))
}

/// [`reverse_sorted`] for counts known to be valid.
fn reverse_unchecked(net: &EpsNet, sched: &VpSchedule, s: &Tensor, x_k: &Tensor, counts: &[i64], opts: ReverseOptions) -> Tensor {
    let rows = x_k.size()[0];
    let mut x = x_k.shallow_clone();
    let device = x_k.device();
    for t in (1..=sched.steps).rev() {
        let n = counts[t];
        if n == 0 {
            continue;
        }
        let xa = x.narrow(0, 0, n);
        let sa = s.narrow(0, 0, n);
        let tt = Tensor::full([n, 1], t as f64, (Kind::Float, device));
        let eps_hat = net.forward(&sa, &xa, &tt);
        let (ah, ah_prev) = (sched.alpha_hats[t], sched.alpha_hats[t - 1]);
        let mut x0 = (&xa - eps_hat.shallow_clone() * (1.0 - ah).sqrt()) / ah.sqrt();
        if opts.clip {
            x0 = x0.clamp(-1.0, 1.0);
        }
        let next = match opts.sampler {
            Sampler::Ddpm => {
                let (beta, alpha) = (sched.betas[t], sched.alphas[t]);
                let mean = (x0 * (ah_prev.sqrt() * beta) + &xa * (alpha.sqrt() * (1.0 - ah_prev))) / (1.0 - ah);
                if t > 1 && opts.temperature > 0.0 {
                    mean + Tensor::randn_like(&xa) * (beta.sqrt() * opts.temperature)
                } else if t == 1 && opts.last_step_noise && opts.temperature > 0.0 {
                    let a = mean + Tensor::randn_like(&xa) * (beta.sqrt() * opts.temperature);
                    if opts.clip { a.clamp(-1.0, 1.0) } else { a }
                } else {
                    mean
                }
            }
            Sampler::Ddim => {
                // ε consistent with the (possibly clipped) x̂0, then the deterministic step.
                let eps_c = (&xa - &x0 * ah.sqrt()) / (1.0 - ah).sqrt();
                x0 * ah_prev.sqrt() + eps_c * (1.0 - ah_prev).sqrt()
            }
        };
        x = if n == rows { next } else { Tensor::cat(&[next, x.narrow(0, n, rows - n)], 0) };
    }
    x
}

/// Samples actions from pure noise (k = T for every row).
pub fn sample_from_noise(net: &EpsNet, sched: &VpSchedule, s: &Tensor, act_dim: i64, opts: ReverseOptions) -> Tensor {
    let rows = s.size()[0];
    let x_t = Tensor::randn([rows, act_dim], (Kind::Float, s.device()));
    let counts = vec![rows; sched.steps + 1];
    reverse_unchecked(net, sched, s, &x_t, &counts, opts)
}

/// Draws k ~ U{1..T} for `rows` rows, sorted descending, with `counts[t]` = #rows with k ≥ t.
/// The steps are drawn and counted on the host (the CPU generator) and then moved to `device`
/// without a wait, so the counts that the sorted reverse pass needs never read the device.
pub fn sorted_steps(rows: i64, steps: usize, device: Device) -> Result<(Tensor, Vec<i64>), DiffusionError> {
    let k = Tensor::randint_low(1, steps as i64 + 1, [rows], (Kind::Int64, Device::Cpu));
    let (k_sorted, _) = k.sort(0, true);
    let counts = counts_of_sorted(&k_sorted, steps)?;
    Ok((crate::nn::to_device_async(&k_sorted.view([-1, 1]), device), counts))
}

/// `counts[t]` = #rows with k ≥ t for steps `k` (any shape, int64) sorted descending; checked
/// with [`check_counts`], so a failed read-back is an error rather than all-zero counts.
pub fn counts_of_sorted(k_sorted: &Tensor, steps: usize) -> Result<Vec<i64>, DiffusionError> {
    let ks: Vec<i64> = Vec::<i64>::try_from(&k_sorted.reshape([-1]).to_kind(Kind::Int64).to_device(Device::Cpu))?;
    let counts: Vec<i64> = (0..=steps).map(|t| ks.iter().filter(|&&v| v >= t as i64).count() as i64).collect();
    if ks.windows(2).any(|w| w[0] < w[1]) {
        return Err(DiffusionError::Counts { counts, rows: ks.len() as i64, steps, why: "steps are not sorted descending" });
    }
    check_counts(&counts, ks.len() as i64, steps)?;
    Ok(counts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::nn;

    #[test]
    fn vp_table_matches_the_reference_to_1e6() {
        let s = VpSchedule::new(5);
        let beta = [0.195875, 0.458818, 0.635781, 0.754878, 0.835031];
        let ah = [0.804125, 0.435178, 0.158500, 0.038852, 0.006409];
        for t in 1..=5 {
            assert!((s.betas[t] - beta[t - 1]).abs() < 1e-6, "beta {t}: {}", s.betas[t]);
            assert!((s.alpha_hats[t] - ah[t - 1]).abs() < 1e-6, "alpha_hat {t}: {}", s.alpha_hats[t]);
        }
        assert_eq!(s.alpha_hats[0], 1.0);
    }

    #[test]
    fn cached_coefficients_equal_the_computed_ones() {
        let s = VpSchedule::new(5);
        let k = Tensor::from_slice(&[5i64, 3, 1, 0, 2]).view([-1, 1]);
        for _ in 0..2 {
            assert!(s.sqrt_alpha_hat(&k).equal(&s.gather(&k, |t| s.alpha_hats[t].sqrt())));
            assert!(s.sqrt_one_minus_alpha_hat(&k).equal(&s.gather(&k, |t| (1.0 - s.alpha_hats[t]).sqrt())));
            assert!(s.one_minus_alpha_hat(&k).equal(&s.gather(&k, |t| 1.0 - s.alpha_hats[t])));
        }
        assert_eq!(s.sqrt_alpha_hat(&k).size(), vec![5, 1]);
        assert_eq!(s.clone().one_minus_alpha_hat(&k).double_value(&[4, 0]) as f32, (1.0 - s.alpha_hats[2]) as f32);
    }

    #[test]
    fn last_step_returns_the_clipped_x0_and_per_row_k_is_respected() {
        tch::manual_seed(3);
        let vs = nn::VarStore::new(Device::Cpu);
        let net = EpsNet::new(&vs.root(), 2, 3, &[16, 16], 16, 32);
        let sched = VpSchedule::new(5);
        let s = Tensor::randn([4, 2], (Kind::Float, Device::Cpu));
        let x1 = Tensor::randn([4, 3], (Kind::Float, Device::Cpu)) * 3.0;
        // All rows at k = 1: one step, no noise, output = clip(x̂0).
        let counts = [4, 4, 0, 0, 0, 0];
        let opts = ReverseOptions::new(Sampler::Ddpm, true, 1.0);
        let out = reverse_sorted(&net, &sched, &s, &x1, &counts, opts).expect("valid counts");
        let t = Tensor::full([4, 1], 1.0, (Kind::Float, Device::Cpu));
        let ah = sched.alpha_hats[1];
        let x0 = ((&x1 - net.forward(&s, &x1, &t) * (1.0 - ah).sqrt()) / ah.sqrt()).clamp(-1.0, 1.0);
        assert!((out - x0).abs().max().double_value(&[]) < 1e-5);
        // Rows with k = 0 (counts exclude them) are untouched.
        let counts = [4, 2, 2, 0, 0, 0];
        let out = reverse_sorted(&net, &sched, &s, &x1, &counts, opts).expect("valid counts");
        assert!((out.narrow(0, 2, 2) - x1.narrow(0, 2, 2)).abs().max().double_value(&[]) == 0.0);
        assert!(out.narrow(0, 0, 2).abs().max().double_value(&[]) <= 1.0 + 1e-6);
    }

    #[test]
    fn empty_counts_are_an_error_not_a_silent_no_op() {
        tch::manual_seed(5);
        let vs = nn::VarStore::new(Device::Cpu);
        let net = EpsNet::new(&vs.root(), 2, 3, &[8], 16, 32);
        let sched = VpSchedule::new(5);
        let s = Tensor::randn([4, 2], (Kind::Float, Device::Cpu));
        let x = Tensor::randn([4, 3], (Kind::Float, Device::Cpu));
        let opts = ReverseOptions::new(Sampler::Ddpm, true, 1.0);
        // All-zero counts (what a failed read-back of the steps produced) used to return x as is.
        let err = reverse_sorted(&net, &sched, &s, &x, &[0; 6], opts).expect_err("empty counts");
        assert!(err.to_string().contains("counts[0]"), "{err}");
        assert!(reverse_sorted(&net, &sched, &s, &x, &[4, 4, 4], opts).is_err(), "too few counts");
        assert!(reverse_sorted(&net, &sched, &s, &x, &[4, 2, 3, 0, 0, 0], opts).is_err(), "increasing");
        assert!(reverse_sorted(&net, &sched, &s, &x, &[5, 5, 0, 0, 0, 0], opts).is_err(), "more than the rows");
        // Steps read back from a tensor: unsorted steps are an error too.
        let k = Tensor::from_slice(&[1i64, 3, 2]);
        assert!(counts_of_sorted(&k, 5).is_err());
        let k = Tensor::from_slice(&[3i64, 2, 2, 1]);
        assert_eq!(counts_of_sorted(&k, 5).expect("sorted"), vec![4, 4, 3, 1, 0, 0]);
    }

    #[test]
    fn last_step_noise_has_variance_beta_1() {
        tch::manual_seed(6);
        let vs = nn::VarStore::new(Device::Cpu);
        let net = EpsNet::new(&vs.root(), 1, 2, &[8], 16, 32);
        let sched = VpSchedule::new(5);
        let rows = 20_000;
        let s = Tensor::zeros([rows, 1], (Kind::Float, Device::Cpu));
        let x = Tensor::zeros([rows, 2], (Kind::Float, Device::Cpu));
        let counts = [rows, rows, 0, 0, 0, 0];
        let plain = reverse_sorted(&net, &sched, &s, &x, &counts, ReverseOptions::new(Sampler::Ddpm, false, 1.0)).expect("plain");
        let opts = ReverseOptions { last_step_noise: true, ..ReverseOptions::new(Sampler::Ddpm, false, 1.0) };
        let noisy = reverse_sorted(&net, &sched, &s, &x, &counts, opts).expect("noisy");
        // Same x_1 in every row: the plain chain gives one action, the noisy one x̂0 + sqrt(β_1) z.
        assert_eq!(plain.std_dim(0, false, false).max().double_value(&[]), 0.0);
        let var = (&noisy - &plain).var_dim(0, false, false);
        for j in 0..2 {
            let v = var.double_value(&[j]);
            assert!((v - sched.betas[1]).abs() < 0.01, "dim {j}: var {v} vs beta_1 {}", sched.betas[1]);
        }
    }

    #[test]
    fn sorted_steps_counts_are_consistent() {
        tch::manual_seed(0);
        let (k, counts) = sorted_steps(1000, 5, Device::Cpu).expect("counts");
        assert_eq!(counts[0], 1000);
        assert_eq!(counts[1], 1000);
        assert!(counts.windows(2).all(|w| w[0] >= w[1]));
        let v: Vec<i64> = Vec::try_from(&k.view([-1])).expect("vec");
        assert!(v.windows(2).all(|w| w[0] >= w[1]));
        assert!(counts[5] > 120 && counts[5] < 280, "{counts:?}");
    }
}
