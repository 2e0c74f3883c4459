//! nspg-agents: the NSAC diffusion-policy agent with DAC and BC baselines (tch), its training and
//! evaluation, SAC behaviour policies and dataset generation, and the `nspg` commands.
//!
//! Layout: `algo` (the agent, NSAC, DAC), `nn` (networks, diffusion, optimiser), `data` (offline
//! transitions and batches), `eval` (the protocol and the [`eval::policy::Policy`] trait), `config`
//! and `train` (a run), `checkpoint` (save/load, policies for acting), `behaviour` (SAC, dataset
//! generation), `toy` (the paper's toy), `cmd` (one file per command; the binary only parses).

pub mod algo;
pub mod behaviour;
pub mod checkpoint;
pub mod cmd;
pub mod config;
pub mod data;
pub mod eval;
pub mod nn;
pub mod plot;
pub mod python;
pub mod report;
pub mod sweep;
pub mod toy;
pub mod train;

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
