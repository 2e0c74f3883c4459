//! nspg-cli: the `nspg` application over the libraries. One file per command (`cmd`), sweeps over
//! a local process pool or Slurm (`sweep`), reports and figures (`report`, `plot`), the paper's toy
//! (`toy`), benchmarks against their references (`bench`), progress bars (`progress`), the one
//! Markdown/CSV table writer (`table`) and the project's Python interpreter for the references
//! (`python`). The binary (`main.rs`) only parses.

// The commands' doc comments are their `--help` text (clap), plain text read in a terminal:
// `<task>` and `[agent]` there are not HTML or links.
#![allow(rustdoc::invalid_html_tags, rustdoc::broken_intra_doc_links)]

pub mod bench;
pub mod cmd;
pub mod plot;
pub mod progress;
pub mod python;
pub mod report;
pub mod sweep;
pub mod table;
pub mod toy;
