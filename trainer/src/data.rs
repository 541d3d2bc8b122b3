//! Reading training and prediction data from CSV, and z-score statistics.
//!
//! A CSV has a header row (or is read as headerless, [`HeaderRow::Absent`]),
//! and its columns are separated by commas. Input and output columns are
//! chosen by name or as "the first N columns are inputs, the rest outputs".
//! Every value must parse as a finite f32 (a value beyond f32's range or one
//! that would round to 0 is refused, not turned into ∞ or 0); the first bad
//! row is an error naming its line. Errors echo values from the file cut to
//! [`ECHO_CHARS`] characters.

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

/// Whether a CSV's first line names its columns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HeaderRow {
    /// The first line is a header; one that holds only numbers is refused
    /// ([`DataError::NoHeader`]), since it is almost surely the first data row.
    Present,
    /// Every line is data; the columns are named `1`, `2`, … (1-based).
    Absent,
}

/// Longest echo of a value from the file in an error, in characters.
pub const ECHO_CHARS: usize = 40;

/// `text` cut to [`ECHO_CHARS`] characters, with "…" when it was longer.
pub fn shorten(text: &str) -> String {
    match text.char_indices().nth(ECHO_CHARS) {
        Some((i, _)) => format!("{}…", &text[..i]),
        None => text.to_string(),
    }
}

/// What is wrong with a row. Values from the file are echoed cut to
/// [`ECHO_CHARS`] characters.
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
    /// A quote opened in this row is not closed on it, so the field runs on
    /// over the following lines.
    #[error("has an unterminated quote: its quoted field runs on over {lines} more line(s)")]
    UnterminatedQuote {
        /// Lines the quoted field swallowed.
        lines: usize,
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
    /// A number beyond f32's range (|v| > 3.4028235e38), which would become ±∞.
    #[error("column '{column}': {value} is outside the f32 range (magnitude at most 3.4028235e38)")]
    OutOfRange {
        /// Column name.
        column: String,
        /// The text found.
        value: String,
    },
    /// A non-zero number below f32's smallest positive value (1.4e-45),
    /// which would silently become 0.
    #[error(
        "column '{column}': {value} is too small for f32 (below 1.4e-45) and would become 0; write 0 if 0 is meant"
    )]
    Underflow {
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
    /// The CSV is malformed (e.g. invalid UTF-8).
    #[error("{path}: malformed CSV: {source}")]
    Csv {
        /// The file.
        path: String,
        /// The parser's error.
        source: csv::Error,
    },
    /// The first line, expected to be the header, holds only numbers.
    #[error(
        "{path}: the first line '{first}' holds numbers, not column names: give the file a header row naming \
         its columns (the inputs in the model's order), or read it as headerless (--no-header)"
    )]
    NoHeader {
        /// The file.
        path: String,
        /// The first line (shortened).
        first: String,
    },
    /// The header is a single column that contains another common delimiter.
    #[error(
        "{path}: the header '{header}' is one column; columns must be separated by ',' but it contains {delimiter:?}"
    )]
    Delimiter {
        /// The file.
        path: String,
        /// The header (shortened).
        header: String,
        /// The delimiter found.
        delimiter: char,
    },
    /// A requested column is not in the header.
    #[error("{path}: no column named '{name}' (header: {header})")]
    MissingColumn {
        /// The file.
        path: String,
        /// The missing name.
        name: String,
        /// The header, comma-separated (shortened).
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
    /// The group of each row (e.g. the recording a demonstration row came
    /// from), so that the validation split keeps whole groups apart from
    /// training ([`crate::train::validation_split`]); empty when the rows
    /// are independent.
    pub groups: Vec<u64>,
}

/// FNV-1a, 64 bit.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3))
}

/// Reads the whole of `path` with the given column choice.
///
/// # Errors
/// A [`DataError`] naming the file, and for a bad row its line and reason.
pub fn read_csv(path: &Path, inputs: &Columns, outputs: &Columns, header: HeaderRow) -> Result<Dataset, DataError> {
    let shown = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| DataError::Io { path: shown.clone(), source })?;
    parse_csv(&bytes, &shown, inputs, outputs, header)
}

/// [`read_csv`] over bytes already in memory; `name` is used in errors.
///
/// # Errors
/// As [`read_csv`].
pub fn parse_csv(
    bytes: &[u8],
    name: &str,
    inputs: &Columns,
    outputs: &Columns,
    header: HeaderRow,
) -> Result<Dataset, DataError> {
    let mut rows = CsvRows::new(bytes, name, inputs, outputs, header)?;
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    while rows.next_row(&mut xs, &mut ys)? {}
    let n = xs.len() / rows.inputs.len();
    if n == 0 {
        return Err(DataError::Empty { path: name.to_string() });
    }
    Ok(Dataset {
        input_names: rows.input_names(),
        output_names: rows.output_names(),
        x: DMatrix::from_row_slice(n, rows.inputs.len(), &xs),
        y: DMatrix::from_row_slice(n, rows.outputs.len(), &ys),
        hash: fnv1a64(bytes),
        groups: Vec::new(),
    })
}

/// Opens `path` for reading row by row ([`CsvRows`]), buffered.
///
/// # Errors
/// As [`CsvRows::new`], and [`DataError::Io`] if the file cannot be opened.
pub fn open_csv(
    path: &Path,
    inputs: &Columns,
    outputs: &Columns,
    header: HeaderRow,
) -> Result<CsvRows<std::io::BufReader<std::fs::File>>, DataError> {
    let shown = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|source| DataError::Io { path: shown.clone(), source })?;
    CsvRows::new(std::io::BufReader::new(file), &shown, inputs, outputs, header)
}

/// A CSV read one row at a time, so a file of any length takes constant
/// memory: the header and the column choice are checked at the start, every
/// row when it is read.
pub struct CsvRows<R: std::io::Read> {
    reader: csv::Reader<R>,
    path: String,
    header: Vec<String>,
    inputs: Vec<usize>,
    outputs: Vec<usize>,
    record: csv::StringRecord,
    line: u64,
}

impl<R: std::io::Read> CsvRows<R> {
    /// Reads the header of `source` (named `name` in errors) and resolves the columns.
    ///
    /// # Errors
    /// [`DataError::NoHeader`] for a `Present` header of numbers only,
    /// [`DataError::Delimiter`] for a one-column header containing `;`, tab
    /// or `|`, [`DataError::MissingColumn`] or [`DataError::Selection`] for a
    /// column choice the file cannot meet, [`DataError::Csv`] if it cannot be parsed.
    pub fn new(
        source: R,
        name: &str,
        inputs: &Columns,
        outputs: &Columns,
        header: HeaderRow,
    ) -> Result<Self, DataError> {
        let path = name.to_string();
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(header == HeaderRow::Present)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(source);
        let first: Vec<String> = reader
            .headers()
            .map_err(|source| DataError::Csv { path: path.clone(), source })?
            .iter()
            .map(str::to_string)
            .collect();
        if let [only] = first.as_slice() {
            if let Some(delimiter) = [';', '\t', '|'].into_iter().find(|&c| only.contains(c)) {
                return Err(DataError::Delimiter { path, header: shorten(only), delimiter });
            }
        }
        let names: Vec<String> = match header {
            HeaderRow::Present if !first.is_empty() && first.iter().all(|f| f.parse::<f64>().is_ok()) => {
                return Err(DataError::NoHeader { path, first: shorten(&first.join(",")) })
            }
            HeaderRow::Present => first,
            HeaderRow::Absent => (1..=first.len()).map(|i| i.to_string()).collect(),
        };
        let find = |name: &str| {
            names.iter().position(|h| h == name).ok_or_else(|| DataError::MissingColumn {
                path: path.clone(),
                name: shorten(name),
                header: shorten(&names.join(",")),
            })
        };
        let selection_error = |reason: String| DataError::Selection { path: path.clone(), reason };
        let in_idx: Vec<usize> = match inputs {
            Columns::Names(n) => n.iter().map(|n| find(n)).collect::<Result<_, _>>()?,
            Columns::First(n) if *n <= names.len() => (0..*n).collect(),
            Columns::First(n) => {
                return Err(selection_error(format!("{n} input columns asked, the file has {}", names.len())))
            }
            Columns::Rest => return Err(selection_error("inputs must be named or counted".into())),
        };
        let out_idx: Vec<usize> = match outputs {
            Columns::Names(n) => n.iter().map(|n| find(n)).collect::<Result<_, _>>()?,
            Columns::First(0) => Vec::new(),
            Columns::First(n) => (0..names.len()).filter(|i| !in_idx.contains(i)).take(*n).collect(),
            Columns::Rest => (0..names.len()).filter(|i| !in_idx.contains(i)).collect(),
        };
        if in_idx.is_empty() {
            return Err(selection_error("no input columns".into()));
        }
        Ok(CsvRows {
            reader,
            path,
            header: names,
            inputs: in_idx,
            outputs: out_idx,
            record: csv::StringRecord::new(),
            line: 0,
        })
    }

    /// Names of the input columns, in the order read.
    pub fn input_names(&self) -> Vec<String> {
        self.inputs.iter().map(|&i| self.header[i].clone()).collect()
    }

    /// Names of the output columns, in the order read.
    pub fn output_names(&self) -> Vec<String> {
        self.outputs.iter().map(|&i| self.header[i].clone()).collect()
    }

    /// 1-based line number of the last row read (0 before the first).
    pub fn line(&self) -> u64 {
        self.line
    }

    /// Bytes of the file read so far, up to the start of the last row read.
    pub fn bytes_read(&self) -> u64 {
        self.record.position().map_or(0, |p| p.byte())
    }

    /// Reads the next row, appending its inputs to `x` and its outputs to
    /// `y`; `false` at the end of the file.
    ///
    /// # Errors
    /// [`DataError::Row`] naming the line: a wrong field count, an
    /// unterminated quote, or a field that is not a finite f32 (not a number,
    /// NaN/∞, beyond f32's range, or a non-zero value that would become 0).
    /// [`DataError::Csv`] if the parser fails.
    pub fn next_row(&mut self, x: &mut Vec<f32>, y: &mut Vec<f32>) -> Result<bool, DataError> {
        match self.reader.read_record(&mut self.record) {
            Ok(false) => return Ok(false),
            Ok(true) => {}
            Err(source) => return Err(DataError::Csv { path: self.path.clone(), source }),
        }
        self.line = self.record.position().map_or(0, |p| p.line());
        let row_error = |reason| DataError::Row { path: self.path.clone(), line: self.line, reason };
        let swallowed: usize = self.record.iter().map(|f| f.matches('\n').count()).sum();
        if swallowed > 0 {
            return Err(row_error(RowError::UnterminatedQuote { lines: swallowed }));
        }
        if self.record.len() != self.header.len() {
            return Err(row_error(RowError::ColumnCount { expected: self.header.len(), found: self.record.len() }));
        }
        for (idx, dst) in [(&self.inputs, &mut *x), (&self.outputs, &mut *y)] {
            for &c in idx.iter() {
                let text = self.record.get(c).unwrap_or("");
                dst.push(number(text, &self.header[c]).map_err(row_error)?);
            }
        }
        Ok(true)
    }
}

/// The f32 value of `text` in column `column`.
///
/// # Errors
/// A [`RowError`] if it is not a number, NaN or infinite, beyond f32's range,
/// or non-zero but below f32's smallest positive value.
fn number(text: &str, column: &str) -> Result<f32, RowError> {
    let (column, value) = (column.to_string(), shorten(text));
    let v: f32 = match text.parse() {
        Ok(v) => v,
        Err(_) => return Err(RowError::NotANumber { column, value }),
    };
    if v.is_nan() || (v.is_infinite() && text.to_ascii_lowercase().contains("inf")) {
        return Err(RowError::NonFinite { column, value });
    }
    if v.is_infinite() {
        return Err(RowError::OutOfRange { column, value });
    }
    let mantissa = text.split(['e', 'E']).next().unwrap_or("");
    if v == 0.0 && mantissa.bytes().any(|b| (b'1'..=b'9').contains(&b)) {
        return Err(RowError::Underflow { column, value });
    }
    Ok(v)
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

    /// The z-score of value `v` in column `c`, exactly as `mdn-core`
    /// computes it at inference ([`mdn_core::z_score`], clamped to
    /// `±`[`mdn_core::NORM_CLAMP`]).
    pub fn z(&self, c: usize, v: f32) -> f32 {
        mdn_core::z_score(v, self.mean[c], self.std[c])
    }

    /// Normalised copy of row `r` of `m` into `dst` (`dst.len()` = columns).
    pub fn apply_row(&self, m: &DMatrix<f32>, r: usize, dst: &mut [f32]) {
        for (c, d) in dst.iter_mut().enumerate() {
            *d = self.z(c, m[(r, c)]);
        }
    }

    /// Normalised copy of the whole input matrix `m` (columns as fitted),
    /// clamped like [`Normaliser::z`].
    pub fn apply(&self, m: &DMatrix<f32>) -> DMatrix<f32> {
        DMatrix::from_fn(m.nrows(), m.ncols(), |r, c| self.z(c, m[(r, c)]))
    }

    /// Normalised copy of a target matrix, not clamped: `mdn-core` never
    /// z-scores outputs (it de-normalises its predictions), so a target is
    /// trained on as it is, however far out.
    pub fn apply_to_targets(&self, m: &DMatrix<f32>) -> DMatrix<f32> {
        DMatrix::from_fn(m.nrows(), m.ncols(), |r, c| (m[(r, c)] - self.mean[c]) / self.std[c])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str, i: Columns, o: Columns) -> Result<Dataset, DataError> {
        parse_csv(text.as_bytes(), "t.csv", &i, &o, HeaderRow::Present)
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
    fn a_missing_header_or_another_delimiter_is_named() {
        let e = parse("1,2,3\n4,5,6\n", Columns::First(2), Columns::Rest).unwrap_err().to_string();
        assert!(
            e.starts_with("t.csv: the first line '1,2,3' holds numbers, not column names") && e.contains("--no-header"),
            "{e}"
        );
        let d = parse_csv(b"1,2,3\n4,5,6\n", "t.csv", &Columns::First(2), &Columns::Rest, HeaderRow::Absent).unwrap();
        assert_eq!(
            (d.x.nrows(), d.input_names.clone(), d.output_names.clone()),
            (2, vec!["1".into(), "2".into()], vec!["3".into()])
        );
        assert_eq!(d.x[(0, 0)], 1.0);
        for (text, delimiter) in [("a;b;y\n1;2;3\n", ";"), ("a\tb\ty\n1\t2\t3\n", "\\t")] {
            let e = parse(text, Columns::First(2), Columns::Rest).unwrap_err().to_string();
            assert!(e.contains("is one column") && e.contains(&format!("contains '{delimiter}'")), "{e}");
        }
    }

    #[test]
    fn values_outside_f32_and_broken_quotes_are_refused_by_name() {
        let err = |text: &str| parse(text, Columns::First(1), Columns::Rest).unwrap_err().to_string();
        assert_eq!(
            err("a,y\n1,1e39\n"),
            "t.csv, line 2: row column 'y': 1e39 is outside the f32 range (magnitude at most 3.4028235e38)"
        );
        for tiny in ["1e-50", "-2.5e-46", "1e-400"] {
            let e = err(&format!("a,y\n1,{tiny}\n"));
            assert!(e.contains(&format!("{tiny} is too small for f32")) && e.contains("would become 0"), "{e}");
        }
        let d = parse("a,y\n1,1e-40\n2,0e-50\n", Columns::First(1), Columns::Rest).unwrap();
        assert!(d.y[(0, 0)] > 0.0 && d.y[(1, 0)] == 0.0, "a subnormal is kept, a written 0 is 0");
        assert_eq!(
            err("a,y\n1,2\n1,\"2\n3,4\n5,6\n"),
            "t.csv, line 3: row has an unterminated quote: its quoted field runs on over 2 more line(s)"
        );
        let e = err(&format!("a,y\n1,{}\n", "x".repeat(1_000_000)));
        assert!(e.len() < 200 && e.contains(&format!("'{}…'", "x".repeat(ECHO_CHARS))), "{}", &e[..200.min(e.len())]);
        assert_eq!(shorten("ab"), "ab");
        assert_eq!(shorten(&"é".repeat(41)), format!("{}…", "é".repeat(40)));
    }

    #[test]
    fn rows_stream_one_at_a_time() {
        let text = "a,y\n1,2\n3,4\n5,x\n";
        let mut rows =
            CsvRows::new(text.as_bytes(), "t.csv", &Columns::First(1), &Columns::Rest, HeaderRow::Present).unwrap();
        let (mut x, mut y) = (Vec::new(), Vec::new());
        assert!(rows.next_row(&mut x, &mut y).unwrap() && rows.next_row(&mut x, &mut y).unwrap());
        assert_eq!(
            (x.as_slice(), y.as_slice(), rows.line(), rows.bytes_read()),
            (&[1.0, 3.0][..], &[2.0, 4.0][..], 3, 8)
        );
        assert!(rows.next_row(&mut x, &mut y).unwrap_err().to_string().contains("line 4"));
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
