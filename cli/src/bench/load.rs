//! `nspg bench load`: the peak memory of loading a pixel dataset for training, against the size
//! of its frame array.

use std::time::Instant;

use serde::Serialize;

/// Peak and current resident memory of this process (VmHWM, VmRSS) in bytes, from /proc.
fn memory_status() -> anyhow::Result<(u64, u64)> {
    let s = std::fs::read_to_string("/proc/self/status")?;
    let kb = |key: &str| -> anyhow::Result<u64> {
        let line = s.lines().find(|l| l.starts_with(key)).ok_or_else(|| anyhow::anyhow!("/proc/self/status has no {key}"))?;
        Ok(line.split_whitespace().nth(1).and_then(|v| v.parse::<u64>().ok()).unwrap_or(0) * 1024)
    };
    Ok((kb("VmHWM:")?, kb("VmRSS:")?))
}

/// What loading a pixel dataset for training cost (`nspg bench load`).
#[derive(Debug, Clone, Serialize)]
pub struct LoadBenchRow {
    /// Frames in the file.
    pub frames: usize,
    /// Bytes of the uint8 frame array.
    pub frame_bytes: u64,
    /// Resident memory before loading (the binary and libtorch).
    pub base_rss: u64,
    /// Peak resident memory after loading and one frame-stacked, cropped batch.
    pub peak_rss: u64,
    /// Seconds to load.
    pub load_s: f64,
}

impl LoadBenchRow {
    /// (peak − base) / frame bytes: 1.0 means the frames were held exactly once.
    pub fn ratio(&self) -> f64 {
        (self.peak_rss.saturating_sub(self.base_rss)) as f64 / self.frame_bytes.max(1) as f64
    }
}

/// Loads `path` as training does (a 3-frame stack, crops) and measures this process's memory.
pub fn measure_load(path: &std::path::Path) -> anyhow::Result<LoadBenchRow> {
    use nspg_agents::data::pixels::{PixelData, PixelOptions};
    let (_, base_rss) = memory_status()?;
    let t0 = Instant::now();
    let data = PixelData::from_file(path, PixelOptions { frame_stack: 3, p_aug: 1.0, ..PixelOptions::default() }, 0)?;
    let load_s = t0.elapsed().as_secs_f64();
    let idx: Vec<i64> = (0..256.min(data.len() as i64)).collect();
    let b = data.batch(&idx, 0, tch::Device::Cpu);
    anyhow::ensure!(b.obs.size()[3] == 9, "unexpected batch shape {:?}", b.obs.size());
    let (peak_rss, _) = memory_status()?;
    Ok(LoadBenchRow { frames: data.frame_bytes() / (64 * 64 * 3), frame_bytes: data.frame_bytes() as u64, base_rss, peak_rss, load_s })
}

/// Writes a synthetic pixel dataset of `frames` 64×64×3 uint8 frames (episodes of 1001 rows,
/// stored uncompressed, as a D4RL-style npz) into `dir`, then loads it in a child process
/// (`nspg bench load --read`) so that the peak memory measured is the loader's alone.
pub fn bench_load(frames: usize, dir: &std::path::Path) -> anyhow::Result<LoadBenchRow> {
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
    let out = std::process::Command::new(std::env::current_exe()?).args(["bench", "load", "--read"]).arg(&path).output()?;
    let _ = std::fs::remove_file(&path);
    anyhow::ensure!(out.status.success(), "the loading child failed: {}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().last().unwrap_or_default();
    let v: serde_json::Value = serde_json::from_str(line).map_err(|e| anyhow::anyhow!("child output '{line}': {e}"))?;
    let num = |k: &str| v[k].as_u64().unwrap_or(0);
    Ok(LoadBenchRow {
        frames,
        frame_bytes: num("frame_bytes"),
        base_rss: num("base_rss"),
        peak_rss: num("peak_rss"),
        load_s: v["load_s"].as_f64().unwrap_or(f64::NAN),
    })
}
