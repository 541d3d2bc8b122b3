//! NGSIM US-101 vehicle trajectories: reading (both distributed layouts),
//! a frame index for replay, and writing (so generated traffic goes through
//! the same reader).
//!
//! Layouts: the original text files — 18 whitespace-separated columns, no
//! header — and the CSV export, comma-separated with a header row naming the
//! columns (any order; extra columns ignored). The 18 columns: `Vehicle_ID,
//! Frame_ID, Total_Frames, Global_Time` (ms), `Local_X` (ft, lateral, from the
//! left edge), `Local_Y` (ft, longitudinal, front of the vehicle),
//! `Global_X, Global_Y` (ft), `v_Length, v_Width` (ft), `v_Class` (1
//! motorcycle, 2 auto, 3 truck), `v_Vel` (ft/s), `v_Acc` (ft/s²), `Lane_ID`,
//! `Preceding, Following, Space_Headway` (ft), `Time_Headway` (s).
//!
//! Everything inside is metres and seconds: [`FT_TO_M`] converts at this
//! boundary and nowhere else.
//!
//! What the reader refuses, each with the line and the value: a row with
//! the wrong number of fields; a field that is not a number, not finite, or
//! not finite once converted to metres as `f32`; an id that is not a whole
//! number in range; a position, speed or size outside the plausible bounds
//! ([`MAX_ABS_POSITION_FT`], [`MAX_SPEED_FT_S`], [`MAX_LENGTH_FT`],
//! [`MAX_WIDTH_FT`]); a line that is not UTF-8. [`Recording::from_reader`]
//! also refuses a file without any vehicle record ([`NgsimError::NoRecords`])
//! and the same vehicle twice in one frame ([`NgsimError::Duplicate`]). A
//! UTF-8 byte-order mark at the start of the file is skipped. Columns this
//! reader does not use are not parsed.

use std::collections::BTreeMap;
use std::io::{BufRead, Write};

/// One foot in metres.
pub const FT_TO_M: f32 = 0.3048;

/// Largest plausible |`Local_X`| and |`Local_Y`| \[ft\] (30 km; the US-101
/// study area is 2 100 ft long and 6 lanes wide).
pub const MAX_ABS_POSITION_FT: f64 = 1e5;
/// Largest plausible `v_Vel` [ft/s] (about 330 km/h); speeds are never negative.
pub const MAX_SPEED_FT_S: f64 = 300.0;
/// Largest plausible `v_Length` \[ft\] (a road train); lengths must be positive.
pub const MAX_LENGTH_FT: f64 = 250.0;
/// Largest plausible `v_Width` \[ft\] (an oversize load); widths must be positive.
pub const MAX_WIDTH_FT: f64 = 50.0;

/// The 18 column names, in the text layout's order.
pub const COLUMNS: [&str; 18] = [
    "Vehicle_ID",
    "Frame_ID",
    "Total_Frames",
    "Global_Time",
    "Local_X",
    "Local_Y",
    "Global_X",
    "Global_Y",
    "v_Length",
    "v_Width",
    "v_Class",
    "v_Vel",
    "v_Acc",
    "Lane_ID",
    "Preceding",
    "Following",
    "Space_Headway",
    "Time_Headway",
];

/// One vehicle in one frame, in metres and seconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Record {
    /// Vehicle id.
    pub vehicle: u32,
    /// Frame number (10 Hz).
    pub frame: u32,
    /// Lateral position of the front centre from the left road edge \[m\].
    pub lateral_m: f32,
    /// Longitudinal position of the vehicle's front \[m\].
    pub front_m: f32,
    /// Length \[m\].
    pub length_m: f32,
    /// Width \[m\].
    pub width_m: f32,
    /// 1 motorcycle, 2 auto, 3 truck.
    pub class: u8,
    /// Speed [m/s].
    pub speed_m_s: f32,
    /// Acceleration [m/s²].
    pub accel_m_s2: f32,
    /// Lane (1 = leftmost; 1–5 main, 6 auxiliary, 7 on-ramp, 8 off-ramp).
    pub lane: u8,
}

/// Why a trajectory file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum NgsimError {
    /// An I/O error.
    #[error("cannot read the trajectory file: {0}")]
    Io(#[from] std::io::Error),
    /// A CSV header lacks a needed column.
    #[error("line 1: the header has no column '{0}'")]
    MissingColumn(&'static str),
    /// A bad row.
    #[error("line {line}: {reason}")]
    Row {
        /// 1-based line number.
        line: u64,
        /// What is wrong.
        reason: String,
    },
    /// A number outside its plausible bounds (see [`MAX_ABS_POSITION_FT`]
    /// and the other bounds).
    #[error("line {line}: {column} = {text} is outside {bounds}")]
    OutOfRange {
        /// 1-based line number.
        line: u64,
        /// The column (one of [`COLUMNS`]).
        column: &'static str,
        /// The value as written in the file.
        text: String,
        /// The accepted bounds, with their unit (from the `MAX_*` constants).
        bounds: String,
    },
    /// The file holds no vehicle record (empty, blank, or a header alone).
    #[error("no vehicle records (the file is empty, blank or a header alone)")]
    NoRecords,
    /// The same vehicle twice in one frame.
    #[error("vehicle {vehicle} appears twice in frame {frame}{}", lines_note(.lines))]
    Duplicate {
        /// Vehicle id.
        vehicle: u32,
        /// Frame number.
        frame: u32,
        /// The 1-based lines of both rows, when read from a file.
        lines: Option<(u64, u64)>,
    },
}

/// " (lines a and b)", or nothing without lines.
fn lines_note(lines: &Option<(u64, u64)>) -> String {
    lines.map_or(String::new(), |(a, b)| format!(" (lines {a} and {b})"))
}

/// Column positions of the fields this reader uses.
#[derive(Clone, Copy, Debug)]
struct Layout {
    fields: usize,
    at: [usize; 9],
}

/// The fields read, by their index in [`COLUMNS`].
const USED: [usize; 9] = [0, 1, 4, 5, 8, 9, 10, 11, 13];

impl Layout {
    fn text() -> Layout {
        Layout { fields: 18, at: USED }
    }

    fn from_header(names: &csv::StringRecord) -> Result<Layout, NgsimError> {
        let mut at = [0; 9];
        for (slot, &col) in at.iter_mut().zip(&USED) {
            *slot = names.iter().position(|n| n == COLUMNS[col]).ok_or(NgsimError::MissingColumn(COLUMNS[col]))?;
        }
        Ok(Layout { fields: names.len(), at })
    }
}

/// Plausible bounds of the measured fields, by index in [`COLUMNS`]:
/// (lowest, highest, whether the lowest is excluded, unit).
fn bounds(col: usize) -> Option<(f64, f64, bool, &'static str)> {
    match col {
        4 | 5 => Some((-MAX_ABS_POSITION_FT, MAX_ABS_POSITION_FT, false, "ft")),
        8 => Some((0.0, MAX_LENGTH_FT, true, "ft")),
        9 => Some((0.0, MAX_WIDTH_FT, true, "ft")),
        11 => Some((0.0, MAX_SPEED_FT_S, false, "ft/s")),
        _ => None,
    }
}

fn parse_row(fields: &[&str], layout: &Layout, line_no: u64) -> Result<Record, NgsimError> {
    let bad = |reason: String| NgsimError::Row { line: line_no, reason };
    if fields.len() != layout.fields {
        return Err(bad(format!("{} fields, expected {}", fields.len(), layout.fields)));
    }
    let mut v = [0.0f64; 9];
    for ((out, &at), &col) in v.iter_mut().zip(&layout.at).zip(&USED) {
        let text = fields[at];
        *out = text.parse().map_err(|_| bad(format!("{} = '{text}' is not a number", COLUMNS[col])))?;
        if !out.is_finite() {
            return Err(bad(format!("{} = '{text}' is not finite", COLUMNS[col])));
        }
        if let Some((lo, hi, open, unit)) = bounds(col) {
            let x = *out;
            if x > hi || x < lo || (open && x == lo) {
                return Err(NgsimError::OutOfRange {
                    line: line_no,
                    column: COLUMNS[col],
                    text: text.into(),
                    bounds: format!("{lo} {}..= {hi} {unit}", if open { "(excluded) " } else { "" }),
                });
            }
            if !((x * f64::from(FT_TO_M)) as f32).is_finite() {
                return Err(bad(format!("{} = '{text}' is not finite in metres as f32", COLUMNS[col])));
            }
        }
    }
    let int = |x: f64, name: &str, max: f64| {
        if x >= 0.0 && x <= max && x.fract() == 0.0 {
            Ok(x)
        } else {
            Err(bad(format!("{name} = {x} is not a valid id")))
        }
    };
    let ft = |x: f64| (x * f64::from(FT_TO_M)) as f32;
    let [vehicle, frame, x, y, len, width, class, vel, lane] = v;
    Ok(Record {
        vehicle: int(vehicle, "Vehicle_ID", u32::MAX as f64)? as u32,
        frame: int(frame, "Frame_ID", u32::MAX as f64)? as u32,
        lateral_m: ft(x),
        front_m: ft(y),
        length_m: ft(len),
        width_m: ft(width),
        class: int(class, "v_Class", 255.0)? as u8,
        speed_m_s: ft(vel),
        accel_m_s2: 0.0,
        lane: int(lane, "Lane_ID", 255.0)? as u8,
    })
}

/// Streams the records of a trajectory file, detecting the layout from the
/// first non-empty line (a header naming `Vehicle_ID` means CSV). A UTF-8
/// byte-order mark at the start is skipped.
///
/// A file without any record (empty, blank lines only, or a header alone)
/// streams nothing and returns `Ok`: a caller that needs records must check
/// (as [`Recording::from_reader`] does, with [`NgsimError::NoRecords`]).
/// Duplicates are not detected here (that needs the whole file; see
/// [`Recording::try_from_records`]).
///
/// # Errors
/// The first bad line, with its number, or an I/O error.
pub fn read(input: impl BufRead, mut each: impl FnMut(Record)) -> Result<(), NgsimError> {
    read_numbered(input, |r, _| each(r))
}

/// [`read`], also passing each record's 1-based line number. The first
/// non-empty line decides the layout: a header naming `Vehicle_ID` means
/// the CSV export, read from there on by the `csv` crate (quoted fields,
/// fields trimmed); otherwise the text layout, one record per line,
/// fields split at whitespace.
fn read_numbered(mut input: impl BufRead, mut each: impl FnMut(Record, u64)) -> Result<(), NgsimError> {
    let mut line_no = 0u64;
    let mut line = String::new();
    let first = loop {
        line.clear();
        line_no += 1;
        let n = input.read_line(&mut line).map_err(|e| line_error(e, line_no))?;
        if n == 0 {
            return Ok(());
        }
        let text = if line_no == 1 { line.strip_prefix('\u{feff}').unwrap_or(&line) } else { &line };
        if !text.trim().is_empty() {
            break text.trim().to_string();
        }
    };
    if first.contains("Vehicle_ID") {
        let header_line = line_no;
        let mut csv_layout = csv::ReaderBuilder::new();
        csv_layout.has_headers(false).flexible(true).trim(csv::Trim::All);
        let mut names = csv::StringRecord::new();
        csv_layout.from_reader(first.as_bytes()).read_record(&mut names).map_err(|e| csv_error(e, header_line - 1))?;
        let layout = Layout::from_header(&names)?;
        let mut rows = csv_layout.from_reader(input);
        let mut row = csv::StringRecord::new();
        while rows.read_record(&mut row).map_err(|e| csv_error(e, header_line))? {
            let at = header_line + row.position().map_or(0, csv::Position::line);
            let fields: Vec<&str> = row.iter().collect();
            if fields.iter().all(|f| f.is_empty()) {
                continue;
            }
            each(parse_row(&fields, &layout, at)?, at);
        }
        return Ok(());
    }
    let layout = Layout::text();
    each(parse_row(&first.split_whitespace().collect::<Vec<_>>(), &layout, line_no)?, line_no);
    for (i, text) in input.lines().enumerate() {
        let at = line_no + 1 + i as u64;
        let text = text.map_err(|e| line_error(e, at))?;
        if !text.trim().is_empty() {
            each(parse_row(&text.split_whitespace().collect::<Vec<_>>(), &layout, at)?, at);
        }
    }
    Ok(())
}

/// Line `line` is not UTF-8.
fn not_utf8(line: u64) -> NgsimError {
    NgsimError::Row { line, reason: "not valid UTF-8 (is the file UTF-16 or binary?)".into() }
}

/// An error reading line `line` as this reader's error: bad UTF-8 names the
/// line, any other stays an I/O error.
fn line_error(e: std::io::Error, line: u64) -> NgsimError {
    match e.kind() {
        std::io::ErrorKind::InvalidData => not_utf8(line),
        _ => NgsimError::Io(e),
    }
}

/// A `csv` reading error as this reader's error: bad UTF-8 names its line
/// (the reader's line plus `offset`, the lines read before it), an I/O
/// error stays one.
fn csv_error(e: csv::Error, offset: u64) -> NgsimError {
    let line = e.position().map_or(offset, |p| offset + p.line());
    match e.into_kind() {
        csv::ErrorKind::Io(io) => NgsimError::Io(io),
        csv::ErrorKind::Utf8 { .. } => not_utf8(line),
        other => NgsimError::Row { line, reason: format!("{other:?}") },
    }
}

/// A recording indexed by frame: every frame's vehicles are contiguous, so
/// replay touches only the frame it needs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Recording {
    records: Vec<Record>,
    /// frame → (start, end) into `records`.
    frames: BTreeMap<u32, (usize, usize)>,
}

impl Recording {
    /// Reads and indexes a whole file.
    ///
    /// # Errors
    /// As [`read`]; also [`NgsimError::NoRecords`] for a file without any
    /// record and [`NgsimError::Duplicate`] (with both lines) for the same
    /// vehicle twice in one frame.
    pub fn from_reader(input: impl BufRead) -> Result<Recording, NgsimError> {
        let mut rows = Vec::new();
        read_numbered(input, |r, line| rows.push((r, line)))?;
        if rows.is_empty() {
            return Err(NgsimError::NoRecords);
        }
        Recording::index_checked(rows, true)
    }

    /// Indexes records (any order), refusing the same (vehicle, frame) twice.
    /// An empty list is an empty recording.
    ///
    /// # Errors
    /// [`NgsimError::Duplicate`] (without lines) for the first duplicate in
    /// (frame, vehicle) order.
    pub fn try_from_records(records: Vec<Record>) -> Result<Recording, NgsimError> {
        Recording::index_checked(records.into_iter().zip(0..).collect(), false)
    }

    /// Sorts `(record, order)` rows by (frame, vehicle, order), refuses
    /// duplicates (naming the pair whose second row comes first in `order`;
    /// `order` is a line number when `lines`), and indexes.
    fn index_checked(mut rows: Vec<(Record, u64)>, lines: bool) -> Result<Recording, NgsimError> {
        rows.sort_unstable_by_key(|(r, n)| (r.frame, r.vehicle, *n));
        let dup = rows
            .windows(2)
            .filter(|w| (w[0].0.frame, w[0].0.vehicle) == (w[1].0.frame, w[1].0.vehicle))
            .min_by_key(|w| if lines { w[1].1 } else { 0 });
        if let Some(w) = dup {
            return Err(NgsimError::Duplicate {
                vehicle: w[0].0.vehicle,
                frame: w[0].0.frame,
                lines: lines.then_some((w[0].1, w[1].1)),
            });
        }
        Ok(Recording::index_sorted(rows.into_iter().map(|(r, _)| r).collect()))
    }

    /// Indexes records (any order) that are known to hold no vehicle twice in
    /// one frame, such as generated traffic; a debug build asserts it. Use
    /// [`Recording::try_from_records`] for records from elsewhere.
    pub fn from_records(mut records: Vec<Record>) -> Recording {
        records.sort_by_key(|r| (r.frame, r.vehicle));
        debug_assert!(
            records.windows(2).all(|w| (w[0].frame, w[0].vehicle) != (w[1].frame, w[1].vehicle)),
            "Recording::from_records: a vehicle appears twice in a frame"
        );
        Recording::index_sorted(records)
    }

    /// Indexes records sorted by (frame, vehicle).
    fn index_sorted(records: Vec<Record>) -> Recording {
        let mut frames = BTreeMap::new();
        let mut start = 0;
        for i in 1..=records.len() {
            if i == records.len() || records[i].frame != records[start].frame {
                frames.insert(records[start].frame, (start, i));
                start = i;
            }
        }
        Recording { records, frames }
    }

    /// The frames that hold vehicles, in increasing frame order, each with
    /// its vehicles (sorted by id). Costs one step per existing frame, however
    /// far apart the frame numbers are: walk this rather than every number in
    /// [`Recording::frame_range`] (which may span up to 2³² frames).
    pub fn frames(&self) -> impl Iterator<Item = (u32, &[Record])> + '_ {
        self.frames.iter().map(|(&f, &(a, b))| (f, &self.records[a..b]))
    }

    /// Every record, sorted by (frame, vehicle).
    pub fn records(&self) -> &[Record] {
        &self.records
    }

    /// Number of frames that hold at least one vehicle (not the width of
    /// [`Recording::frame_range`]).
    pub fn frame_count(&self) -> usize {
        self.frames.len()
    }

    /// The ids of all vehicles, sorted and without repeats.
    pub fn vehicle_ids(&self) -> Vec<u32> {
        let mut ids: Vec<u32> = self.records.iter().map(|r| r.vehicle).collect();
        ids.sort_unstable();
        ids.dedup();
        ids
    }

    /// The vehicles of `frame` (empty if the frame is not in the recording).
    pub fn frame(&self, frame: u32) -> &[Record] {
        self.frames.get(&frame).map_or(&[], |&(a, b)| &self.records[a..b])
    }

    /// First and last frame, if any. Frames between them may be missing:
    /// iterate [`Recording::frames`] rather than this range.
    pub fn frame_range(&self) -> Option<(u32, u32)> {
        Some((*self.frames.keys().next()?, *self.frames.keys().next_back()?))
    }

    /// Number of records.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// `true` if there are no records.
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }
}

/// Writes records in the CSV export layout (header + 18 columns), converting
/// back to feet; columns this simulator does not model are written as 0.
///
/// # Errors
/// I/O errors.
pub fn write_csv(mut out: impl Write, records: &[Record]) -> std::io::Result<()> {
    writeln!(out, "{}", COLUMNS.join(","))?;
    let ft = |m: f32| m / FT_TO_M;
    for r in records {
        writeln!(
            out,
            "{},{},0,{},{},{},0,0,{},{},{},{},{},{},0,0,0,0",
            r.vehicle,
            r.frame,
            u64::from(r.frame) * 100,
            ft(r.lateral_m),
            ft(r.front_m),
            ft(r.length_m),
            ft(r.width_m),
            r.class,
            ft(r.speed_m_s),
            ft(r.accel_m_s2),
            r.lane
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = include_str!("../tests/data/us101_sample.txt");
    const CSV: &str = include_str!("../tests/data/us101_sample.csv");

    #[test]
    fn both_layouts_read_the_same_records_in_metres() {
        let a = Recording::from_reader(TEXT.as_bytes()).unwrap();
        let b = Recording::from_reader(CSV.as_bytes()).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.len(), 6);
        assert_eq!(a.frame_range(), Some((12, 14)));
        let v = a.frame(12)[0];
        assert_eq!((v.vehicle, v.lane, v.class), (2, 2, 2));
        assert!((v.lateral_m - 16.467 * FT_TO_M).abs() < 1e-5);
        assert!((v.front_m - 35.381 * FT_TO_M).abs() < 1e-4);
        assert!((v.length_m - 13.0 * FT_TO_M).abs() < 1e-6);
        assert!((v.speed_m_s - 40.0 * FT_TO_M).abs() < 1e-5);
        assert_eq!(a.frame(13).len(), 2);
        assert!(a.frame(99).is_empty());
    }

    #[test]
    fn bad_rows_name_their_line() {
        let bad = TEXT.replacen("40.00", "fast", 1);
        let e = Recording::from_reader(bad.as_bytes()).unwrap_err().to_string();
        assert!(e.starts_with("line 1:") && e.contains("v_Vel = 'fast'"), "{e}");
        let short = format!("{}\n1 2 3\n", TEXT.lines().next().unwrap());
        let e = Recording::from_reader(short.as_bytes()).unwrap_err().to_string();
        assert_eq!(e, "line 2: 3 fields, expected 18");
        let e = Recording::from_reader("Vehicle_ID,Frame_ID\n1,2\n".as_bytes()).unwrap_err().to_string();
        assert_eq!(e, "line 1: the header has no column 'Local_X'");
        let nan = CSV.replacen("16.467", "NaN", 1);
        let e = Recording::from_reader(nan.as_bytes()).unwrap_err().to_string();
        assert!(e.starts_with("line 2:") && e.contains("not finite"), "{e}");
    }

    #[test]
    fn written_csv_reads_back() {
        let a = Recording::from_reader(TEXT.as_bytes()).unwrap();
        let mut buf = Vec::new();
        write_csv(&mut buf, &a.records).unwrap();
        let b = Recording::from_reader(buf.as_slice()).unwrap();
        for (x, y) in a.records.iter().zip(&b.records) {
            assert_eq!((x.vehicle, x.frame, x.lane, x.class), (y.vehicle, y.frame, y.lane, y.class));
            for (p, q) in [(x.lateral_m, y.lateral_m), (x.front_m, y.front_m), (x.speed_m_s, y.speed_m_s)] {
                assert!((p - q).abs() < 1e-4, "{p} vs {q}");
            }
        }
    }

    #[test]
    fn the_csv_layout_is_read_as_csv_quotes_blank_lines_and_all() {
        let plain = Recording::from_reader(CSV.as_bytes()).unwrap();
        // Quoted header names and fields, and spaces around bare fields,
        // read as the bare ones.
        let mut lines: Vec<String> = CSV.lines().map(String::from).collect();
        lines[0] = lines[0].split(',').map(|n| format!("\"{n}\"")).collect::<Vec<_>>().join(",");
        lines[1] = lines[1].split(',').map(|f| format!("\"{f}\"")).collect::<Vec<_>>().join(",");
        lines[2] = lines[2].split(',').map(|f| format!(" {f} ")).collect::<Vec<_>>().join(",");
        let quoted = lines.join("\n") + "\n";
        assert_eq!(Recording::from_reader(quoted.as_bytes()).unwrap(), plain);
        // Blank lines are skipped and the lines after them keep their numbers.
        let mut gappy = lines.clone();
        gappy.insert(2, String::new());
        gappy.insert(3, "  ".into());
        let bad_at = 5;
        gappy[bad_at - 1] = gappy[bad_at - 1].replacen(',', ",x", 1);
        let e = Recording::from_reader((gappy.join("\n") + "\n").as_bytes()).unwrap_err().to_string();
        assert!(e.starts_with(&format!("line {bad_at}:")), "{e}");
        // Bytes that are not UTF-8 name their line.
        let mut bytes = CSV.as_bytes().to_vec();
        let second_row = CSV.find("\n2,13,").unwrap() + 1;
        bytes[second_row] = 0xff;
        let e = Recording::from_reader(&bytes[..]).unwrap_err().to_string();
        assert!(e.starts_with("line 3:") && e.contains("UTF-8"), "{e}");
    }

    #[test]
    fn a_byte_order_mark_is_skipped() {
        let csv = Recording::from_reader(CSV.as_bytes()).unwrap();
        assert_eq!(Recording::from_reader(format!("\u{feff}{CSV}").as_bytes()).unwrap(), csv);
        assert_eq!(Recording::from_reader(format!("\u{feff}{TEXT}").as_bytes()).unwrap(), csv);
        // Only at the start of the file: elsewhere it is a bad number.
        let inner = CSV.replacen("\n2,13,", "\n\u{feff}2,13,", 1);
        let e = Recording::from_reader(inner.as_bytes()).unwrap_err().to_string();
        assert!(e.starts_with("line 3:") && e.contains("Vehicle_ID"), "{e}");
    }

    #[test]
    fn implausible_or_overflowing_values_name_the_column() {
        // (text to replace in the first CSV row, replacement, column named)
        let cases = [
            ("35.381", "1e40", "Local_Y"),
            ("35.381", "-100000.5", "Local_Y"),
            ("16.467", "1e5000", "Local_X"),
            ("16.467", "200000", "Local_X"),
            (",40.00,", ",1e40,", "v_Vel"),
            (",40.00,", ",-0.5,", "v_Vel"),
            (",40.00,", ",300.01,", "v_Vel"),
            (",13.00,", ",0,", "v_Length"),
            (",13.00,", ",250.5,", "v_Length"),
            (",6.50,", ",-6.5,", "v_Width"),
            (",6.50,", ",51,", "v_Width"),
        ];
        for (from, to, column) in cases {
            let bad = CSV.replacen(from, to, 1);
            assert_ne!(bad, CSV, "{from}");
            let e = Recording::from_reader(bad.as_bytes()).unwrap_err();
            let text = e.to_string();
            let value = to.trim_matches(',');
            assert!(text.starts_with("line 2:") && text.contains(column) && text.contains(value), "{to}: {text}");
            if value != "1e5000" {
                assert!(
                    matches!(&e, NgsimError::OutOfRange { line: 2, column: c, text: t, .. } if c == &column && t == value),
                    "{e:?}"
                );
            }
        }
        let e = Recording::from_reader(CSV.replacen("35.381", "1e40", 1).as_bytes()).unwrap_err().to_string();
        assert_eq!(e, "line 2: Local_Y = 1e40 is outside -100000 ..= 100000 ft");
        let e = Recording::from_reader(CSV.replacen(",13.00,", ",0,", 1).as_bytes()).unwrap_err().to_string();
        assert_eq!(e, "line 2: v_Length = 0 is outside 0 (excluded) ..= 250 ft");
        let e = Recording::from_reader(TEXT.replacen("40.00", "1e40", 1).as_bytes()).unwrap_err().to_string();
        assert_eq!(e, "line 1: v_Vel = 1e40 is outside 0 ..= 300 ft/s");
        // The bounds themselves are accepted.
        let edge = CSV.replacen("35.381", "-100000", 1).replacen(",40.00,", ",300,", 1).replacen(",13.00,", ",250,", 1);
        let v = Recording::from_reader(edge.as_bytes()).unwrap().frame(12)[0];
        assert!((v.front_m + 100_000.0 * FT_TO_M).abs() < 0.01 && (v.speed_m_s - 300.0 * FT_TO_M).abs() < 1e-4);
        let stopped = CSV.replacen(",40.00,", ",0,", 1);
        assert_eq!(Recording::from_reader(stopped.as_bytes()).unwrap().frame(12)[0].speed_m_s, 0.0);
    }

    #[test]
    fn a_file_without_records_is_an_error() {
        let header = CSV.lines().next().unwrap();
        for input in ["", "\n", "  \n\t\n\r\n", "\u{feff}", header, &format!("{header}\n\n  \n")] {
            let e = Recording::from_reader(input.as_bytes()).unwrap_err();
            assert!(matches!(e, NgsimError::NoRecords), "{input:?}: {e:?}");
            assert!(e.to_string().starts_with("no vehicle records"), "{e}");
            // The streaming reader reports no rows, not an error.
            let mut n = 0;
            read(input.as_bytes(), |_| n += 1).unwrap();
            assert_eq!(n, 0);
        }
    }

    #[test]
    fn frames_far_apart_are_cheap_to_walk() {
        let rows = "7 4294967295 1 0 10 100 0 0 15 6 2 30 0 2 0 0 0 0\n\
                    7 0 1 0 10 50 0 0 15 6 2 30 0 2 0 0 0 0\n\
                    3 4294967295 1 0 22 80 0 0 15 6 2 30 0 3 0 0 0 0\n";
        let rec = Recording::from_reader(rows.as_bytes()).unwrap();
        assert_eq!(rec.frame_range(), Some((0, u32::MAX)));
        assert_eq!(rec.frame_count(), 2);
        let frames: Vec<(u32, Vec<u32>)> =
            rec.frames().map(|(f, v)| (f, v.iter().map(|r| r.vehicle).collect())).collect();
        assert_eq!(frames, [(0, vec![7]), (u32::MAX, vec![3, 7])]);
        let keys: Vec<(u32, u32)> = rec.records().iter().map(|r| (r.frame, r.vehicle)).collect();
        assert_eq!(keys, [(0, 7), (u32::MAX, 3), (u32::MAX, 7)]);
        assert_eq!(rec.vehicle_ids(), [3, 7]);
        assert_eq!(rec.frame(u32::MAX).len(), 2);
        let sample = Recording::from_reader(TEXT.as_bytes()).unwrap();
        assert_eq!((sample.frame_count(), sample.vehicle_ids()), (3, vec![2, 13, 20]));
        assert_eq!(sample.frames().map(|(_, v)| v.len()).sum::<usize>(), sample.len());
        let empty = Recording::default();
        assert_eq!((empty.frames().count(), empty.frame_count(), empty.records().len()), (0, 0, 0));
        assert!(empty.vehicle_ids().is_empty());
    }

    #[test]
    fn duplicates_are_refused_with_both_lines() {
        let second_row = CSV.lines().nth(1).unwrap();
        let dup = format!("{CSV}{second_row}\n");
        let e = Recording::from_reader(dup.as_bytes()).unwrap_err();
        assert!(matches!(e, NgsimError::Duplicate { vehicle: 2, frame: 12, lines: Some((2, 8)) }), "{e:?}");
        assert_eq!(e.to_string(), "vehicle 2 appears twice in frame 12 (lines 2 and 8)");
        // The same vehicle and frame with other values is a duplicate too.
        let moved = TEXT.replacen("2 13 884 1118846981400 16.447", "2 12 884 1118846981400 16.447", 1);
        let e = Recording::from_reader(moved.as_bytes()).unwrap_err().to_string();
        assert_eq!(e, "vehicle 2 appears twice in frame 12 (lines 1 and 2)");
        // Of two duplicates the one met first in the file is named.
        let two = format!("{TEXT}{}\n{}\n", TEXT.lines().nth(5).unwrap(), TEXT.lines().next().unwrap());
        let e = Recording::from_reader(two.as_bytes()).unwrap_err().to_string();
        assert_eq!(e, "vehicle 20 appears twice in frame 14 (lines 6 and 7)");

        let records = Recording::from_reader(TEXT.as_bytes()).unwrap().records().to_vec();
        let mut reversed = records.clone();
        reversed.reverse();
        assert_eq!(Recording::try_from_records(reversed.clone()).unwrap(), Recording::from_records(reversed));
        let mut twice = records.clone();
        twice.push(records[3]);
        let e = Recording::try_from_records(twice).unwrap_err();
        assert!(matches!(e, NgsimError::Duplicate { vehicle: 2, frame: 14, lines: None }), "{e:?}");
        assert_eq!(e.to_string(), "vehicle 2 appears twice in frame 14");
        assert_eq!(Recording::try_from_records(Vec::new()).unwrap(), Recording::default());
    }

    #[test]
    fn bytes_that_are_not_utf8_name_their_line() {
        let mut bytes = CSV.as_bytes().to_vec();
        let at = CSV.find("\n2,13").unwrap() + 1;
        bytes.splice(at..at, [0xff, 0xfe]);
        let e = Recording::from_reader(bytes.as_slice()).unwrap_err().to_string();
        assert!(e.starts_with("line 3:") && e.contains("UTF-8"), "{e}");
        let utf16: Vec<u8> = [0xff, 0xfe].into_iter().chain("Vehicle_ID".bytes().flat_map(|b| [b, 0])).collect();
        let e = Recording::from_reader(utf16.as_slice()).unwrap_err().to_string();
        assert!(e.starts_with("line 1:") && e.contains("UTF-8"), "{e}");
    }
}
