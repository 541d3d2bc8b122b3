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

use std::collections::BTreeMap;
use std::io::{BufRead, Write};

/// One foot in metres.
pub const FT_TO_M: f32 = 0.3048;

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
    /// Lateral position of the front centre from the left road edge [m].
    pub lateral_m: f32,
    /// Longitudinal position of the vehicle's front [m].
    pub front_m: f32,
    /// Length [m].
    pub length_m: f32,
    /// Width [m].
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
}

/// Column positions of the fields this reader uses.
#[derive(Clone, Copy, Debug)]
struct Layout {
    csv: bool,
    fields: usize,
    at: [usize; 9],
}

/// The fields read, by their index in [`COLUMNS`].
const USED: [usize; 9] = [0, 1, 4, 5, 8, 9, 10, 11, 13];

impl Layout {
    fn text() -> Layout {
        Layout { csv: false, fields: 18, at: USED }
    }

    fn from_header(line: &str) -> Result<Layout, NgsimError> {
        let names: Vec<&str> = line.split(',').map(str::trim).collect();
        let mut at = [0; 9];
        for (slot, &col) in at.iter_mut().zip(&USED) {
            *slot = names.iter().position(|n| *n == COLUMNS[col]).ok_or(NgsimError::MissingColumn(COLUMNS[col]))?;
        }
        Ok(Layout { csv: true, fields: names.len(), at })
    }
}

fn parse_row(line: &str, layout: &Layout, line_no: u64) -> Result<Record, NgsimError> {
    let fields: Vec<&str> =
        if layout.csv { line.split(',').map(str::trim).collect() } else { line.split_whitespace().collect() };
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
    }
    let int = |x: f64, name: &str, max: f64| {
        if x >= 0.0 && x <= max && x.fract() == 0.0 {
            Ok(x)
        } else {
            Err(bad(format!("{name} = {x} is not a valid id")))
        }
    };
    let ft = |x: f64| (x * FT_TO_M as f64) as f32;
    let [vehicle, frame, x, y, len, width, class, vel, lane] = v;
    if len <= 0.0 || width <= 0.0 {
        return Err(bad(format!("vehicle size {len} x {width} ft is not positive")));
    }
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
/// first non-empty line (a header naming `Vehicle_ID` means CSV).
///
/// # Errors
/// The first bad line, with its number, or an I/O error.
pub fn read(input: impl BufRead, mut each: impl FnMut(Record)) -> Result<(), NgsimError> {
    let mut layout: Option<Layout> = None;
    for (i, line) in input.lines().enumerate() {
        let line = line?;
        let line_no = i as u64 + 1;
        let trimmed = line.trim();
        if trimmed.is_empty() {
            continue;
        }
        let l = match layout {
            Some(l) => l,
            None if trimmed.contains("Vehicle_ID") => {
                layout = Some(Layout::from_header(trimmed)?);
                continue;
            }
            None => *layout.insert(Layout::text()),
        };
        each(parse_row(trimmed, &l, line_no)?);
    }
    Ok(())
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
    /// As [`read`].
    pub fn from_reader(input: impl BufRead) -> Result<Recording, NgsimError> {
        let mut records = Vec::new();
        read(input, |r| records.push(r))?;
        Ok(Recording::from_records(records))
    }

    /// Indexes records (any order).
    pub fn from_records(mut records: Vec<Record>) -> Recording {
        records.sort_by_key(|r| (r.frame, r.vehicle));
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

    /// The vehicles of `frame` (empty if the frame is not in the recording).
    pub fn frame(&self, frame: u32) -> &[Record] {
        self.frames.get(&frame).map_or(&[], |&(a, b)| &self.records[a..b])
    }

    /// First and last frame, if any.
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

    const TEXT: &str = include_str!("../../tests/data/us101_sample.txt");
    const CSV: &str = include_str!("../../tests/data/us101_sample.csv");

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
}
