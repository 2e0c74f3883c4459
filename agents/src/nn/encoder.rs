//! Observation encoders: `none` (state vectors pass through) and FQL's `impala_small` for
//! 64×64 pixel observations (agents.md §2.4): uint8 NHWC in, a 512-feature embedding out.
//!
//! `impala_small`: x/255 → three stacks of [conv 3×3 (C), max-pool 3/2 with Flax's `'SAME'`
//! padding ([`same_max_pool`]), one residual block y = conv(relu(conv(relu(x)))), x + y] with
//! C = 16, 32, 32 → relu → flatten (in NHWC order, as Flax) → Dense 512 → GELU (tanh).
//! Xavier-uniform kernels, zero biases, no norm or dropout.

use std::cell::Cell;

use tch::nn::{Init, Path};
use tch::{Kind, Tensor};

use crate::nn::nets::{Dense, xavier};

/// Which encoder the actor and the critic put in front of their MLPs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EncoderKind {
    /// No encoder: the observation is a state vector (B, obs_dim).
    #[default]
    None,
    /// FQL's `impala_small` on (B, H, W, C) uint8 frames (C = 3 × frame stack).
    ImpalaSmall,
}

/// A 3×3 SAME convolution with Flax's initialisation.
#[derive(Debug)]
struct Conv3 {
    w: Tensor,
    b: Tensor,
}

impl Conv3 {
    fn new(p: &Path, cin: i64, cout: i64) -> Self {
        let w = p.var("kernel", &[cout, cin, 3, 3], xavier(cin * 9, cout * 9));
        Self { w, b: p.var("bias", &[cout], Init::Const(0.0)) }
    }

    fn forward(&self, x: &Tensor) -> Tensor {
        x.conv2d(&self.w, Some(&self.b), [1, 1], [1, 1], [1, 1], 1)
    }
}

/// One IMPALA stack: conv, max-pool 3/2, `num_blocks` residual blocks.
#[derive(Debug)]
struct Stack {
    conv: Conv3,
    blocks: Vec<(Conv3, Conv3)>,
}

/// The low and high padding of Flax's `'SAME'` on an axis of `n` for window 3, stride 2: the
/// output has ⌈n / 2⌉ entries, the total padding is max((out − 1)·2 + 3 − n, 0), the low side
/// gets total / 2 (so a 64-wide map's windows start at 0, 2, …, 62).
fn same_padding(n: i64) -> (i64, i64) {
    let out = (n + 1) / 2;
    let total = ((out - 1) * 2 + 3 - n).max(0);
    (total / 2, total - total / 2)
}

/// Flax's `max_pool(window_shape=(3, 3), strides=(2, 2), padding='SAME')` on NCHW maps (FQL's
/// encoder), with −∞ padding, without a padded copy where libtorch's pooling can express it.
pub fn same_max_pool(x: &Tensor) -> Tensor {
    let size = x.size();
    let (h, w) = (size[size.len() - 2], size[size.len() - 1]);
    let ((h0, h1), (w0, w1)) = (same_padding(h), same_padding(w));
    match ((h0, h1), (w0, w1)) {
        // Even sizes: one on the high side, a window libtorch's ceil mode keeps.
        ((0, 1), (0, 1)) => x.max_pool2d([3, 3], [2, 2], [0, 0], [1, 1], true),
        // Odd sizes: one on each side, libtorch's own (−∞) padding.
        ((1, 1), (1, 1)) => x.max_pool2d([3, 3], [2, 2], [1, 1], [1, 1], false),
        _ => x.pad([w0, w1, h0, h1], "constant", f64::NEG_INFINITY).max_pool2d([3, 3], [2, 2], [0, 0], [1, 1], false),
    }
}

impl Stack {
    fn forward(&self, x: &Tensor) -> Tensor {
        let mut h = same_max_pool(&self.conv.forward(x));
        for (c0, c1) in &self.blocks {
            let y = c1.forward(&c0.forward(&h.relu()).relu());
            h += y;
        }
        h
    }
}

/// FQL's IMPALA encoder (`impala_small` = one residual block per stack).
#[derive(Debug)]
pub struct ImpalaEncoder {
    stacks: Vec<Stack>,
    dense: Dense,
    height: i64,
    width: i64,
    channels: i64,
    calls: Cell<usize>,
}

/// Spatial size after Flax's SAME max-pool of stride 2 (⌈n / 2⌉).
fn halve(n: i64) -> i64 {
    (n + 1) / 2
}

impl ImpalaEncoder {
    /// Embedding width of `impala_small`.
    pub const FEATURES: i64 = 512;

    /// `impala_small` for (H, W, C) frames under `p`.
    pub fn small(p: &Path, height: i64, width: i64, channels: i64) -> Self {
        let mut stacks = Vec::new();
        let mut cin = channels;
        let (mut h, mut w) = (height, width);
        for (i, &c) in [16i64, 32, 32].iter().enumerate() {
            let sp = p / format!("stack{i}");
            let conv = Conv3::new(&(&sp / "conv"), cin, c);
            let blocks = vec![(Conv3::new(&(&sp / "res0_conv0"), c, c), Conv3::new(&(&sp / "res0_conv1"), c, c))];
            stacks.push(Stack { conv, blocks });
            cin = c;
            (h, w) = (halve(h), halve(w));
        }
        let dense = Dense::new(&(p / "dense"), h * w * cin, Self::FEATURES);
        Self { stacks, dense, height, width, channels, calls: Cell::new(0) }
    }

    /// The (H, W, C) frame shape it takes.
    pub fn frame_shape(&self) -> [i64; 3] {
        [self.height, self.width, self.channels]
    }

    /// Embeds (B, H, W, C) frames (uint8, or floats already in [0, 1]) into (B, 512).
    pub fn forward(&self, obs: &Tensor) -> Tensor {
        self.calls.set(self.calls.get() + 1);
        let x = if obs.kind() == Kind::Uint8 { obs.to_kind(Kind::Float) / 255.0 } else { obs.to_kind(Kind::Float) };
        let mut h = x.permute([0, 3, 1, 2]);
        for s in &self.stacks {
            h = s.forward(&h);
        }
        // Flatten in NHWC order, as Flax does, so a kernel ported from JAX lines up.
        let h = h.relu().permute([0, 2, 3, 1]).flatten(1, -1);
        self.dense.forward(&h).gelu("tanh")
    }

    /// How many times [`ImpalaEncoder::forward`] ran (for the once-per-update test).
    pub fn calls(&self) -> usize {
        self.calls.get()
    }
}

/// The encoder in front of one network: identity for state vectors, or an IMPALA CNN.
#[derive(Debug)]
pub enum Encoder {
    /// State vectors pass through (as float32).
    Identity,
    /// An `impala_small` CNN.
    Impala(ImpalaEncoder),
}

impl Encoder {
    /// Builds `kind` for observations of `obs_shape` (`[d]` for states, `[H, W, C]` for pixels).
    pub fn new(p: &Path, kind: EncoderKind, obs_shape: &[i64]) -> Result<Self, String> {
        match (kind, obs_shape) {
            (EncoderKind::None, [_]) => Ok(Encoder::Identity),
            (EncoderKind::ImpalaSmall, &[h, w, c]) if h >= 1 && w >= 1 && c >= 1 => Ok(Encoder::Impala(ImpalaEncoder::small(p, h, w, c))),
            (EncoderKind::None, s) => Err(format!("observations of shape {s:?} need an encoder (agent.encoder = \"impala_small\")")),
            (EncoderKind::ImpalaSmall, s) => {
                Err(format!("agent.encoder = \"impala_small\" takes (H, W, C) frames, but the observations have shape {s:?}"))
            }
        }
    }

    /// The embedding width for observations of `obs_shape`.
    pub fn features(&self, obs_shape: &[i64]) -> i64 {
        match self {
            Encoder::Identity => obs_shape.iter().product(),
            Encoder::Impala(_) => ImpalaEncoder::FEATURES,
        }
    }

    /// Embeds a batch of observations.
    pub fn forward(&self, obs: &Tensor) -> Tensor {
        match self {
            Encoder::Identity => obs.shallow_clone(),
            Encoder::Impala(e) => e.forward(obs),
        }
    }

    /// Forward passes so far (0 for the identity).
    pub fn calls(&self) -> usize {
        match self {
            Encoder::Identity => 0,
            Encoder::Impala(e) => e.calls(),
        }
    }
}

#[cfg(test)]
mod tests {
    /// Flax's SAME max-pool, written out: window 3, stride 2, the padding of [`same_padding`]
    /// filled with −∞, on one (H, W) map.
    fn reference_pool(x: &[f32], h: usize, w: usize) -> Vec<f32> {
        let (ph, pw) = (same_padding(h as i64).0 as isize, same_padding(w as i64).0 as isize);
        let (oh, ow) = (h.div_ceil(2), w.div_ceil(2));
        let mut out = vec![f32::NEG_INFINITY; oh * ow];
        for i in 0..oh {
            for j in 0..ow {
                for di in 0..3isize {
                    for dj in 0..3isize {
                        let (r, c) = (2 * i as isize + di - ph, 2 * j as isize + dj - pw);
                        if r >= 0 && c >= 0 && (r as usize) < h && (c as usize) < w {
                            out[i * ow + j] = out[i * ow + j].max(x[r as usize * w + c as usize]);
                        }
                    }
                }
            }
        }
        out
    }

    #[test]
    fn max_pool_pads_as_flaxs_same() {
        assert_eq!(same_padding(64), (0, 1));
        assert_eq!(same_padding(63), (1, 1));
        assert_eq!(same_padding(1), (1, 1));
        for (h, w) in [(6, 6), (5, 5), (6, 5), (7, 4), (64, 64), (1, 2)] {
            let v: Vec<f32> = (0..h * w).map(|k| ((k * 7919) % 97) as f32 - 40.0).collect();
            let x = Tensor::from_slice(&v).view([1, 1, h as i64, w as i64]);
            let got = Vec::<f32>::try_from(same_max_pool(&x).view([-1])).expect("f32");
            assert_eq!(got, reference_pool(&v, h, w), "{h}×{w}");
        }
        // On a 64-wide map the windows start at 0, 2, …: a maximum at column 2 reaches outputs 0
        // and 1 (libtorch's symmetric padding 1 started them at −1 and missed it in output 0).
        let mut v = vec![0.0f32; 64 * 64];
        v[2] = 9.0;
        let x = Tensor::from_slice(&v).view([1, 1, 64, 64]);
        let out = Vec::<f32>::try_from(same_max_pool(&x).view([-1])).expect("f32");
        assert_eq!((out[0], out[1], out[2]), (9.0, 9.0, 0.0));
    }

    use super::*;
    use tch::Device;
    use tch::nn::VarStore;

    #[test]
    fn impala_small_has_fqls_shapes_and_parameter_count() {
        let vs = VarStore::new(Device::Cpu);
        let enc = ImpalaEncoder::small(&vs.root(), 64, 64, 9);
        // 64 → 32 → 16 → 8, so the dense layer sees 8·8·32 = 2048 features.
        let n: i64 = vs.variables().values().map(|t| t.numel() as i64).sum();
        let convs = (9 * 16 * 9 + 16) + 2 * (16 * 16 * 9 + 16) + (16 * 32 * 9 + 32) + 4 * (32 * 32 * 9 + 32) + (32 * 32 * 9 + 32);
        assert_eq!(n, convs + 2048 * 512 + 512);
        let x = Tensor::randint(256, [2, 64, 64, 9], (Kind::Uint8, Device::Cpu));
        let y = enc.forward(&x);
        assert_eq!(y.size(), vec![2, 512]);
        assert_eq!(enc.calls(), 1);
        // GELU's minimum is about −0.17: the output is an activated embedding, not raw logits.
        assert!(y.min().double_value(&[]) > -0.2);
        // uint8 input is scaled by 1/255: the same frames as floats in [0, 1] embed identically.
        let yf = enc.forward(&(x.to_kind(Kind::Float) / 255.0));
        assert!((y - yf).abs().max().double_value(&[]) < 1e-5);
    }

    #[test]
    fn encoder_kind_must_fit_the_observation_shape() {
        let vs = VarStore::new(Device::Cpu);
        assert!(Encoder::new(&vs.root(), EncoderKind::None, &[64, 64, 3]).is_err());
        assert!(Encoder::new(&vs.root(), EncoderKind::ImpalaSmall, &[17]).is_err());
        let id = Encoder::new(&vs.root(), EncoderKind::None, &[17]).expect("identity");
        assert_eq!(id.features(&[17]), 17);
    }
}
