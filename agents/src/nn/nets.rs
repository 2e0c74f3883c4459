//! Networks of the diffusion agents: Flax-initialised dense layers, Mish MLPs, the critic
//! ensemble as stacked weights (one batched matmul per layer for all heads), Fourier time
//! features and the ε-network.

use tch::nn::{Init, Path};
use tch::{Kind, Tensor};

/// Mish, x·tanh(softplus(x)), written as x·n/(n + 2) with n = eˣ(eˣ + 2): the same function
/// (|Δ| < 2e-6 in f32) in vectorised elementwise passes; libtorch's CPU `mish` kernel costs
/// twice as much (about 52 ms against 27 ms on a 10×2560×256 tensor, one thread), in PyTorch as
/// in tch. eˣ is capped at x = 20, where mish(x) = x in f32. Where no gradient flows through `x`
/// (targets, sampling, Monte-Carlo passes) the same operations run in place on one buffer: the
/// same numbers, bit for bit, with three allocations instead of six. On CUDA it is libtorch's
/// native `mish`, one fused kernel.
pub fn mish(x: &Tensor) -> Tensor {
    if x.device().is_cuda() {
        // One fused kernel forward and backward (the composite would launch six or more).
        return x.mish();
    }
    if x.requires_grad() {
        let e = x.clamp_max(20.0).exp();
        let n = &e * (&e + 2.0);
        return x * &n / (n + 2.0);
    }
    // e ← exp(min(x, 20)); e ← e·(e + 2) = n; e ← n·x / (n + 2): the graph path's operations.
    let mut e = x.clamp_max(20.0);
    let _ = e.exp_();
    let d = &e + 2.0;
    let _ = e.g_mul_(&d);
    let d = &e + 2.0;
    let _ = e.g_mul_(x);
    let _ = e.g_div_(&d);
    e
}

/// The nonlinearity between the layers of an MLP.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Activation {
    /// Mish (DAC's and NSAC's networks).
    #[default]
    Mish,
    /// ReLU (CleanRL's SAC).
    Relu,
}

impl Activation {
    /// Applies the nonlinearity.
    pub fn apply(self, x: &Tensor) -> Tensor {
        match self {
            Activation::Mish => mish(x),
            Activation::Relu => x.relu(),
        }
    }
}

/// Xavier-uniform bound for a (fan_in, fan_out) kernel (Flax's `xavier_uniform`).
pub(crate) fn xavier(fan_in: i64, fan_out: i64) -> Init {
    let b = (6.0 / (fan_in + fan_out) as f64).sqrt();
    Init::Uniform { lo: -b, up: b }
}

/// A dense layer y = x W + b with Flax's default initialisation (xavier-uniform kernel, zero bias).
#[derive(Debug)]
pub struct Dense {
    w: Tensor,
    b: Tensor,
}

impl Dense {
    /// A layer from `inp` to `out` features under `p`.
    pub fn new(p: &Path, inp: i64, out: i64) -> Self {
        Self { w: p.var("kernel", &[inp, out], xavier(inp, out)), b: p.var("bias", &[out], Init::Const(0.0)) }
    }

    /// Applies the layer to (…, inp).
    pub fn forward(&self, x: &Tensor) -> Tensor {
        x.matmul(&self.w) + &self.b
    }
}

impl Dense {
    /// A layer whose kernel bound is `sqrt(scale)` times Xavier's (Flax's
    /// `variance_scaling(scale, "fan_avg", "uniform")`; the Gaussian actors' mean head uses 0.01).
    pub fn scaled(p: &Path, inp: i64, out: i64, scale: f64) -> Self {
        let b = (6.0 * scale / (inp + out) as f64).sqrt();
        Self { w: p.var("kernel", &[inp, out], Init::Uniform { lo: -b, up: b }), b: p.var("bias", &[out], Init::Const(0.0)) }
    }
}

/// The baselines' MLP (FQL's `MLP`): Dense → GELU (tanh form) → LayerNorm (ε 1e-6, learnable
/// scale and bias) on every layer but the last, which is linear unless `activate_final`.
#[derive(Debug)]
pub struct LnMlp {
    layers: Vec<Dense>,
    norms: Vec<Option<(Tensor, Tensor)>>,
    activate_final: bool,
}

impl LnMlp {
    /// Widths `inp → widths…`; LayerNorm after each activation when `layer_norm`.
    pub fn new(p: &Path, inp: i64, widths: &[i64], activate_final: bool, layer_norm: bool) -> Self {
        let mut dims = vec![inp];
        dims.extend_from_slice(widths);
        let n = widths.len();
        let layers: Vec<Dense> = dims.windows(2).enumerate().map(|(i, w)| Dense::new(&(p / format!("l{i}")), w[0], w[1])).collect();
        let norms = (0..n)
            .map(|i| {
                let activated = i + 1 < n || activate_final;
                (activated && layer_norm).then(|| {
                    let q = p / format!("ln{i}");
                    (q.var("scale", &[widths[i]], Init::Const(1.0)), q.var("bias", &[widths[i]], Init::Const(0.0)))
                })
            })
            .collect();
        Self { layers, norms, activate_final }
    }

    /// Applies the MLP to (…, inp).
    pub fn forward(&self, x: &Tensor) -> Tensor {
        let n = self.layers.len();
        let mut h = x.shallow_clone();
        for (i, (layer, norm)) in self.layers.iter().zip(&self.norms).enumerate() {
            h = layer.forward(&h);
            if i + 1 < n || self.activate_final {
                h = h.gelu("tanh");
                if let Some((w, b)) = norm {
                    let d = w.size()[0];
                    h = h.layer_norm([d], Some(w), Some(b), 1e-6, false);
                }
            }
        }
        h
    }
}

/// Independent value heads (FQL's `Value` with `num_ensembles`): each an [`LnMlp`] of widths
/// `hidden… → 1` on the same input, giving (H, B).
#[derive(Debug)]
pub struct LnHeads {
    heads: Vec<LnMlp>,
}

impl LnHeads {
    /// `heads` heads over inputs of `inp` features.
    pub fn new(p: &Path, heads: i64, inp: i64, hidden: &[i64], layer_norm: bool) -> Self {
        let mut widths = hidden.to_vec();
        widths.push(1);
        Self { heads: (0..heads).map(|h| LnMlp::new(&(p / format!("head{h}")), inp, &widths, false, layer_norm)).collect() }
    }

    /// Values of every head, (H, B).
    pub fn forward(&self, x: &Tensor) -> Tensor {
        Tensor::stack(&self.heads.iter().map(|h| h.forward(x).squeeze_dim(-1)).collect::<Vec<_>>(), 0)
    }
}

/// An MLP with Mish (or another [`Activation`]) between layers and no final activation.
#[derive(Debug)]
pub struct Mlp {
    layers: Vec<Dense>,
    act: Activation,
}

impl Mlp {
    /// Widths `inp → hidden… → out`, Mish between layers.
    pub fn new(p: &Path, inp: i64, hidden: &[i64], out: i64) -> Self {
        Self::with_activation(p, inp, hidden, out, Activation::Mish)
    }

    /// Widths `inp → hidden… → out` with `act` between layers.
    pub fn with_activation(p: &Path, inp: i64, hidden: &[i64], out: i64, act: Activation) -> Self {
        let mut dims = vec![inp];
        dims.extend_from_slice(hidden);
        dims.push(out);
        let layers = dims.windows(2).enumerate().map(|(i, w)| Dense::new(&(p / format!("l{i}")), w[0], w[1])).collect();
        Self { layers, act }
    }

    /// Applies the MLP.
    pub fn forward(&self, x: &Tensor) -> Tensor {
        let n = self.layers.len();
        let mut h = self.layers[0].forward(x);
        for layer in &self.layers[1..n] {
            h = layer.forward(&self.act.apply(&h));
        }
        h
    }
}

/// H independent MLPs stored as stacked weights `[H, in, out]`, evaluated with one batched
/// matmul per layer (`baddbmm`), as Flax's `nn.vmap` ensemble.
#[derive(Debug)]
pub struct EnsembleMlp {
    heads: i64,
    weights: Vec<(Tensor, Tensor)>,
    act: Activation,
    layer_norm: bool,
}

impl EnsembleMlp {
    /// `heads` MLPs of widths `inp → hidden… → out`, each head initialised independently, Mish between layers.
    pub fn new(p: &Path, heads: i64, inp: i64, hidden: &[i64], out: i64) -> Self {
        Self::with_activation(p, heads, inp, hidden, out, Activation::Mish)
    }

    /// As [`EnsembleMlp::new`] with `act` between layers.
    pub fn with_activation(p: &Path, heads: i64, inp: i64, hidden: &[i64], out: i64, act: Activation) -> Self {
        let mut dims = vec![inp];
        dims.extend_from_slice(hidden);
        dims.push(out);
        let weights = dims
            .windows(2)
            .enumerate()
            .map(|(i, w)| {
                let q = p / format!("l{i}");
                (q.var("kernel", &[heads, w[0], w[1]], xavier(w[0], w[1])), q.var("bias", &[heads, 1, w[1]], Init::Const(0.0)))
            })
            .collect();
        Self { heads, weights, act, layer_norm: false }
    }

    /// The same heads with a LayerNorm (no learnable scale or bias) after every hidden layer's
    /// affine map, before its activation, as RLPD's critics: it bounds the features a value
    /// target can blow up through.
    pub fn with_layer_norm(mut self, layer_norm: bool) -> Self {
        self.layer_norm = layer_norm;
        self
    }

    /// Applies every head to the same input (B, in), giving (H, B, out).
    pub fn forward(&self, x: &Tensor) -> Tensor {
        let (b, inp) = (x.size()[0], x.size()[1]);
        let mut h = x.unsqueeze(0).expand([self.heads, b, inp], false);
        let n = self.weights.len();
        for (i, (w, bias)) in self.weights.iter().enumerate() {
            h = bias.baddbmm(&h, w, 1.0, 1.0);
            if i + 1 < n {
                if self.layer_norm {
                    let d = h.size()[2];
                    h = h.layer_norm([d], None::<&Tensor>, None::<&Tensor>, 1e-5, false);
                }
                h = self.act.apply(&h);
            }
        }
        h
    }
}

/// The critic ensemble Q_h(s, a), h = 1..H, on clean actions.
#[derive(Debug)]
pub struct Critic {
    net: EnsembleMlp,
}

impl Critic {
    /// H heads over concat[s, a].
    pub fn new(p: &Path, heads: i64, obs_dim: i64, act_dim: i64, hidden: &[i64]) -> Self {
        Self::with_activation(p, heads, obs_dim, act_dim, hidden, Activation::Mish)
    }

    /// H heads over concat[s, a] with `act` between layers.
    pub fn with_activation(p: &Path, heads: i64, obs_dim: i64, act_dim: i64, hidden: &[i64], act: Activation) -> Self {
        Self { net: EnsembleMlp::with_activation(p, heads, obs_dim + act_dim, hidden, 1, act) }
    }

    /// The same critic with LayerNorm in its hidden layers (see [`EnsembleMlp::with_layer_norm`]).
    pub fn with_layer_norm(self, layer_norm: bool) -> Self {
        Self { net: self.net.with_layer_norm(layer_norm) }
    }

    /// Q values, shape (H, B).
    pub fn forward(&self, s: &Tensor, a: &Tensor) -> Tensor {
        self.net.forward(&Tensor::cat(&[s, a], 1)).squeeze_dim(-1)
    }
}

/// Fixed Fourier features of the integer diffusion step (DAC's `FourierFeatures`, not learnable):
/// `[cos(t f), sin(t f)]` with `f_j = exp(-j ln(10000) / (half - 1))`.
/// The features of the integer steps 0..=`TABLE_STEPS` are computed once (a cached table, the
/// same numbers as computing them per call); other steps are computed on the fly.
#[derive(Debug)]
pub struct FourierFeatures {
    freqs: Tensor,
    table: Tensor,
}

/// Steps covered by the cached table (diffusion_steps is at most 1000).
const TABLE_STEPS: i64 = 1000;

impl FourierFeatures {
    /// `dim` output features (even).
    pub fn new(dim: i64, device: tch::Device) -> Self {
        let half = (dim / 2).max(1);
        let denom = ((half - 1).max(1)) as f64;
        let f: Vec<f32> = (0..half).map(|j| (-(j as f64) * 10000f64.ln() / denom).exp() as f32).collect();
        let freqs = Tensor::from_slice(&f).to_device(device).unsqueeze(0);
        let steps = Tensor::arange(TABLE_STEPS + 1, (Kind::Float, device)).view([-1, 1]);
        let table = Self::compute(&freqs, &steps);
        Self { freqs, table }
    }

    fn compute(freqs: &Tensor, t: &Tensor) -> Tensor {
        let arg = t.to_kind(Kind::Float).matmul(freqs);
        Tensor::cat(&[arg.cos(), arg.sin()], 1)
    }

    /// Features of integer steps t (B, 1) → (B, dim), looked up in the table.
    pub fn forward(&self, t: &Tensor) -> Tensor {
        let idx = t.view([-1]).to_kind(Kind::Int64);
        self.table.index_select(0, &idx.clamp(0, TABLE_STEPS))
    }

    /// Features computed from t (B, 1) without the table (any real t).
    pub fn forward_exact(&self, t: &Tensor) -> Tensor {
        Self::compute(&self.freqs, t)
    }
}

/// The noise predictor ε_θ(s, x_t, t): Fourier features → time MLP (32, 32), then an MLP over
/// concat[s, x_t, t_emb] with Mish.
#[derive(Debug)]
pub struct EpsNet {
    fourier: FourierFeatures,
    time_mlp: Mlp,
    net: Mlp,
}

impl EpsNet {
    /// Builds the network.
    pub fn new(p: &Path, obs_dim: i64, act_dim: i64, hidden: &[i64], time_dim: i64, time_hidden: i64) -> Self {
        Self {
            fourier: FourierFeatures::new(time_dim, p.device()),
            time_mlp: Mlp::new(&(p / "time"), time_dim, &[time_hidden], time_hidden),
            net: Mlp::new(&(p / "eps"), obs_dim + act_dim + time_hidden, hidden, act_dim),
        }
    }

    /// ε̂ for states (B, ds), latents (B, d) and steps t (B, 1).
    pub fn forward(&self, s: &Tensor, x: &Tensor, t: &Tensor) -> Tensor {
        let temb = self.time_mlp.forward(&self.fourier.forward(t));
        self.net.forward(&Tensor::cat(&[s, x, &temb], 1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::{Device, nn};

    #[test]
    fn the_cached_time_table_equals_the_computed_features() {
        let f = FourierFeatures::new(16, Device::Cpu);
        let t = Tensor::from_slice(&[0.0f32, 1.0, 3.0, 5.0, 999.0]).view([-1, 1]);
        assert!(f.forward(&t).equal(&f.forward_exact(&t)));
        assert_eq!(f.forward(&t).size(), vec![5, 16]);
    }

    #[test]
    fn ensemble_heads_are_independent_mlps() {
        tch::manual_seed(0);
        let vs = nn::VarStore::new(Device::Cpu);
        let e = EnsembleMlp::new(&vs.root(), 3, 4, &[8, 8], 1);
        let x = Tensor::randn([5, 4], (Kind::Float, Device::Cpu));
        let y = e.forward(&x);
        assert_eq!(y.size(), vec![3, 5, 1]);
        // Head 1 computed by hand with its slice of the stacked weights.
        let mut h = x.shallow_clone();
        for (i, (w, b)) in e.weights.iter().enumerate() {
            h = h.matmul(&w.get(1)) + b.get(1);
            if i + 1 < e.weights.len() {
                h = mish(&h);
            }
        }
        let diff = (y.get(1) - h).abs().max().double_value(&[]);
        assert!(diff < 1e-5, "{diff}");
        // Heads differ (independent initialisation).
        assert!((y.get(0) - y.get(1)).abs().max().double_value(&[]) > 1e-4);
    }

    #[test]
    fn layer_norm_heads_normalise_each_hidden_layer_and_bound_their_output() {
        tch::manual_seed(0);
        let vs = nn::VarStore::new(Device::Cpu);
        let e = EnsembleMlp::with_activation(&vs.root(), 2, 4, &[16, 16], 1, Activation::Relu).with_layer_norm(true);
        let x = Tensor::randn([5, 4], (Kind::Float, Device::Cpu));
        // Head 0 by hand: affine, normalise over the features (biased variance, eps 1e-5), ReLU.
        let mut h = x.shallow_clone();
        for (i, (w, b)) in e.weights.iter().enumerate() {
            h = h.matmul(&w.get(0)) + b.get(0);
            if i + 1 < e.weights.len() {
                let mean = h.mean_dim(&[-1i64][..], true, Kind::Float);
                let var = (&h - &mean).square().mean_dim(&[-1i64][..], true, Kind::Float);
                h = ((&h - mean) / (var + 1e-5).sqrt()).relu();
            }
        }
        let diff = (e.forward(&x).get(0) - h).abs().max().double_value(&[]);
        assert!(diff < 1e-4, "{diff}");
        // Zero biases at initialisation: the normalised net is scale-invariant in its input, the
        // plain one grows with it.
        let plain = EnsembleMlp::with_activation(&(vs.root() / "plain"), 2, 4, &[16, 16], 1, Activation::Relu);
        let big = &x * 1000.0;
        let ln_ratio = (e.forward(&big) - e.forward(&x)).abs().max().double_value(&[]);
        let plain_ratio = plain.forward(&big).abs().max().double_value(&[]) / plain.forward(&x).abs().max().double_value(&[]);
        assert!(ln_ratio < 1e-3 && plain_ratio > 100.0, "ln change {ln_ratio}, plain growth {plain_ratio}");
    }

    #[test]
    fn in_place_mish_equals_the_graph_mish_bit_for_bit() {
        let x = Tensor::linspace(-40.0, 40.0, 4001, (Kind::Float, Device::Cpu));
        let xg = x.detach().set_requires_grad(true);
        let (plain, graph) = (mish(&x), mish(&xg));
        assert!(graph.requires_grad() && !plain.requires_grad());
        assert!(plain.equal(&graph.detach()), "the no-grad path must compute the same numbers");
        // Inside no_grad too, and the input is left as it was.
        let mut copy = x.empty_like();
        copy.copy_(&x);
        assert!(tch::no_grad(|| mish(&x)).equal(&plain));
        assert!(x.equal(&copy));
    }

    #[test]
    fn fast_mish_is_mish() {
        let x = Tensor::linspace(-40.0, 40.0, 4001, (Kind::Float, Device::Cpu));
        let d = (mish(&x) - x.mish()).abs().max().double_value(&[]);
        assert!(d < 1e-5, "{d}");
        let xg = x.detach().set_requires_grad(true);
        let g1 = Tensor::run_backward(&[mish(&xg).sum(Kind::Float)], &[&xg], false, false);
        let g2 = Tensor::run_backward(&[xg.mish().sum(Kind::Float)], &[&xg], false, false);
        assert!((&g1[0] - &g2[0]).abs().max().double_value(&[]) < 1e-4);
    }

    #[test]
    fn fourier_features_match_dac() {
        let f = FourierFeatures::new(16, Device::Cpu);
        let expect = [1.0, 0.26827, 0.071969, 0.019307, 0.005179, 0.001389, 0.000373, 0.0001];
        for (j, e) in expect.iter().enumerate() {
            let got = f.freqs.double_value(&[0, j as i64]);
            assert!((got - e).abs() / e < 1e-3, "{j}: {got}");
        }
        let t = Tensor::from_slice(&[2.0f32]).unsqueeze(1);
        let out = f.forward(&t);
        assert!((out.double_value(&[0, 0]) - 2f64.cos()).abs() < 1e-6, "cos first");
        assert!((out.double_value(&[0, 8]) - 2f64.sin()).abs() < 1e-6);
    }

    #[test]
    fn dense_init_is_xavier_with_zero_bias() {
        tch::manual_seed(1);
        let vs = nn::VarStore::new(Device::Cpu);
        let d = Dense::new(&vs.root(), 300, 100);
        let b = (6.0f64 / 400.0).sqrt();
        assert!(d.w.abs().max().double_value(&[]) <= b + 1e-7);
        assert!(d.w.abs().max().double_value(&[]) > 0.9 * b);
        assert_eq!(d.b.abs().sum(Kind::Float).double_value(&[]), 0.0);
    }
}
