//! Frames and observations: RGB and depth images, and the observation an env returns (a state
//! vector or an RGB frame, kept as `u8` end to end).

use crate::space::BoxSpace;

/// An RGB image, row-major, 3 bytes per pixel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `height * width * 3` bytes, top row first.
    pub rgb: Vec<u8>,
}

/// A depth frame, row-major, top row first, in metres from the camera (as `mujoco.Renderer`).
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `height * width` distances.
    pub depth: Vec<f32>,
}

/// One observation: the state vector of a state env (`float64`), or the RGB frame of a pixel env
/// (`uint8 (H, W, 3)`), never converted between the two on the way.
#[derive(Debug, Clone, PartialEq)]
pub enum Observation {
    /// A state observation.
    State(Vec<f64>),
    /// A pixel observation.
    Pixels(Image),
}

impl Observation {
    /// The number of scalar entries (`obs_dim`, or `H·W·3`).
    pub fn len(&self) -> usize {
        match self {
            Observation::State(v) => v.len(),
            Observation::Pixels(img) => img.rgb.len(),
        }
    }

    /// Whether the observation has no entries.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The state vector, if this is a state observation.
    pub fn as_state(&self) -> Option<&[f64]> {
        match self {
            Observation::State(v) => Some(v),
            Observation::Pixels(_) => None,
        }
    }

    /// The frame, if this is a pixel observation.
    pub fn as_pixels(&self) -> Option<&Image> {
        match self {
            Observation::State(_) => None,
            Observation::Pixels(img) => Some(img),
        }
    }

    /// The state vector (moved out), or `None` for a pixel observation.
    pub fn into_state(self) -> Option<Vec<f64>> {
        match self {
            Observation::State(v) => Some(v),
            Observation::Pixels(_) => None,
        }
    }

    /// The entries as `f64` (exact byte values for pixels), for generic numeric code.
    pub fn to_f64(&self) -> Vec<f64> {
        match self {
            Observation::State(v) => v.clone(),
            Observation::Pixels(img) => img.rgb.iter().map(|&b| f64::from(b)).collect(),
        }
    }

    /// Whether the observation has the space's size and lies within its bounds.
    pub fn within(&self, space: &BoxSpace) -> bool {
        match self {
            Observation::State(v) => space.contains(v),
            Observation::Pixels(img) => {
                img.rgb.len() == space.size()
                    && img.rgb.iter().zip(space.low.iter().zip(&space.high)).all(|(&b, (lo, hi))| {
                        let x = f64::from(b);
                        x >= *lo && x <= *hi
                    })
            }
        }
    }
}
