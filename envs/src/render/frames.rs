//! Frame stacking for pixel observations, as Gymnasium's `FrameStackObservation` (padding with
//! the reset frame): the stacked observation has shape `(k, H, W, 3)`, oldest frame first.

use std::collections::VecDeque;

use crate::image::Image;
use crate::space::{BoxSpace, DType};

/// The last `k` frames of an episode.
#[derive(Debug, Clone)]
pub struct FrameStack {
    k: usize,
    frames: VecDeque<Image>,
}

impl FrameStack {
    /// A stack of `k` frames (at least one).
    pub fn new(k: usize) -> Self {
        Self { k: k.max(1), frames: VecDeque::with_capacity(k.max(1)) }
    }

    /// Starts an episode: every slot holds `first`.
    pub fn reset(&mut self, first: &Image) {
        self.frames.clear();
        self.frames.extend(std::iter::repeat_n(first.clone(), self.k));
    }

    /// Adds the newest frame, dropping the oldest (a first push fills the stack like `reset`).
    pub fn push(&mut self, frame: &Image) {
        if self.frames.is_empty() {
            return self.reset(frame);
        }
        if self.frames.len() == self.k {
            self.frames.pop_front();
        }
        self.frames.push_back(frame.clone());
    }

    /// The stacked bytes, `(k, H, W, 3)` row-major, oldest first (empty before the first frame).
    pub fn stacked(&self) -> Vec<u8> {
        self.frames.iter().flat_map(|f| f.rgb.iter().copied()).collect()
    }

    /// The number of frames kept.
    pub fn k(&self) -> usize {
        self.k
    }

    /// The observation space of the stack for frames of `height × width`.
    pub fn space(&self, height: usize, width: usize) -> BoxSpace {
        let n = self.k * height * width * 3;
        BoxSpace { low: vec![0.0; n], high: vec![255.0; n], shape: vec![self.k, height, width, 3], dtype: DType::Uint8 }
    }
}
