//! `nspg bench load`: the memory of loading a pixel dataset for training, against the size of
//! its frame array, with the frames mapped from the uncompressed file (what training does) and
//! read into memory (what a compressed file needs), in the same run.

use std::time::Instant;

use serde::Serialize;

/// Peak, current and anonymous resident memory of this process (VmHWM, VmRSS, RssAnon) in
/// bytes, from /proc.
fn memory_status() -> anyhow::Result<(u64, u64, u64)> {
    let s = std::fs::read_to_string("/proc/self/status")?;
    let kb = |key: &str| -> anyhow::Result<u64> {
        let line = s.lines().find(|l| l.starts_with(key)).ok_or_else(|| anyhow::anyhow!("/proc/self/status has no {key}"))?;
        Ok(line.split_whitespace().nth(1).and_then(|v| v.parse::<u64>().ok()).unwrap_or(0) * 1024)
    };
    Ok((kb("VmHWM:")?, kb("VmRSS:")?, kb("RssAnon:")?))
}

/// What loading a pixel dataset for training cost (`nspg bench load`).
#[derive(Debug, Clone, Serialize)]
pub struct LoadBenchRow {
    /// Whether the frames were mapped from the file (else read into memory).
    pub mapped: bool,
    /// Frames in the file.
    pub frames: usize,
    /// Bytes of the uint8 frame array.
    pub frame_bytes: u64,
    /// Resident memory before loading (the binary and libtorch).
    pub base_rss: u64,
    /// Peak resident memory after loading and one frame-stacked, cropped batch.
    pub peak_rss: u64,
    /// Anonymous resident memory before loading.
    pub base_anon: u64,
    /// Anonymous resident memory (what the process itself holds, not file pages the kernel may
    /// drop) after every frame went through a batch.
    pub swept_anon: u64,
    /// Seconds to load.
    pub load_s: f64,
}

impl LoadBenchRow {
    /// (peak − base) / frame bytes: 1.0 means the frames were held exactly once.
    pub fn ratio(&self) -> f64 {
        (self.peak_rss.saturating_sub(self.base_rss)) as f64 / self.frame_bytes.max(1) as f64
    }

    /// (anonymous after the sweep − before) / frame bytes.
    pub fn swept_ratio(&self) -> f64 {
        (self.swept_anon.saturating_sub(self.base_anon)) as f64 / self.frame_bytes.max(1) as f64
    }
}

/// Loads `path` for training (a 3-frame stack, crops), its frames mapped (`map`, what training
/// does with an uncompressed file) or read, and measures this process's memory after one batch
/// and after batches over every frame.
pub fn measure_load(path: &std::path::Path, map: bool) -> anyhow::Result<LoadBenchRow> {
    use nspg_agents::data::pixels::{PixelData, PixelOptions};
    let (_, base_rss, base_anon) = memory_status()?;
    let t0 = Instant::now();
    let opts = PixelOptions { frame_stack: 3, p_aug: 1.0, ..PixelOptions::default() };
    let data =
        if map { PixelData::from_file(path, opts, 0)? } else { PixelData::from_dataset(nspg_datasets::Dataset::open(path)?, opts, 0)? };
    let load_s = t0.elapsed().as_secs_f64();
    anyhow::ensure!(data.frames_mapped() == map, "the frames were {}", if map { "read, not mapped" } else { "mapped, not read" });
    let n = data.len() as i64;
    let idx: Vec<i64> = (0..256.min(n)).collect();
    let b = data.batch(&idx, 0, tch::Device::Cpu);
    anyhow::ensure!(b.obs.size()[3] == 9, "unexpected batch shape {:?}", b.obs.size());
    let (peak_rss, _, _) = memory_status()?;
    // Batches of 64: a batch's float tensor (64 × 9 × 64 × 64 × 4 bytes, 9.4 MB) is then a
    // small part of the array even at 10k frames, where batches of 1024 (151 MB, more than the
    // array) made the anonymous growth the allocator's, not the loader's.
    for start in (0..n).step_by(64) {
        let idx: Vec<i64> = (start..(start + 64).min(n)).collect();
        drop(data.batch(&idx, 0, tch::Device::Cpu));
    }
    let (_, _, swept_anon) = memory_status()?;
    Ok(LoadBenchRow {
        mapped: map,
        frames: data.frame_bytes() / (64 * 64 * 3),
        frame_bytes: data.frame_bytes() as u64,
        base_rss,
        peak_rss,
        base_anon,
        swept_anon,
        load_s,
    })
}

/// Writes a synthetic pixel dataset of `frames` 64×64×3 uint8 frames (episodes of 1001 rows,
/// stored uncompressed, as a D4RL-style npz) into `dir`, then loads it in child processes
/// (`nspg bench load --read`, mapped and then read) so that the memory measured is the
/// loader's alone.
pub fn bench_load(frames: usize, dir: &std::path::Path) -> anyhow::Result<Vec<LoadBenchRow>> {
    use ndarray::{Array1, ArrayD, IxDyn};
    use nspg_datasets::{Array, write_npz};
    anyhow::ensure!(frames >= 2, "--frames must be at least 2");
    let path = dir.join(format!("nspg-bench-load-{frames}.npz"));
    {
        let mut px = vec![0u8; frames * 64 * 64 * 3];
        for (i, chunk) in px.chunks_mut(64 * 64 * 3).enumerate() {
            chunk.iter_mut().enumerate().for_each(|(j, p)| *p = ((i * 7 + j) % 251) as u8);
        }
        let arrays = vec![
            ("observations", Array::U8(ArrayD::from_shape_vec(IxDyn(&[frames, 64, 64, 3]), px)?)),
            ("actions", Array::F32(ArrayD::zeros(IxDyn(&[frames, 5])))),
            ("rewards", Array::F32(ArrayD::zeros(IxDyn(&[frames])))),
            ("terminals", Array::Bool(Array1::from_iter((0..frames).map(|i| i % 1001 == 1000)).into_dyn())),
        ];
        write_npz(&path, &arrays, false)?;
    }
    let rows = [true, false].into_iter().map(|map| load_child(&path, frames, map)).collect();
    let _ = std::fs::remove_file(&path);
    rows
}

/// One measurement of [`bench_load`] in a child process.
fn load_child(path: &std::path::Path, frames: usize, map: bool) -> anyhow::Result<LoadBenchRow> {
    let mut cmd = std::process::Command::new(std::env::current_exe()?);
    cmd.args(["bench", "load", "--read"]).arg(path);
    if !map {
        cmd.arg("--in-memory");
    }
    let out = cmd.output()?;
    anyhow::ensure!(out.status.success(), "the loading child failed: {}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().last().unwrap_or_default();
    let v: serde_json::Value = serde_json::from_str(line).map_err(|e| anyhow::anyhow!("child output '{line}': {e}"))?;
    let num = |k: &str| v[k].as_u64().unwrap_or(0);
    Ok(LoadBenchRow {
        mapped: map,
        frames,
        frame_bytes: num("frame_bytes"),
        base_rss: num("base_rss"),
        peak_rss: num("peak_rss"),
        base_anon: num("base_anon"),
        swept_anon: num("swept_anon"),
        load_s: v["load_s"].as_f64().unwrap_or(f64::NAN),
    })
}
