//! Gymnasium-style spaces.

use crate::rng::Rng;

/// The element type a space declares (what Gymnasium's `Box.dtype` would be).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DType {
    /// 64-bit float (state observations).
    Float64,
    /// 32-bit float (actions).
    Float32,
    /// 8-bit unsigned integer (pixels).
    Uint8,
}

impl DType {
    /// NumPy's name for the dtype.
    pub fn numpy_name(self) -> &'static str {
        match self {
            DType::Float64 => "float64",
            DType::Float32 => "float32",
            DType::Uint8 => "uint8",
        }
    }
}

/// A box (possibly unbounded) of the given shape, like `gymnasium.spaces.Box`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BoxSpace {
    /// Lower bound per element (flattened, row-major); may be `-inf`.
    pub low: Vec<f64>,
    /// Upper bound per element; may be `+inf`.
    pub high: Vec<f64>,
    /// The shape of one element of the space.
    pub shape: Vec<usize>,
    /// The declared element type.
    pub dtype: DType,
}

impl BoxSpace {
    /// An unbounded 1-D box of `n` elements.
    pub fn unbounded(n: usize, dtype: DType) -> Self {
        Self { low: vec![f64::NEG_INFINITY; n], high: vec![f64::INFINITY; n], shape: vec![n], dtype }
    }

    /// A 1-D box with per-element bounds.
    pub fn bounded(low: Vec<f64>, high: Vec<f64>, dtype: DType) -> Self {
        let n = low.len();
        Self { low, high, shape: vec![n], dtype }
    }

    /// Gymnasium's image space `Box(0, 255, (height, width, channels), uint8)`.
    pub fn image(height: usize, width: usize, channels: usize) -> Self {
        let n = height * width * channels;
        Self { low: vec![0.0; n], high: vec![255.0; n], shape: vec![height, width, channels], dtype: DType::Uint8 }
    }

    /// The number of scalar entries of one element.
    pub fn size(&self) -> usize {
        self.shape.iter().product()
    }

    /// Whether `x` has the right size and lies within the bounds (NaN is never contained).
    pub fn contains(&self, x: &[f64]) -> bool {
        x.len() == self.size() && x.iter().zip(self.low.iter().zip(&self.high)).all(|(v, (lo, hi))| *v >= *lo && *v <= *hi)
    }

    /// A sample as Gymnasium's `Box.sample`: uniform where bounded, exponential where half-bounded,
    /// standard normal where unbounded.
    pub fn sample(&self, rng: &mut Rng) -> Vec<f64> {
        self.low
            .iter()
            .zip(&self.high)
            .map(|(&lo, &hi)| match (lo.is_finite(), hi.is_finite()) {
                (true, true) => rng.uniform(lo, hi),
                (true, false) => lo - (1.0 - rng.next_f64()).ln(),
                (false, true) => hi + (1.0 - rng.next_f64()).ln(),
                (false, false) => rng.standard_normal(),
            })
            .collect()
    }
}
