//! The one table writer of the reports and benchmarks: a header and rows of cells, written as a
//! Markdown table (`| a | b |`, `|---|---|`) or as CSV (RFC 4180 quoting).

use std::fmt::Write as _;

/// A table of text cells.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    /// A table with these column names.
    pub fn new<S: ToString>(header: impl IntoIterator<Item = S>) -> Self {
        Self { header: header.into_iter().map(|s| s.to_string()).collect(), rows: Vec::new() }
    }

    /// Adds a row (missing cells are empty, extra ones are kept).
    pub fn row<S: ToString>(&mut self, cells: impl IntoIterator<Item = S>) -> &mut Self {
        self.rows.push(cells.into_iter().map(|s| s.to_string()).collect());
        self
    }

    /// Rows so far.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The table in Markdown, one line per row, each line ending in a newline.
    pub fn markdown(&self) -> String {
        let line = |cells: &[String]| format!("| {} |\n", cells.join(" | "));
        let mut s = line(&self.header);
        let _ = writeln!(s, "|{}", "---|".repeat(self.header.len()));
        for r in &self.rows {
            s += &line(r);
        }
        s
    }

    /// The table as CSV: cells with a comma, a quote or a line break are quoted, quotes doubled.
    pub fn csv(&self) -> String {
        let cell = |c: &String| {
            if c.contains([',', '"', '\n', '\r']) { format!("\"{}\"", c.replace('"', "\"\"")) } else { c.clone() }
        };
        let line = |cells: &[String]| cells.iter().map(cell).collect::<Vec<_>>().join(",") + "\n";
        std::iter::once(&self.header).chain(&self.rows).map(|r| line(r)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markdown_and_csv() {
        let mut t = Table::new(["env", "steps/s"]);
        t.row(["Hopper-v5", "31,000"]).row(["say \"hi\"", "1"]);
        assert_eq!(t.markdown(), "| env | steps/s |\n|---|---|\n| Hopper-v5 | 31,000 |\n| say \"hi\" | 1 |\n");
        assert_eq!(t.csv(), "env,steps/s\nHopper-v5,\"31,000\"\n\"say \"\"hi\"\"\",1\n");
        assert_eq!(t.len(), 2);
    }
}
