//! Reading training and prediction data from CSV, and z-score statistics.
//!
//! A CSV has a header row. Input and output columns are chosen by name or as
//! "the first N columns are inputs, the rest outputs". Every value must parse
//! as a finite number; the first bad row is an error naming its line.

use nalgebra::DMatrix;
use std::path::Path;

/// Which columns to use.
#[derive(Clone, Debug, PartialEq)]
pub enum Columns {
    /// These names, in this order.
    Names(Vec<String>),
    /// The first `n` columns (inputs) — or, for outputs, every column after
    /// the inputs.
    First(usize),
    /// All columns not used as inputs.
    Rest,
}

/// What is wrong with a row.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RowError {
    /// The row has another number of fields than the header.
    #[error("has {found} fields, the header has {expected}")]
    ColumnCount {
        /// Fields in the header.
        expected: usize,
        /// Fields in the row.
        found: usize,
    },
    /// A field is not a number.
    #[error("column '{column}': '{value}' is not a number")]
    NotANumber {
        /// Column name.
        column: String,
        /// The text found.
        value: String,
    },
    /// A field is NaN or infinite.
    #[error("column '{column}': {value} is not finite")]
    NonFinite {
        /// Column name.
        column: String,
        /// The text found.
        value: String,
    },
}

/// Why a data file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// The CSV is malformed (e.g. bad quoting).
    #[error("{path}: malformed CSV: {source}")]
    Csv {
        /// The file.
        path: String,
        /// The parser's error.
        source: csv::Error,
    },
    /// A requested column is not in the header.
    #[error("{path}: no column named '{name}' (header: {header})")]
    MissingColumn {
        /// The file.
        path: String,
        /// The missing name.
        name: String,
        /// The header, comma-separated.
        header: String,
    },
    /// The column selection is impossible (e.g. more inputs than columns).
    #[error("{path}: {reason}")]
    Selection {
        /// The file.
        path: String,
        /// What is wrong.
        reason: String,
    },
    /// A bad row.
    #[error("{path}, line {line}: row {reason}")]
    Row {
        /// The file.
        path: String,
        /// 1-based line number in the file.
        line: u64,
        /// What is wrong.
        reason: RowError,
    },
    /// No data rows.
    #[error("{path}: no data rows")]
    Empty {
        /// The file.
        path: String,
    },
}

/// Rows of inputs and (optionally) outputs, raw units.
#[derive(Clone, Debug, PartialEq)]
pub struct Dataset {
    /// Input column names.
    pub input_names: Vec<String>,
    /// Output column names (empty when only inputs were read).
    pub output_names: Vec<String>,
    /// Inputs, one row per sample.
    pub x: DMatrix<f32>,
    /// Outputs, one row per sample (`n × 0` when only inputs were read).
    pub y: DMatrix<f32>,
    /// FNV-1a 64 of the file's bytes (recorded in the blob).
    pub hash: u64,
}

/// FNV-1a, 64 bit.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3))
}

/// Reads `path` with the given column choice.
///
/// # Errors
/// A [`DataError`] naming the file, and for a bad row its line and reason.
pub fn read_csv(path: &Path, inputs: &Columns, outputs: &Columns) -> Result<Dataset, DataError> {
    let shown = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| DataError::Io { path: shown.clone(), source })?;
    parse_csv(&bytes, &shown, inputs, outputs)
}

/// [`read_csv`] over bytes already in memory; `name` is used in errors.
///
/// # Errors
/// As [`read_csv`].
pub fn parse_csv(bytes: &[u8], name: &str, inputs: &Columns, outputs: &Columns) -> Result<Dataset, DataError> {
    let path = name.to_string();
    let mut reader = csv::ReaderBuilder::new().has_headers(true).flexible(true).trim(csv::Trim::All).from_reader(bytes);
    let header: Vec<String> = reader
        .headers()
        .map_err(|source| DataError::Csv { path: path.clone(), source })?
        .iter()
        .map(str::to_string)
        .collect();
    let find = |name: &str| {
        header.iter().position(|h| h == name).ok_or_else(|| DataError::MissingColumn {
            path: path.clone(),
            name: name.to_string(),
            header: header.join(","),
        })
    };
    let selection_error = |reason: String| DataError::Selection { path: path.clone(), reason };
    let in_idx: Vec<usize> = match inputs {
        Columns::Names(n) => n.iter().map(|n| find(n)).collect::<Result<_, _>>()?,
        Columns::First(n) if *n <= header.len() => (0..*n).collect(),
        Columns::First(n) => {
            return Err(selection_error(format!("{n} input columns asked, the file has {}", header.len())))
        }
        Columns::Rest => return Err(selection_error("inputs must be named or counted".into())),
    };
    let out_idx: Vec<usize> = match outputs {
        Columns::Names(n) => n.iter().map(|n| find(n)).collect::<Result<_, _>>()?,
        Columns::First(0) => Vec::new(),
        Columns::First(n) => (0..header.len()).filter(|i| !in_idx.contains(i)).take(*n).collect(),
        Columns::Rest => (0..header.len()).filter(|i| !in_idx.contains(i)).collect(),
    };
    if in_idx.is_empty() {
        return Err(selection_error("no input columns".into()));
    }
    let mut xs: Vec<f32> = Vec::new();
    let mut ys: Vec<f32> = Vec::new();
    let mut record = csv::StringRecord::new();
    loop {
        match reader.read_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {}
            Err(source) => return Err(DataError::Csv { path: path.clone(), source }),
        }
        let line = record.position().map_or(0, |p| p.line());
        let row_error = |reason| DataError::Row { path: path.clone(), line, reason };
        if record.len() != header.len() {
            return Err(row_error(RowError::ColumnCount { expected: header.len(), found: record.len() }));
        }
        for (idx, dst) in [(&in_idx, &mut xs), (&out_idx, &mut ys)] {
            for &c in idx.iter() {
                let text = record.get(c).unwrap_or("");
                let column = header[c].clone();
                let v: f32 = text
                    .parse()
                    .map_err(|_| row_error(RowError::NotANumber { column: column.clone(), value: text.into() }))?;
                if !v.is_finite() {
                    return Err(row_error(RowError::NonFinite { column, value: text.into() }));
                }
                dst.push(v);
            }
        }
    }
    let n = xs.len() / in_idx.len();
    if n == 0 {
        return Err(DataError::Empty { path });
    }
    Ok(Dataset {
        input_names: in_idx.iter().map(|&i| header[i].clone()).collect(),
        output_names: out_idx.iter().map(|&i| header[i].clone()).collect(),
        x: DMatrix::from_row_slice(n, in_idx.len(), &xs),
        y: DMatrix::from_row_slice(n, out_idx.len(), &ys),
        hash: fnv1a64(bytes),
    })
}

/// Per-column z-score statistics: `z = (v − mean) / std`, `std` including
/// the project's `+1e-8` convention (blob format, docs/blob-format.md).
#[derive(Clone, Debug, PartialEq)]
pub struct Normaliser {
    /// Column means.
    pub mean: Vec<f32>,
    /// Column standard deviations (population), plus 1e-8.
    pub std: Vec<f32>,
}

impl Normaliser {
    /// Statistics of the columns of `m` (rows `rows` only).
    pub fn fit(m: &DMatrix<f32>, rows: &[usize]) -> Normaliser {
        let n = rows.len().max(1) as f64;
        let (mut mean, mut std) = (Vec::new(), Vec::new());
        for c in 0..m.ncols() {
            let mu = rows.iter().map(|&r| m[(r, c)] as f64).sum::<f64>() / n;
            let var = rows.iter().map(|&r| (m[(r, c)] as f64 - mu).powi(2)).sum::<f64>() / n;
            mean.push(mu as f32);
            std.push((var.sqrt() + 1e-8) as f32);
        }
        Normaliser { mean, std }
    }

    /// The identity (mean 0, std 1) for `n` columns.
    pub fn identity(n: usize) -> Normaliser {
        Normaliser { mean: vec![0.0; n], std: vec![1.0; n] }
    }

    /// Normalised copy of row `r` of `m` into `dst` (`dst.len()` = columns).
    pub fn apply_row(&self, m: &DMatrix<f32>, r: usize, dst: &mut [f32]) {
        for (c, d) in dst.iter_mut().enumerate() {
            *d = (m[(r, c)] - self.mean[c]) / self.std[c];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str, i: Columns, o: Columns) -> Result<Dataset, DataError> {
        parse_csv(text.as_bytes(), "t.csv", &i, &o)
    }

    #[test]
    fn reads_named_and_counted_columns() {
        let d = parse("a,b,y\n1,2,3\n4,5,6\n", Columns::Names(vec!["b".into(), "a".into()]), Columns::Rest).unwrap();
        assert_eq!(d.input_names, ["b", "a"]);
        assert_eq!(d.output_names, ["y"]);
        assert_eq!(d.x, DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 5.0, 4.0]));
        assert_eq!(d.y, DMatrix::from_row_slice(2, 1, &[3.0, 6.0]));
        let d = parse("a,b,y\n1,2,3\n", Columns::First(2), Columns::Rest).unwrap();
        assert_eq!(d.output_names, ["y"]);
        let d = parse("a,b,y\n1,2,3\n", Columns::First(3), Columns::First(0)).unwrap();
        assert_eq!(d.y.ncols(), 0);
    }

    #[test]
    fn bad_rows_name_their_line_and_reason() {
        let e = parse("a,y\n1,2\n3\n", Columns::First(1), Columns::Rest).unwrap_err().to_string();
        assert_eq!(e, "t.csv, line 3: row has 1 fields, the header has 2");
        let e = parse("a,y\n1,2\n3,x\n", Columns::First(1), Columns::Rest).unwrap_err().to_string();
        assert_eq!(e, "t.csv, line 3: row column 'y': 'x' is not a number");
        let e = parse("a,y\n1,NaN\n", Columns::First(1), Columns::Rest).unwrap_err().to_string();
        assert_eq!(e, "t.csv, line 2: row column 'y': NaN is not finite");
        let e = parse("a,y\n1,inf\n", Columns::First(1), Columns::Rest).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("not finite"), "{e}");
        let e = parse("a,y\n", Columns::First(1), Columns::Rest).unwrap_err().to_string();
        assert_eq!(e, "t.csv: no data rows");
        let e = parse("a,y\n1,2\n", Columns::Names(vec!["q".into()]), Columns::Rest).unwrap_err().to_string();
        assert!(e.contains("no column named 'q'"), "{e}");
    }

    #[test]
    fn normaliser_statistics() {
        let m = DMatrix::from_row_slice(4, 1, &[1.0f32, 2.0, 3.0, 4.0]);
        let n = Normaliser::fit(&m, &[0, 1, 2, 3]);
        assert_eq!(n.mean, [2.5]);
        assert!((n.std[0] as f64 - 1.25f64.sqrt()).abs() < 1e-6);
        let mut z = [0.0];
        n.apply_row(&m, 3, &mut z);
        assert!((z[0] - 1.5 / 1.25f32.sqrt()).abs() < 1e-5);
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
    }
}
