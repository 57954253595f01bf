//! CSV reading with the `csv` crate: separator detection, header lookup of
//! the mapped columns, one reused byte record per row (streaming over the
//! input, no per-row allocation), decimal commas per field.

use crate::mapping::{Role, Unit};
use crate::{Columns, ImportError, ImportOptions, PROGRESS_EVERY, Progress, parse_number};

/// A mapped column resolved to its index in the file.
struct Slot {
    role: usize,
    index: usize,
    name: String,
    unit: Unit,
}

pub(crate) fn read(
    bytes: &[u8],
    options: &ImportOptions,
    progress: &mut dyn FnMut(Progress),
) -> Result<Columns, ImportError> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let delimiter = options.delimiter.unwrap_or_else(|| detect_delimiter(bytes));
    let decimal_comma = options.decimal_comma.unwrap_or(delimiter != b',');
    let mut reader = csv::ReaderBuilder::new()
        .delimiter(delimiter)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let header = reader.byte_headers().map_err(|e| csv_error(&e))?.clone();
    let slots = resolve(&header, options)?;
    let mut columns = Columns::default();
    for s in &slots {
        columns.values[s.role] = Some(Vec::new());
    }
    let mut record = csv::ByteRecord::new();
    loop {
        match reader.read_byte_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => return Err(csv_error(&e)),
        }
        let row = record.position().map_or(0, |p| p.line() as usize);
        if record.iter().all(|f| f.is_empty()) {
            continue; // blank line (e.g. at the end of a logger file)
        }
        if columns.rows.len() >= options.max_rows {
            return Err(ImportError::TooManyRows {
                max: options.max_rows,
            });
        }
        push_row(&mut columns, &record, &slots, row, decimal_comma)?;
        if columns.rows.len() % PROGRESS_EVERY == 0 {
            let read = record.position().map_or(0, |p| p.byte() as usize);
            progress(Progress {
                rows: columns.rows.len(),
                bytes_read: read,
                bytes_total: bytes.len(),
            });
        }
    }
    Ok(columns)
}

fn push_row(
    columns: &mut Columns,
    record: &csv::ByteRecord,
    slots: &[Slot],
    row: usize,
    decimal_comma: bool,
) -> Result<(), ImportError> {
    for s in slots {
        let field = record.get(s.index).ok_or_else(|| {
            ImportError::at(
                row,
                &s.name,
                format!(
                    "the row has {} fields, column {} is missing",
                    record.len(),
                    s.index + 1
                ),
            )
        })?;
        let v = parse_number(field, decimal_comma).map_err(|m| ImportError::at(row, &s.name, m))?;
        if let Some(col) = columns.values[s.role].as_mut() {
            col.push(s.unit.to_si(v));
        }
    }
    columns.rows.push(row.min(u32::MAX as usize) as u32);
    Ok(())
}

/// The separator that occurs most often in the header line (`,` on a tie).
fn detect_delimiter(bytes: &[u8]) -> u8 {
    let line = bytes.split(|&b| b == b'\n').next().unwrap_or(&[]);
    let count = |c: u8| line.iter().filter(|&&b| b == c).count();
    [b';', b'\t']
        .into_iter()
        .map(|c| (count(c), c))
        .filter(|&(n, _)| n > count(b','))
        .max()
        .map_or(b',', |(_, c)| c)
}

/// Find every mapped column in the header (by name or `#N`).
fn resolve(header: &csv::ByteRecord, options: &ImportOptions) -> Result<Vec<Slot>, ImportError> {
    let names: Vec<String> = header
        .iter()
        .map(|f| String::from_utf8_lossy(f).trim().to_string())
        .collect();
    let mut slots = Vec::new();
    for (role_index, role) in Role::ALL.into_iter().enumerate() {
        let Some(spec) = options.map.get(role) else {
            continue;
        };
        let index = find_column(&names, &spec.column).ok_or_else(|| ImportError::Format {
            row: Some(1),
            column: Some(spec.column.clone()),
            message: format!(
                "mapped column for role {} not found in the header (columns: {})",
                role.key(),
                list_names(&names)
            ),
        })?;
        slots.push(Slot {
            role: role_index,
            index,
            name: spec.column.clone(),
            unit: spec.unit,
        });
    }
    Ok(slots)
}

fn find_column(names: &[String], column: &str) -> Option<usize> {
    if let Some(n) = column
        .strip_prefix('#')
        .and_then(|n| n.parse::<usize>().ok())
    {
        return (n >= 1 && n <= names.len()).then(|| n - 1);
    }
    names.iter().position(|h| h == column)
}

fn list_names(names: &[String]) -> String {
    let shown: Vec<&str> = names.iter().take(20).map(String::as_str).collect();
    let more = if names.len() > 20 { ", …" } else { "" };
    format!("{}{more}", shown.join(", "))
}

fn csv_error(e: &csv::Error) -> ImportError {
    let row = e.position().map(|p| p.line() as usize);
    ImportError::Format {
        row,
        column: None,
        message: match e.kind() {
            csv::ErrorKind::Utf8 { .. } => "is not valid UTF-8 text".into(),
            _ => format!("not readable as CSV: {e}"),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detects_semicolon_and_tab_but_defaults_to_comma() {
        assert_eq!(detect_delimiter(b"t;x;u\n1,0;2,0;3\n"), b';');
        assert_eq!(detect_delimiter(b"t\tx\n"), b'\t');
        assert_eq!(detect_delimiter(b"t,x\n"), b',');
        assert_eq!(detect_delimiter(b"time\n"), b',');
    }
}
