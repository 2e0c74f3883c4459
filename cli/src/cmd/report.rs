//! `nspg report`: the tables and figures of finished runs (see [`crate::report`]).

use crate::report::{ReportArgs, report};

/// Writes the report and prints its Markdown table.
pub fn run(args: &ReportArgs) -> anyhow::Result<()> {
    let r = report(args)?;
    let md = std::fs::read_to_string(args.out.join("report.md")).unwrap_or_default();
    print!("{}", md.split("\nFinal score:").next().unwrap_or(""));
    eprintln!(
        "wrote {}/report.md, report.csv, report.json and {} figure(s); {} run folder(s) skipped",
        args.out.display(),
        r.figures.len(),
        r.skipped.len()
    );
    Ok(())
}
