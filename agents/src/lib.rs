//! nspg-agents: the learning library of nspg. The NSAC diffusion-policy agent with the DAC and BC
//! guidance terms over one diffusion agent, and SAC for behaviour policies (`algo`); networks,
//! the VP schedule, encoders and the optimiser (`nn`); offline transitions and batches (`data`);
//! the evaluation protocol and the [`eval::policy::Policy`] trait (`eval`); run configs and
//! presets (`config`); checkpoints and policy loading (`checkpoint`); the offline training loop,
//! which reports its progress through a callback (`train`); SAC's online loop (`online`).
//!
//! It depends on no command-line, plotting or progress-bar crate: the `nspg` binary (`nspg-cli`)
//! draws the bars and the figures. Errors are [`Error`].

pub mod algo;
pub mod checkpoint;
pub mod config;
pub mod data;
mod error;
pub mod eval;
pub mod nn;
pub mod online;
pub mod train;

pub use error::{Context, ContextError, Error, Result};

/// Keeps freed tensor memory in the process for reuse (glibc's malloc): allocations up to 32 MiB
/// come from the heap rather than fresh `mmap`s, and the heap is trimmed only above 1 GiB free.
/// The update's largest temporaries (the target critic's 10 × 2560 × 256 activations, 26 MB) are
/// made and freed every step; glibc's defaults hand them back to the kernel and page-fault them
/// in again, zeroed, next time (about a tenth of a CPU update in `perf`). Called by the `nspg`
/// binary before anything else; elsewhere (a library user, a Python process) it is the caller's
/// choice. A no-op off glibc.
pub fn tune_allocator() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes malloc's parameters; it is called before any other thread
    // exists (first thing in the binary's main) and its arguments are valid parameter values.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 1 << 30);
    }
}
