//! Pixel datasets kept as uint8 end to end (agents.md §2.2–2.3): one (N, H, W, C) frame array,
//! never copied to float and never duplicated for next observations (the next frame is row
//! t + 1), with frame stacks built per batch and random-crop augmentation applied to the gathered
//! batch. The frames become floats only inside the encoder, on the agent's device.
//!
//! Row semantics are D4RL's `qlearning_dataset` (row t pairs with row t + 1; rows with `timeouts`
//! set and the last row are not transitions; `terminals` mask the bootstrap) or OGBench's
//! `load_dataset` (a row with `terminals` set is an episode's last stored observation and not a
//! transition).

use std::collections::BTreeMap;
use std::path::Path;

use nspg_datasets::{Array, FrameBytes};
use nspg_envs::Rng;
use tch::{Device, Kind, Tensor};

use crate::algo::agent::Batch;
use crate::data::DataError;

/// Frame stack and augmentation of a pixel dataset (the `[train]` settings `frame_stack`, `p_aug`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelOptions {
    /// Frames concatenated on the channel axis (FQL: 3), the oldest first; indices before an
    /// episode's start repeat its first frame.
    pub frame_stack: usize,
    /// Probability that a batch is augmented by random crops (FQL: 0.5).
    pub p_aug: f64,
    /// Edge padding of the random crop (FQL: 3, so offsets 0..=6).
    pub crop_pad: i64,
    /// Batches carry the dataset's next actions ([`Batch::next_actions`]; ReBRAC's critic
    /// penalty), gathered only when asked.
    pub next_actions: bool,
}

impl Default for PixelOptions {
    fn default() -> Self {
        Self { frame_stack: 1, p_aug: 0.0, crop_pad: 3, next_actions: false }
    }
}

/// A pixel dataset: uint8 frames plus per-row actions, rewards and masks.
pub struct PixelData {
    /// The frames (N, H, W, C) as a tensor over `frame_buf` (no copy); declared first so it is
    /// dropped before the buffer it borrows.
    frames: Tensor,
    frame_buf: FrameBytes,
    /// (H, W, C) of one stored frame.
    pub frame_shape: [i64; 3],
    /// Action dimension.
    pub act_dim: usize,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    masks: Vec<f32>,
    ends: Vec<bool>,
    /// Row of each transition (its next observation is the row after it).
    rows: Vec<i64>,
    /// First row of each row's episode.
    starts: Vec<i64>,
    /// Stack and augmentation.
    pub options: PixelOptions,
    seed: u64,
}

impl std::fmt::Debug for PixelData {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PixelData").field("frames", &self.frames.size()).field("transitions", &self.rows.len()).finish()
    }
}

fn invalid(path: &Path, message: impl Into<String>) -> DataError {
    DataError::Invalid { path: path.display().to_string(), message: message.into() }
}

/// A column as f32 per row, named in the error when absent or of the wrong length.
fn column_f32(path: &Path, f: &BTreeMap<String, Array>, key: &str, n: usize, width: usize) -> Result<Vec<f32>, DataError> {
    let a = f.get(key).ok_or_else(|| invalid(path, format!("missing key '{key}'")))?;
    let v: Vec<f32> = match a {
        Array::F32(x) => x.iter().copied().collect(),
        Array::F64(x) => x.iter().map(|&v| v as f32).collect(),
        Array::Bool(x) => x.iter().map(|&b| f32::from(u8::from(b))).collect(),
        Array::I64(x) => x.iter().map(|&v| v as f32).collect(),
        Array::U8(x) => x.iter().map(|&v| f32::from(v)).collect(),
    };
    if v.len() != n * width || a.shape().first().copied() != Some(n) {
        return Err(invalid(path, format!("'{key}' has shape {:?}, expected {n} rows of {width}", a.shape())));
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(invalid(path, format!("'{key}' has a non-finite value at entry {i}")));
    }
    Ok(v)
}

fn flags(path: &Path, f: &BTreeMap<String, Array>, key: &str, n: usize) -> Result<Option<Vec<bool>>, DataError> {
    if !f.contains_key(key) {
        return Ok(None);
    }
    Ok(Some(column_f32(path, f, key, n, 1)?.into_iter().map(|x| x != 0.0).collect()))
}

impl PixelData {
    /// Loads a pixel dataset file (`observations` uint8 (N, H, W, C)), D4RL-style: `actions`,
    /// `rewards`, `terminals`, optional `timeouts`.
    /// The frames of a file stored uncompressed are mapped, not read
    /// ([`nspg_datasets::Dataset::open_for_training`]).
    pub fn from_file(path: &Path, options: PixelOptions, seed: u64) -> Result<Self, DataError> {
        Self::from_dataset(nspg_datasets::Dataset::open_for_training(path)?, options, seed)
    }

    /// [`PixelData::from_file`] over an opened dataset: its mapped frames when it has them, else
    /// its read `observations` (moved, not copied).
    pub fn from_dataset(mut dataset: nspg_datasets::Dataset, options: PixelOptions, seed: u64) -> Result<Self, DataError> {
        match dataset.mapped.remove("observations") {
            Some(m) => {
                let shape = m.shape.clone();
                Self::from_frames(&dataset.path, FrameBytes::Mapped(m), shape, dataset.arrays, options, seed)
            }
            None => Self::from_arrays(&dataset.path, dataset.arrays, options, seed),
        }
    }

    /// [`PixelData::from_file`] over arrays already read (`path` names them in errors). The
    /// frame array is moved, not copied.
    pub fn from_arrays(path: &Path, mut f: BTreeMap<String, Array>, options: PixelOptions, seed: u64) -> Result<Self, DataError> {
        let obs = f.remove("observations").ok_or_else(|| invalid(path, "missing key 'observations'"))?;
        let Array::U8(frames) = obs else {
            return Err(invalid(
                path,
                format!("'observations' must be uint8 frames (N, H, W, C) for a pixel agent, got {:?} {}", obs.shape(), obs.dtype_name()),
            ));
        };
        let shape = frames.shape().to_vec();
        // A file's array is already in standard (C) order: take its buffer as it is (no copy).
        let frames = if frames.is_standard_layout() { frames } else { frames.as_standard_layout().into_owned() };
        let (buf, offset) = frames.into_raw_vec_and_offset();
        if offset.is_some_and(|o| o != 0) {
            return Err(invalid(path, "'observations' is a view into a larger buffer"));
        }
        Self::from_frames(path, FrameBytes::Owned(buf), shape, f, options, seed)
    }

    /// The D4RL-style columns of `f` beside frames of `shape` held in `frames`.
    fn from_frames(
        path: &Path,
        frames: FrameBytes,
        shape: Vec<usize>,
        f: BTreeMap<String, Array>,
        options: PixelOptions,
        seed: u64,
    ) -> Result<Self, DataError> {
        if shape.len() != 4 || shape.contains(&0) {
            return Err(invalid(path, format!("'observations' must be (N, H, W, C) frames, got shape {shape:?}")));
        }
        let n = shape[0];
        let act = f.get("actions").ok_or_else(|| invalid(path, "missing key 'actions'"))?;
        let act_dim = match act.shape() {
            [_, d] => *d,
            s => return Err(invalid(path, format!("'actions' must be (N, action_dim), got {s:?}"))),
        };
        let mut actions = column_f32(path, &f, "actions", n, act_dim)?;
        let lim = 1.0 - 1e-5;
        actions.iter_mut().for_each(|a| *a = a.clamp(-lim, lim));
        let rewards = column_f32(path, &f, "rewards", n, 1)?;
        let terminals = flags(path, &f, "terminals", n)?.ok_or_else(|| invalid(path, "missing key 'terminals'"))?;
        let timeouts = flags(path, &f, "timeouts", n)?.unwrap_or_else(|| vec![false; n]);
        let masks: Vec<f32> = terminals.iter().map(|&t| if t { 0.0 } else { 1.0 }).collect();
        // D4RL: row t is a transition to t + 1 unless it timed out or is the last row; an episode
        // ends after a terminal or a timeout.
        let valid: Vec<bool> = (0..n).map(|t| t + 1 < n && !timeouts[t]).collect();
        let ends: Vec<bool> = (0..n).map(|t| terminals[t] || timeouts[t]).collect();
        Self::from_parts(frames, [shape[0], shape[1], shape[2], shape[3]], act_dim, actions, rewards, masks, &valid, &ends, options, seed)
    }

    /// Builds the dataset from its columns: `frames` (N·H·W·C bytes, held or mapped), per-row `actions`,
    /// `rewards` and `masks` (1 − terminal), which rows are transitions (`valid`: their next
    /// observation is the next row) and which rows end an episode (`ends`).
    #[allow(clippy::too_many_arguments)]
    pub fn from_parts(
        frames: impl Into<FrameBytes>,
        shape: [usize; 4],
        act_dim: usize,
        actions: Vec<f32>,
        rewards: Vec<f32>,
        masks: Vec<f32>,
        valid: &[bool],
        ends: &[bool],
        options: PixelOptions,
        seed: u64,
    ) -> Result<Self, DataError> {
        let frames: FrameBytes = frames.into();
        let n = shape[0];
        let bad = |m: String| DataError::Invalid { path: "pixel dataset".into(), message: m };
        if frames.len() != shape.iter().product::<usize>() || actions.len() != n * act_dim || rewards.len() != n || masks.len() != n {
            return Err(bad(format!("columns of different lengths for {n} rows")));
        }
        if valid.len() != n || ends.len() != n {
            return Err(bad(format!("row flags of different lengths for {n} rows")));
        }
        if options.frame_stack < 1 || !(0.0..=1.0).contains(&options.p_aug) || options.crop_pad < 0 {
            return Err(bad(format!("frame_stack {} must be >= 1, p_aug {} in [0, 1]", options.frame_stack, options.p_aug)));
        }
        let rows: Vec<i64> = (0..n).filter(|&t| valid[t]).map(|t| t as i64).collect();
        if rows.is_empty() {
            return Err(bad("no transitions".into()));
        }
        let mut starts = Vec::with_capacity(n);
        let mut start = 0i64;
        for (t, &end) in ends.iter().enumerate() {
            starts.push(start);
            if end {
                start = t as i64 + 1;
            }
        }
        let dims: Vec<i64> = shape.iter().map(|&d| d as i64).collect();
        // SAFETY: `frames` holds exactly N·H·W·C bytes (checked above), lives in `frame_buf`
        // as long as the tensor (which is dropped first) and is never written while the tensor
        // exists (the tensor is only read: index_select gathers copies); neither a Vec's heap
        // buffer nor a memory map moves when its owner is moved.
        let strides = [dims[1] * dims[2] * dims[3], dims[2] * dims[3], dims[3], 1];
        let tensor = unsafe { Tensor::f_from_blob(frames.as_ptr(), &dims, &strides, Kind::Uint8, Device::Cpu) }
            .map_err(|e| bad(format!("frames: {e}")))?;
        Ok(Self {
            frames: tensor,
            frame_buf: frames,
            frame_shape: [dims[1], dims[2], dims[3]],
            act_dim,
            actions,
            rewards,
            masks,
            ends: ends.to_vec(),
            rows,
            starts,
            options,
            seed,
        })
    }

    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether there are none (never: construction refuses an empty dataset).
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Applies a reward rescaling (see [`crate::data::tune_rewards`]); returns the factor used.
    pub fn tune_rewards(&mut self, mode: crate::data::RewardTune) -> f64 {
        let returns = self.trajectory_returns();
        crate::data::tune_reward_column(&mut self.rewards, &returns, mode)
    }

    /// Returns of the stored trajectories (split at episode ends).
    pub fn trajectory_returns(&self) -> Vec<f64> {
        let mut returns = Vec::new();
        let mut acc = 0.0;
        for (r, &end) in self.rewards.iter().zip(&self.ends) {
            acc += f64::from(*r);
            if end {
                returns.push(acc);
                acc = 0.0;
            }
        }
        if acc != 0.0 {
            returns.push(acc);
        }
        returns
    }

    /// Transitions whose bootstrap is masked (terminal).
    pub fn terminal_transitions(&self) -> usize {
        self.rows.iter().filter(|&&t| self.masks[t as usize] == 0.0).count()
    }

    /// Whether the frames are mapped from the file (not held in memory).
    pub fn frames_mapped(&self) -> bool {
        self.frame_buf.is_mapped()
    }

    /// Bytes of the frame array (held once, or mapped).
    pub fn frame_bytes(&self) -> usize {
        self.frame_buf.len()
    }

    /// The observation shape the agent sees: (H, W, C · frame_stack).
    pub fn obs_shape(&self) -> [i64; 3] {
        let [h, w, c] = self.frame_shape;
        [h, w, c * self.options.frame_stack as i64]
    }

    /// Stacked frames (B, H, W, C·S) of rows `rows` whose stack may not reach before `starts`.
    fn stacked(&self, rows: &[i64], starts: &[i64]) -> Tensor {
        let s = self.options.frame_stack as i64;
        let idx: Vec<i64> = rows.iter().zip(starts).flat_map(|(&t, &st)| (0..s).map(move |j| (t - (s - 1 - j)).max(st))).collect();
        let [h, w, c] = self.frame_shape;
        let b = rows.len() as i64;
        let g = self.frames.index_select(0, &Tensor::from_slice(&idx));
        g.view([b, s, h, w, c]).permute([0, 2, 3, 1, 4]).reshape([b, h, w, s * c])
    }

    /// The batch of transitions `idx` (indices into `0..len()`) at training step `step`, moved to
    /// `device`: frame stacks of the rows and of their next rows, then (with probability `p_aug`,
    /// one coin per batch) one random crop per sample, shared by its observation and next
    /// observation.
    pub fn batch(&self, idx: &[i64], step: i64, device: Device) -> Batch {
        let rows: Vec<i64> = idx.iter().map(|&i| self.rows[i as usize]).collect();
        let starts: Vec<i64> = rows.iter().map(|&t| self.starts[t as usize]).collect();
        let next: Vec<i64> = rows.iter().map(|&t| t + 1).collect();
        let mut obs = self.stacked(&rows, &starts);
        let mut next_obs = self.stacked(&next, &starts);
        let mut rng = Rng::seed_from_u64(self.seed ^ (step as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xa11c_e5ed);
        if self.options.p_aug > 0.0 && rng.uniform(0.0, 1.0) < self.options.p_aug {
            let offsets: Vec<(i64, i64)> = rows.iter().map(|_| (self.offset(&mut rng), self.offset(&mut rng))).collect();
            obs = crop(&obs, &offsets, self.options.crop_pad);
            next_obs = crop(&next_obs, &offsets, self.options.crop_pad);
        }
        let d = self.act_dim;
        let actions: Vec<f32> = rows.iter().flat_map(|&t| self.actions[t as usize * d..(t as usize + 1) * d].iter().copied()).collect();
        // The next transition's action (FQL's actions[min(i + 1, N − 1)], across trajectory ends).
        let next_actions = self.options.next_actions.then(|| {
            let last = self.rows.len().saturating_sub(1);
            let v: Vec<f32> = idx
                .iter()
                .flat_map(|&i| {
                    let t = self.rows[(i as usize + 1).min(last)] as usize;
                    self.actions[t * d..(t + 1) * d].iter().copied()
                })
                .collect();
            Tensor::from_slice(&v).view([idx.len() as i64, d as i64])
        });
        let to = |t: &Tensor| crate::nn::to_device_async(t, device);
        let pick = |v: &[f32]| to(&Tensor::from_slice(&rows.iter().map(|&t| v[t as usize]).collect::<Vec<f32>>()));
        Batch {
            obs: to(&obs),
            actions: to(&Tensor::from_slice(&actions).view([rows.len() as i64, d as i64])),
            rewards: pick(&self.rewards),
            next_obs: to(&next_obs),
            masks: pick(&self.masks),
            next_actions: next_actions.map(|t| to(&t)),
        }
    }

    fn offset(&self, rng: &mut Rng) -> i64 {
        let span = 2 * self.options.crop_pad + 1;
        (rng.uniform(0.0, span as f64).floor() as i64).min(span - 1)
    }
}

/// Random crop of (B, H, W, C) frames: sample b is edge-padded by `pad` and cropped back to
/// H × W from offset `offsets[b]` = (dy, dx) ∈ [0, 2·pad]², i.e. pixel (i, j) reads
/// (clamp(dy + i − pad), clamp(dx + j − pad)); the clamp is the edge padding.
pub fn crop(x: &Tensor, offsets: &[(i64, i64)], pad: i64) -> Tensor {
    let size = x.size();
    let (b, h, w) = (size[0], size[1], size[2]);
    let dev = x.device();
    let dy = Tensor::from_slice(&offsets.iter().map(|o| o.0).collect::<Vec<_>>()).to_device(dev);
    let dx = Tensor::from_slice(&offsets.iter().map(|o| o.1).collect::<Vec<_>>()).to_device(dev);
    let ar = |n: i64| Tensor::arange(n, (Kind::Int64, dev));
    let ri = (dy.view([b, 1]) + ar(h).view([1, h]) - pad).clamp(0, h - 1).view([b, h, 1]);
    let ci = (dx.view([b, 1]) + ar(w).view([1, w]) - pad).clamp(0, w - 1).view([b, 1, w]);
    let bi = ar(b).view([b, 1, 1]);
    x.index(&[Some(bi), Some(ri), Some(ci)])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Frames whose every byte is its row index (so a gathered pixel names its row).
    fn data(n: usize, ends: &[usize], stack: usize) -> PixelData {
        let (h, w, c) = (4, 5, 3);
        let frames: Vec<u8> = (0..n).flat_map(|t| std::iter::repeat_n(t as u8, h * w * c)).collect();
        let mut e = vec![false; n];
        ends.iter().for_each(|&i| e[i] = true);
        let valid: Vec<bool> = (0..n).map(|t| t + 1 < n && !e[t]).collect();
        let opts = PixelOptions { frame_stack: stack, p_aug: 0.0, crop_pad: 3, next_actions: true };
        // Row t's action is (t, −t).
        let actions: Vec<f32> = (0..n).flat_map(|t| [t as f32, -(t as f32)]).collect();
        PixelData::from_parts(frames, [n, h, w, c], 2, actions, vec![1.0; n], vec![1.0; n], &valid, &e, opts, 0).expect("data")
    }

    /// The row each stacked frame slot of sample `b` came from.
    fn slots(x: &Tensor, b: i64, stack: i64) -> Vec<i64> {
        (0..stack).map(|j| x.int64_value(&[b, 0, 0, j * 3])).collect()
    }

    #[test]
    fn frame_stacks_pad_at_episode_starts_and_next_obs_shift_by_one() {
        // Two episodes: rows 0..=3 (row 3 ends it, so it is no transition), rows 4..=7.
        let d = data(8, &[3], 3);
        assert_eq!(d.len(), 6);
        assert_eq!(d.obs_shape(), [4, 5, 9]);
        // Transitions are rows 0, 1, 2, 4, 5, 6.
        let b = d.batch(&[0, 2, 3, 5], 0, Device::Cpu);
        assert_eq!(b.obs.size(), vec![4, 4, 5, 9]);
        assert_eq!(slots(&b.obs, 0, 3), vec![0, 0, 0]);
        assert_eq!(slots(&b.next_obs, 0, 3), vec![0, 0, 1]);
        assert_eq!(slots(&b.obs, 1, 3), vec![0, 1, 2]);
        assert_eq!(slots(&b.next_obs, 1, 3), vec![1, 2, 3]);
        // Row 4 starts the second episode: its stack never reaches row 3.
        assert_eq!(slots(&b.obs, 2, 3), vec![4, 4, 4]);
        assert_eq!(slots(&b.next_obs, 2, 3), vec![4, 4, 5]);
        assert_eq!(slots(&b.obs, 3, 3), vec![4, 5, 6]);
        assert_eq!(slots(&b.next_obs, 3, 3), vec![5, 6, 7]);
        assert_eq!(b.obs.kind(), Kind::Uint8);
        // The next transition's action, across the episode end (transition 2 is row 2, the next
        // transition row 4) and clamped at the last transition (5 → row 6 itself).
        let next = b.next_actions.as_ref().expect("asked for");
        let firsts: Vec<f64> = (0..4).map(|r| next.double_value(&[r, 0])).collect();
        assert_eq!(firsts, vec![1.0, 4.0, 5.0, 6.0]);
        let b = d.batch(&[5], 0, Device::Cpu);
        assert_eq!(b.next_actions.expect("asked for").double_value(&[0, 0]), 6.0);
    }

    #[test]
    fn crop_offsets_are_shared_by_obs_and_next_obs_and_all_stacked_frames() {
        // A frame whose pixel value encodes (row, column): value = 10·i + j.
        let (h, w) = (6i64, 6i64);
        let img: Vec<u8> = (0..h).flat_map(|i| (0..w).flat_map(move |j| [(10 * i + j) as u8; 6])).collect();
        let x = Tensor::from_slice(&img).view([1, h, w, 6]);
        let y = crop(&x, &[(0, 6)], 3);
        // dy = 0: row i reads clamp(i − 3); dx = 6: column j reads clamp(j + 3).
        for i in 0..h {
            for j in 0..w {
                let want = 10 * (i - 3).clamp(0, h - 1) + (j + 3).clamp(0, w - 1);
                for c in 0..6 {
                    assert_eq!(y.int64_value(&[0, i, j, c]), want, "({i}, {j}, {c})");
                }
            }
        }
        // Offset (3, 3) is the identity.
        assert!(crop(&x, &[(3, 3)], 3).equal(&x));
        // In a batch, p_aug = 1 crops observation and next observation alike.
        let mut d = data(12, &[], 3);
        d.options.p_aug = 1.0;
        let b = d.batch(&(0..8).collect::<Vec<_>>(), 7, Device::Cpu);
        assert_eq!(b.obs.size(), vec![8, 4, 5, 9]);
        // Every pixel of a synthetic frame is its row, so a crop keeps the row values: the
        // augmented batch still names the same rows.
        assert_eq!(slots(&b.obs, 5, 3), vec![3, 4, 5]);
        assert_eq!(slots(&b.next_obs, 5, 3), vec![4, 5, 6]);
    }

    #[test]
    fn pixel_files_with_the_wrong_arrays_are_refused() {
        use ndarray::{ArrayD, IxDyn};
        let p = Path::new("x.npz");
        let mut f = BTreeMap::new();
        f.insert("observations".to_string(), Array::F32(ArrayD::zeros(IxDyn(&[4, 3]))));
        let e = PixelData::from_arrays(p, f, PixelOptions::default(), 0).expect_err("state obs").to_string();
        assert!(e.contains("x.npz") && e.contains("uint8 frames"), "{e}");
        let mut f = BTreeMap::new();
        f.insert("observations".to_string(), Array::U8(ArrayD::zeros(IxDyn(&[4, 2, 2, 3]))));
        f.insert("actions".to_string(), Array::F32(ArrayD::zeros(IxDyn(&[4, 2]))));
        f.insert("terminals".to_string(), Array::Bool(ArrayD::from_elem(IxDyn(&[4]), false)));
        let e = PixelData::from_arrays(p, f.clone(), PixelOptions::default(), 0).expect_err("no rewards").to_string();
        assert!(e.contains("'rewards'"), "{e}");
        f.insert("rewards".to_string(), Array::F32(ArrayD::zeros(IxDyn(&[3]))));
        let e = PixelData::from_arrays(p, f.clone(), PixelOptions::default(), 0).expect_err("short rewards").to_string();
        assert!(e.contains("'rewards'") && e.contains("4 rows"), "{e}");
        f.insert("rewards".to_string(), Array::F32(ArrayD::zeros(IxDyn(&[4]))));
        let d = PixelData::from_arrays(p, f, PixelOptions::default(), 0).expect("valid");
        assert_eq!((d.len(), d.frame_bytes()), (3, 48));
    }

    #[test]
    fn an_uncompressed_file_trains_from_mapped_frames_with_the_batches_of_a_read_one() {
        use ndarray::{ArrayD, IxDyn};
        let dir = tempfile::tempdir().expect("tmp");
        let n = 12;
        let frames: Vec<u8> = (0..n * 4 * 5 * 3).map(|i| (i * 31 % 253) as u8).collect();
        let arrays = vec![
            ("observations", Array::U8(ArrayD::from_shape_vec(IxDyn(&[n, 4, 5, 3]), frames).expect("shape"))),
            ("actions", Array::F32(ArrayD::from_elem(IxDyn(&[n, 2]), 0.25))),
            ("rewards", Array::F32(ArrayD::from_shape_vec(IxDyn(&[n]), (0..n).map(|t| t as f32).collect()).expect("shape"))),
            ("terminals", Array::Bool(ArrayD::from_shape_vec(IxDyn(&[n]), (0..n).map(|t| t == 5).collect()).expect("shape"))),
        ];
        let (plain, packed) = (dir.path().join("plain.npz"), dir.path().join("packed.npz"));
        nspg_datasets::write_npz(&plain, &arrays, false).expect("write");
        nspg_datasets::write_npz(&packed, &arrays, true).expect("write");
        let opts = PixelOptions { frame_stack: 3, p_aug: 1.0, crop_pad: 2, next_actions: false };
        let mapped = PixelData::from_file(&plain, opts, 4).expect("mapped");
        let read = PixelData::from_file(&packed, opts, 4).expect("read");
        assert!(mapped.frames_mapped() && !read.frames_mapped());
        assert_eq!((mapped.len(), mapped.frame_bytes()), (read.len(), read.frame_bytes()));
        let idx: Vec<i64> = (0..mapped.len() as i64).collect();
        let (a, b) = (mapped.batch(&idx, 3, Device::Cpu), read.batch(&idx, 3, Device::Cpu));
        assert!(a.obs.equal(&b.obs) && a.next_obs.equal(&b.next_obs) && a.rewards.equal(&b.rewards));
    }
}
