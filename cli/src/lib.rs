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

/// The text `nspg` prints for a failed command: the error, then each cause that adds to it
/// (anyhow's `Caused by:` list, less a cause whose text the message before it already holds, as
/// when a message is "PATH: {io error}" and its source is that io error).
pub fn error_report(e: &anyhow::Error) -> String {
    let mut causes: Vec<String> = Vec::new();
    let mut last = e.to_string();
    for cause in e.chain().skip(1) {
        let text = cause.to_string();
        if !last.contains(&text) {
            causes.push(text.clone());
        }
        last = text;
    }
    let mut out = e.to_string();
    match causes.as_slice() {
        [] => {}
        [one] => out.push_str(&format!("\n\nCaused by:\n    {one}")),
        many => {
            out.push_str("\n\nCaused by:");
            for (i, c) in many.iter().enumerate() {
                out.push_str(&format!("\n    {i}: {c}"));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_cause_already_in_its_message_is_printed_once_and_new_ones_stay() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file or directory (os error 2)");
        let e = anyhow::Error::new(io).context("x.npz: No such file or directory (os error 2)");
        assert_eq!(super::error_report(&e), "x.npz: No such file or directory (os error 2)");
        let e = anyhow::anyhow!("disk full").context("writing x.npz").context("dataset generate");
        assert_eq!(super::error_report(&e), "dataset generate\n\nCaused by:\n    0: writing x.npz\n    1: disk full");
        let e = anyhow::anyhow!("disk full").context("writing x.npz");
        assert_eq!(super::error_report(&e), "writing x.npz\n\nCaused by:\n    disk full");
    }
}
