//! JSON traces in the two shapes loggers and scripts write: an object of
//! equally long arrays (`{"Time": [...], "Pos": [...]}`, optionally under a
//! `"columns"` key) or an array of row objects (`[{"Time": 0, "Pos": 1}, …]`).
//! Columns are named by key; `#N` is refused (JSON objects have no order).

use serde_json::{Map, Value};

use crate::mapping::{Role, Unit};
use crate::{Columns, ImportError, ImportOptions, parse_number};

pub(crate) fn read(bytes: &[u8], options: &ImportOptions) -> Result<Columns, ImportError> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let value: Value = serde_json::from_slice(bytes).map_err(|e| ImportError::Format {
        row: Some(e.line()),
        column: None,
        message: format!("not valid JSON: {e}"),
    })?;
    let mapped = mapped_roles(options)?;
    match value {
        Value::Array(rows) => from_rows(&rows, &mapped, options.max_rows),
        Value::Object(mut obj) => {
            let obj = match obj.remove("columns") {
                Some(Value::Object(inner)) => inner,
                Some(_) => return Err(shape("\"columns\" must be an object of arrays")),
                None => obj,
            };
            from_columns(&obj, &mapped, options.max_rows)
        }
        _ => Err(shape(
            "expected an object of arrays or an array of row objects",
        )),
    }
}

/// (role index, key, unit) of every mapped role.
fn mapped_roles(options: &ImportOptions) -> Result<Vec<(usize, String, Unit)>, ImportError> {
    let mut out = Vec::new();
    for (i, role) in Role::ALL.into_iter().enumerate() {
        if let Some(spec) = options.map.get(role) {
            if spec.column.starts_with('#') {
                return Err(ImportError::Mapping(format!(
                    "role {}: JSON columns are named by key, not by position ('{}')",
                    role.key(),
                    spec.column
                )));
            }
            out.push((i, spec.column.clone(), spec.unit));
        }
    }
    Ok(out)
}

fn from_columns(
    obj: &Map<String, Value>,
    mapped: &[(usize, String, Unit)],
    max_rows: usize,
) -> Result<Columns, ImportError> {
    let mut columns = Columns::default();
    let mut len: Option<usize> = None;
    for (role, key, unit) in mapped {
        let array = obj
            .get(key)
            .ok_or_else(|| missing(key, obj.keys()))?
            .as_array()
            .ok_or_else(|| ImportError::Format {
                row: None,
                column: Some(key.clone()),
                message: "must be an array of numbers".into(),
            })?;
        if array.len() > max_rows {
            return Err(ImportError::TooManyRows { max: max_rows });
        }
        if let Some(n) = len.filter(|&n| n != array.len()) {
            return Err(ImportError::Format {
                row: None,
                column: Some(key.clone()),
                message: format!("has {} values, other columns have {n}", array.len()),
            });
        }
        len = Some(array.len());
        let values = array
            .iter()
            .enumerate()
            .map(|(i, v)| number(v, i + 1, key).map(|x| unit.to_si(x)))
            .collect::<Result<Vec<f64>, _>>()?;
        columns.values[*role] = Some(values);
    }
    columns.rows = (1..=len.unwrap_or(0) as u32).collect();
    Ok(columns)
}

fn from_rows(
    rows: &[Value],
    mapped: &[(usize, String, Unit)],
    max_rows: usize,
) -> Result<Columns, ImportError> {
    if rows.len() > max_rows {
        return Err(ImportError::TooManyRows { max: max_rows });
    }
    let mut columns = Columns::default();
    for (role, _, _) in mapped {
        columns.values[*role] = Some(Vec::with_capacity(rows.len()));
    }
    for (i, row) in rows.iter().enumerate() {
        let obj = row.as_object().ok_or_else(|| ImportError::Format {
            row: Some(i + 1),
            column: None,
            message: "must be an object of column values".into(),
        })?;
        for (role, key, unit) in mapped {
            let v = obj
                .get(key)
                .ok_or_else(|| ImportError::at(i + 1, key, "is missing in this row"))?;
            let x = number(v, i + 1, key)?;
            if let Some(col) = columns.values[*role].as_mut() {
                col.push(unit.to_si(x));
            }
        }
        columns.rows.push((i + 1) as u32);
    }
    Ok(columns)
}

/// A JSON number, or a numeric string (decimal comma allowed).
fn number(v: &Value, row: usize, key: &str) -> Result<f64, ImportError> {
    match v {
        Value::Number(n) => n
            .as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| ImportError::at(row, key, "is not a finite number")),
        Value::String(s) => {
            parse_number(s.as_bytes(), true).map_err(|m| ImportError::at(row, key, m))
        }
        other => Err(ImportError::at(
            row,
            key,
            format!("expected a number, got {}", kind(other)),
        )),
    }
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
        Value::String(_) => "a string",
        Value::Number(_) => "a number",
    }
}

fn missing<'a>(key: &str, keys: impl Iterator<Item = &'a String>) -> ImportError {
    let names: Vec<&str> = keys.take(20).map(String::as_str).collect();
    ImportError::Format {
        row: None,
        column: Some(key.to_string()),
        message: format!("mapped column not found (keys: {})", names.join(", ")),
    }
}

fn shape(message: &str) -> ImportError {
    ImportError::Format {
        row: None,
        column: None,
        message: message.into(),
    }
}
