//! The CSV text that cycles and routes share: `#` comments, a header, one row per line, a grade in
//! percent; and the error that names the file, the line and the reason. Below both.

use std::fmt;

/// A cycle file that cannot be used: the file, the line (1-based, when one line is at fault)
/// and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CycleError {
    pub source: String,
    pub line: Option<usize>,
    pub reason: String,
}

impl fmt::Display for CycleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "{}: line {}: {}", self.source, line, self.reason),
            None => write!(f, "{}: {}", self.source, self.reason),
        }
    }
}

impl std::error::Error for CycleError {}

/// The lines of a CSV that hold data or the header, 1-based, trimmed: `#` comments and blank
/// lines skipped (cycles and routes share the format). A leading byte-order mark (a
/// spreadsheet's "CSV UTF-8") is not part of the header.
pub fn data_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.strip_prefix('\u{feff}')
        .unwrap_or(text)
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
}

/// The header line (its number, text and columns) and the data lines after it.
#[allow(clippy::type_complexity)]
pub fn split_header(
    text: &str,
) -> Result<(usize, &str, Vec<&str>, impl Iterator<Item = (usize, &str)>), String> {
    let mut lines = data_lines(text);
    let (header_line, header) = lines.next().ok_or("empty file: no header")?;
    let columns = header.split(',').map(str::trim).collect();
    Ok((header_line, header, columns, lines))
}

/// A data line's fields, which must be as many as the header's columns.
pub fn fields_of(line: &str, columns: usize) -> Result<Vec<&str>, String> {
    let fields: Vec<&str> = line.split(',').map(str::trim).collect();
    if fields.len() == columns {
        Ok(fields)
    } else {
        Err(format!(
            "{} fields where the header has {columns}",
            fields.len()
        ))
    }
}

/// A grade in percent as an angle [rad], refused beyond 45°.
pub fn grade_pct_to_rad(grade_pct: f64) -> Result<f64, String> {
    if grade_pct.abs() > 100.0 {
        Err(format!("grade {grade_pct} % is steeper than 45°"))
    } else {
        Ok((grade_pct / 100.0).atan())
    }
}

/// Refuse a header column that is not one of `known`: a misspelt optional column
/// (`grade_pc`) would otherwise be ignored without a word.
pub fn refuse_unknown_columns(
    columns: &[&str],
    known: &[&str],
    header: &str,
) -> Result<(), String> {
    match columns.iter().find(|c| !known.contains(c)) {
        None => Ok(()),
        Some(unknown) => Err(format!(
            "unknown column `{unknown}` in `{header}` (the columns are {})",
            known
                .iter()
                .map(|k| format!("`{k}`"))
                .collect::<Vec<_>>()
                .join(", ")
        )),
    }
}
