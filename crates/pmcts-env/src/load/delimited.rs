//! CSV (and TSV / whitespace-separated) numeric grids.

use std::path::Path;

use super::{RawGrid, io_error};
use crate::error::ErrorKind;
use crate::grid::{Georeferencing, GridField};

const CSV: &str = "CSV";

/// Fields that mark a masked cell (compared case-insensitively, after trimming). `nan` parses
/// as NaN anyway; it is listed so the header check treats it as data.
const MASKED_MARKERS: [&str; 5] = ["", "nan", "na", "n/a", "null"];

pub(super) fn load_csv(path: &Path) -> Result<GridField, ErrorKind> {
    let bytes = std::fs::read(path).map_err(io_error)?;
    let text = String::from_utf8(bytes).map_err(|error| ErrorKind::Format {
        format: CSV,
        message: format!("not UTF-8 text ({error})"),
    })?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let records = split_records(text)?;
    parse_grid(&records)
}

/// One line of the file: its 1-based line number and its fields.
type Record = (u64, Vec<String>);

fn split_records(text: &str) -> Result<Vec<Record>, ErrorKind> {
    let first_line = text
        .lines()
        .map(str::trim)
        .find(|line| !line.is_empty() && !line.starts_with('#'));
    let delimiter = first_line.and_then(|line| {
        [b';', b'\t', b',']
            .into_iter()
            .find(|&d| line.as_bytes().contains(&d))
    });
    match delimiter {
        Some(delimiter) => {
            let mut reader = csv::ReaderBuilder::new()
                .has_headers(false)
                .delimiter(delimiter)
                .flexible(true)
                .comment(Some(b'#'))
                .trim(csv::Trim::All)
                .from_reader(text.as_bytes());
            let mut records = Vec::new();
            for record in reader.records() {
                let record = record.map_err(|error| ErrorKind::Format {
                    format: CSV,
                    message: error.to_string(),
                })?;
                let line = record.position().map_or(0, csv::Position::line);
                records.push((line, record.iter().map(str::to_owned).collect()));
            }
            Ok(records)
        }
        None => Ok(text
            .lines()
            .enumerate()
            .filter(|(_, line)| {
                let line = line.trim();
                !line.is_empty() && !line.starts_with('#')
            })
            .map(|(index, line)| {
                (
                    index as u64 + 1,
                    line.split_whitespace().map(str::to_owned).collect(),
                )
            })
            .collect()),
    }
}

fn is_masked_marker(field: &str) -> bool {
    MASKED_MARKERS
        .iter()
        .any(|marker| field.eq_ignore_ascii_case(marker))
}

fn parse_field(field: &str) -> Option<f64> {
    if is_masked_marker(field) {
        Some(f64::NAN)
    } else {
        field.parse().ok()
    }
}

fn parse_grid(records: &[Record]) -> Result<GridField, ErrorKind> {
    let is_header = records
        .first()
        .is_some_and(|(_, fields)| fields.iter().any(|f| parse_field(f).is_none()));
    let data = if is_header { &records[1..] } else { records };
    let Some((_, first)) = data.first() else {
        let cols = records.first().map_or(0, |(_, fields)| fields.len());
        return Err(ErrorKind::EmptyGrid { rows: 0, cols });
    };
    let cols = first.len();
    let mut values = Vec::with_capacity(data.len() * cols);
    for (line, fields) in data {
        if fields.len() != cols {
            return Err(ErrorKind::RaggedRow {
                line: *line,
                expected: cols,
                found: fields.len(),
            });
        }
        for (index, field) in fields.iter().enumerate() {
            let value = parse_field(field).ok_or_else(|| ErrorKind::InvalidNumber {
                line: *line,
                column: index + 1,
                text: field.clone(),
            })?;
            values.push(value);
        }
    }
    RawGrid {
        rows: data.len(),
        cols,
        values,
        georeference: None,
        georeferencing: Georeferencing::Index,
    }
    .into_grid()
}
