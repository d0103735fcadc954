//! A minimal reader of the comma-separated tables the runs write (`cycles.csv`,
//! `traces.csv`): a header line, then numbers. Every failure names the file, and where it
//! concerns a column, the column and the line, so a damaged or foreign file is diagnosed
//! without opening it.

use super::FigureError;
use std::path::Path;

/// A numeric CSV table held as text until a column is asked for.
#[derive(Debug, Clone)]
pub struct Table {
    /// The file, as shown in messages.
    pub file: String,
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    /// Reads `path`; errors if it cannot be read, has no header or no data row, or a row
    /// has a different number of fields than the header.
    pub fn read(path: &Path) -> Result<Self, FigureError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| FigureError::Csv { file: file.clone(), message: format!("cannot read the file: {e}") })?;
        Self::parse(&text, &file)
    }

    /// Parses CSV text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Self, FigureError> {
        let err = |message: String| FigureError::Csv { file: file.to_string(), message };
        let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
        let (_, head) = lines.next().ok_or_else(|| err("the file is empty (no header line)".into()))?;
        let header: Vec<String> = head.split(',').map(|s| s.trim().to_string()).collect();
        let mut rows = Vec::new();
        for (i, line) in lines {
            let fields: Vec<String> = line.split(',').map(|s| s.trim().to_string()).collect();
            if fields.len() != header.len() {
                return Err(err(format!(
                    "line {} has {} fields but the header has {} columns",
                    i + 1,
                    fields.len(),
                    header.len()
                )));
            }
            rows.push(fields);
        }
        if rows.is_empty() {
            return Err(err("the file has a header but no data rows".into()));
        }
        Ok(Self { file: file.to_string(), header, rows })
    }

    /// Number of data rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether the table has no data rows (never true for a parsed table).
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Whether the header has column `name`.
    pub fn has(&self, name: &str) -> bool {
        self.header.iter().any(|h| h == name)
    }

    /// Column `name` as numbers (Rust's float syntax: `inf` and `NaN` are accepted, and left
    /// to the figures to skip). Errors name the file, the column and the offending line.
    pub fn column(&self, name: &str) -> Result<Vec<f64>, FigureError> {
        let col_err = |message: String| FigureError::Column { file: self.file.clone(), column: name.into(), message };
        let j = self.header.iter().position(|h| h == name).ok_or_else(|| col_err("missing from the header".into()))?;
        self.rows
            .iter()
            .enumerate()
            .map(|(i, r)| {
                r[j].parse::<f64>()
                    .map_err(|_| col_err(format!("data row {} holds \"{}\", which is not a number", i + 1, r[j])))
            })
            .collect()
    }

    /// The numbered columns `{prefix}1`, `{prefix}2`, … present (at least the first).
    pub fn numbered(&self, prefix: &str) -> Result<Vec<Vec<f64>>, FigureError> {
        let mut out = vec![self.column(&format!("{prefix}1"))?];
        let mut k = 2;
        while self.has(&format!("{prefix}{k}")) {
            out.push(self.column(&format!("{prefix}{k}"))?);
            k += 1;
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_columns_and_numbered_columns() {
        let t = Table::parse("a,x1,x2,b\n1,2,3,inf\n4,5,6,7\n", "t.csv").unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(t.column("a").unwrap(), vec![1.0, 4.0]);
        assert_eq!(t.numbered("x").unwrap(), vec![vec![2.0, 5.0], vec![3.0, 6.0]]);
        assert!(t.column("b").unwrap()[0].is_infinite());
    }

    #[test]
    fn errors_name_file_column_and_line() {
        let t = Table::parse("a,b\n1,2\n3,oops\n", "dir/cycles.csv").unwrap();
        let e = t.column("b").unwrap_err().to_string();
        assert!(e.contains("dir/cycles.csv") && e.contains("`b`") && e.contains("row 2") && e.contains("oops"), "{e}");
        let e = t.column("speed_rpm").unwrap_err().to_string();
        assert!(e.contains("`speed_rpm`") && e.contains("missing"), "{e}");
        let e = Table::parse("a,b\n1\n", "f.csv").unwrap_err().to_string();
        assert!(e.contains("f.csv") && e.contains("line 2"), "{e}");
        assert!(Table::parse("", "f.csv").unwrap_err().to_string().contains("empty"));
        assert!(Table::parse("a,b\n", "f.csv").unwrap_err().to_string().contains("no data rows"));
    }
}
