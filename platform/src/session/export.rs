//! Exporting a session to CSV: one file per channel, one row per message.
//!
//! Columns (see `docs/sessions.md`):
//! - `t_s`: the message's log time in seconds, exactly (`<log_time_ns / 1e9>.<9 digits>`);
//! - then one column per leaf of the message's JSON, named by its path: object keys joined by
//!   `.`, array elements by their index: `{"omega_rad_s": [0.1, 0.2, 0.3], "mode": {"name": "x"}}`
//!   gives `omega_rad_s.0`, `omega_rad_s.1`, `omega_rad_s.2`, `mode.name`. A message that is a
//!   bare value gives one column `value`; a field at path `t_s` is renamed `msg.t_s`.
//!
//! The columns are every path any message of the channel has, in the order first seen (for
//! struct messages: the struct's field order). A message without a path leaves its cell empty;
//! JSON `null` (serde_json writes NaN and infinities so) is an empty cell too. Numbers keep their
//! shortest round-trip form; strings are quoted as CSV requires. Empty arrays and objects have no
//! leaves, hence no column.
//!
//! File names: the topic without its leading `/`, other `/` turned into `.`, characters other
//! than letters, digits, `-`, `_` and `.` into `_`, plus `.csv` (`/fsw/attitude` →
//! `fsw.attitude.csv`); a name taken twice gets the channel id appended.

use super::SessionError;
use super::reader::{RawMessage, Session};
use serde::de::{DeserializeSeed, Deserializer, MapAccess, SeqAccess, Visitor};
use std::collections::{HashMap, HashSet};
use std::fmt;
use std::path::{Path, PathBuf};

/// Name of the log-time column.
pub const TIME_COLUMN: &str = "t_s";

/// Writes one CSV per channel into `dir` (created if missing); returns the files in channel order.
///
/// Reads the session twice: once to find each channel's columns, once to write the rows.
pub fn export_csv(session: &Session, dir: &Path) -> Result<Vec<PathBuf>, SessionError> {
    std::fs::create_dir_all(dir).map_err(|e| SessionError::io(dir, "create the export folder", e))?;
    let channels = session.channels();
    let slot: HashMap<u16, usize> = channels.iter().enumerate().map(|(i, c)| (c.id, i)).collect();
    let mut tables: Vec<Table> = channels.iter().map(|_| Table::default()).collect();
    let mut leaves = Vec::new();
    let mut path = String::new();

    for m in session.all_raw_messages() {
        let m = m?;
        let i = table_of(session, &slot, &m)?;
        flatten_message(session, &channels[i].topic, tables[i].rows, &m, &mut path, &mut leaves)?;
        tables[i].add_columns(&leaves);
        tables[i].rows += 1;
    }

    let mut files = Vec::with_capacity(channels.len());
    let mut writers = Vec::with_capacity(channels.len());
    let mut taken = HashSet::new();
    for (c, table) in channels.iter().zip(&tables) {
        let mut name = file_stem(&c.topic);
        if !taken.insert(name.clone()) {
            name = format!("{name}-{}", c.id);
            taken.insert(name.clone());
        }
        let file = dir.join(format!("{name}.csv"));
        let csv_err = |source| SessionError::Csv { path: file.clone(), source };
        let mut w = csv::Writer::from_path(&file).map_err(csv_err)?;
        w.write_record(std::iter::once(TIME_COLUMN).chain(table.columns.iter().map(String::as_str)))
            .map_err(csv_err)?;
        writers.push(w);
        files.push(file);
    }

    let mut written = vec![0u64; channels.len()];
    let mut row: Vec<String> = Vec::new();
    for m in session.all_raw_messages() {
        let m = m?;
        let i = table_of(session, &slot, &m)?;
        flatten_message(session, &channels[i].topic, written[i], &m, &mut path, &mut leaves)?;
        let table = &tables[i];
        row.resize(table.columns.len() + 1, String::new());
        row.iter_mut().for_each(String::clear);
        row[0] = format_time_s(m.log_time_ns);
        for (p, v) in leaves.drain(..) {
            // Every path was seen in the first pass; a file changed in between is an error.
            let col = table.index.get(&p).ok_or_else(|| SessionError::Damaged {
                path: session.path().into(),
                offset: m.chunk_offset,
                detail: format!(
                    "message {} of `{}` changed between the two export passes",
                    written[i], channels[i].topic
                ),
            })?;
            row[1 + col] = v;
        }
        writers[i].write_record(&row).map_err(|source| SessionError::Csv { path: files[i].clone(), source })?;
        written[i] += 1;
    }
    for (w, f) in writers.iter_mut().zip(&files) {
        w.flush().map_err(|e| SessionError::io(f, "write the CSV file", e))?;
    }
    Ok(files)
}

/// One channel's columns, in first-seen order.
#[derive(Default)]
struct Table {
    columns: Vec<String>,
    index: HashMap<String, usize>,
    rows: u64,
}

impl Table {
    fn add_columns(&mut self, leaves: &[(String, String)]) {
        for (p, _) in leaves {
            if !self.index.contains_key(p) {
                self.index.insert(p.clone(), self.columns.len());
                self.columns.push(p.clone());
            }
        }
    }
}

fn table_of(session: &Session, slot: &HashMap<u16, usize>, m: &RawMessage) -> Result<usize, SessionError> {
    slot.get(&m.channel_id).copied().ok_or_else(|| SessionError::Damaged {
        path: session.path().into(),
        offset: m.chunk_offset,
        detail: format!("a message of channel {}, which the file does not define", m.channel_id),
    })
}

fn flatten_message(
    session: &Session,
    topic: &str,
    index: u64,
    m: &RawMessage,
    path: &mut String,
    leaves: &mut Vec<(String, String)>,
) -> Result<(), SessionError> {
    flatten_json(&m.data, path, leaves).map_err(|source| SessionError::Decode {
        path: session.path().into(),
        topic: topic.into(),
        index,
        log_time_ns: m.log_time_ns,
        chunk_offset: m.chunk_offset,
        source,
    })
}

/// `log_time_ns` as seconds with all nine decimals: exact, and sorts as text.
pub fn format_time_s(log_time_ns: u64) -> String {
    format!("{}.{:09}", log_time_ns / 1_000_000_000, log_time_ns % 1_000_000_000)
}

/// The CSV file name (without `.csv`) for a topic.
pub fn file_stem(topic: &str) -> String {
    let stem: String = topic
        .trim_start_matches('/')
        .chars()
        .map(|c| match c {
            '/' => '.',
            c if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') => c,
            _ => '_',
        })
        .collect();
    // "." and ".." (or nothing) are not usable file names.
    if stem.chars().all(|c| c == '.') { format!("topic{stem}") } else { stem }
}

/// Flattens one JSON document into (column path, cell text), in document order.
pub fn flatten_json(
    json: &[u8],
    path: &mut String,
    leaves: &mut Vec<(String, String)>,
) -> Result<(), serde_json::Error> {
    path.clear();
    leaves.clear();
    let mut de = serde_json::Deserializer::from_slice(json);
    Flatten { path, leaves }.deserialize(&mut de)?;
    de.end()
}

/// A serde visitor that walks the document without building a `Value` (whose maps would sort
/// the keys and lose the field order).
struct Flatten<'a> {
    path: &'a mut String,
    leaves: &'a mut Vec<(String, String)>,
}

impl Flatten<'_> {
    fn leaf(self, cell: String) {
        let name = match self.path.as_str() {
            "" => "value".to_string(),
            TIME_COLUMN => format!("msg.{TIME_COLUMN}"),
            p => p.to_string(),
        };
        self.leaves.push((name, cell));
    }

    /// Appends one path segment; returns the length to truncate back to.
    fn push(path: &mut String, segment: &dyn fmt::Display) -> usize {
        use fmt::Write;
        let len = path.len();
        if len > 0 {
            path.push('.');
        }
        // Writing into a String cannot fail.
        let _ = write!(path, "{segment}");
        len
    }
}

/// Shortest round-trip text; exponent form outside 1e-5..1e16, where plain digits get long.
fn format_f64(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-5..1e16).contains(&a) { format!("{v:e}") } else { format!("{v}") }
}

impl<'de> DeserializeSeed<'de> for Flatten<'_> {
    type Value = ();
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for Flatten<'_> {
    type Value = ();

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("any JSON value")
    }
    fn visit_bool<E>(self, v: bool) -> Result<(), E> {
        self.leaf(v.to_string());
        Ok(())
    }
    fn visit_i64<E>(self, v: i64) -> Result<(), E> {
        self.leaf(v.to_string());
        Ok(())
    }
    fn visit_u64<E>(self, v: u64) -> Result<(), E> {
        self.leaf(v.to_string());
        Ok(())
    }
    fn visit_f64<E>(self, v: f64) -> Result<(), E> {
        self.leaf(format_f64(v));
        Ok(())
    }
    fn visit_str<E>(self, v: &str) -> Result<(), E> {
        self.leaf(v.to_string());
        Ok(())
    }
    fn visit_unit<E>(self) -> Result<(), E> {
        self.leaf(String::new());
        Ok(())
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        let mut i = 0usize;
        loop {
            let len = Self::push(self.path, &i);
            let more = seq.next_element_seed(Flatten { path: &mut *self.path, leaves: &mut *self.leaves })?;
            self.path.truncate(len);
            if more.is_none() {
                return Ok(());
            }
            i += 1;
        }
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        while let Some(key) = map.next_key::<String>()? {
            let len = Self::push(self.path, &key);
            map.next_value_seed(Flatten { path: &mut *self.path, leaves: &mut *self.leaves })?;
            self.path.truncate(len);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::test_util::*;
    use crate::session::{Recorder, RecorderConfig};
    use serde::Serialize;

    #[derive(Serialize)]
    struct Mode {
        name: String,
        id: u8,
    }

    #[derive(Serialize)]
    struct Frame {
        t_s: f64,
        omega_rad_s: [f64; 3],
        mode: Mode,
        gains: Vec<f64>,
        note: Option<String>,
        bad: f64,
        big: f64,
        tiny: f64,
    }

    fn frame(i: usize) -> Frame {
        Frame {
            t_s: i as f64 * 0.005,
            omega_rad_s: [0.1, -0.2 * i as f64, 3.0],
            mode: Mode { name: format!("hold, \"fine\" {i}"), id: i as u8 },
            gains: vec![0.5; i],
            note: (i == 1).then(|| "one".into()),
            bad: if i == 0 { f64::NAN } else { 1.0 },
            big: 1e20,
            tiny: 1e-7,
        }
    }

    fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
        let mut r = csv::Reader::from_path(path).unwrap();
        let headers = r.headers().unwrap().iter().map(String::from).collect();
        let rows = r.records().map(|rec| rec.unwrap().iter().map(String::from).collect()).collect();
        (headers, rows)
    }

    /// Nested objects, arrays of varying length, null, NaN, large and small numbers, quotes and
    /// commas, a field named like the time column, a bare value, two topics with one file name.
    #[test]
    fn csv_columns_are_flattened_field_paths() {
        let dir = TempDir::new("export");
        let path = dir.path().join("s.mcap");
        let mut rec = Recorder::create_with(&path, sample_info(), &RecorderConfig::default()).unwrap();
        let any = serde_json::json!({});
        let f = rec.add_channel("/fsw/frame", "Frame", &any).unwrap();
        let bare = rec.add_channel("/a/b", "u32", &any).unwrap();
        let ev = rec.add_channel("/a.b", "Event", &any).unwrap();
        for i in 0..3 {
            let t = i as u64 * TICK_NS;
            rec.write(f, t, &frame(i)).unwrap();
            rec.write(bare, t, &(7 * i as u32)).unwrap();
        }
        rec.write(ev, 1_234_567_890_123, &event(3)).unwrap();
        rec.finish().unwrap();

        let s = Session::open(&path).unwrap();
        let out = dir.path().join("csv");
        let files = export_csv(&s, &out).unwrap();
        let names: Vec<String> = files.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
        println!("files: {names:?}");
        assert_eq!(names, ["fsw.frame.csv", "a.b.csv", "a.b-3.csv"]);

        let (headers, rows) = read_csv(&files[0]);
        println!("{}", headers.join(","));
        for r in &rows {
            println!("{}", r.join(","));
        }
        assert_eq!(
            headers,
            [
                "t_s",
                "msg.t_s",
                "omega_rad_s.0",
                "omega_rad_s.1",
                "omega_rad_s.2",
                "mode.name",
                "mode.id",
                "note",
                "bad",
                "big",
                "tiny",
                "gains.0",
                "gains.1"
            ]
        );
        assert_eq!(
            rows[0],
            ["0.000000000", "0", "0.1", "-0", "3", "hold, \"fine\" 0", "0", "", "", "1e20", "1e-7", "", ""]
        );
        assert_eq!(rows[1][..4], ["0.005000000", "0.005", "0.1", "-0.2"]);
        assert_eq!(rows[1][7..12], ["one", "1", "1e20", "1e-7", "0.5"]);
        assert_eq!(rows[1][12], "");
        assert_eq!(rows[2][11..], ["0.5", "0.5"]);

        let (headers, rows) = read_csv(&files[1]);
        assert_eq!(headers, ["t_s", "value"]);
        assert_eq!(rows.iter().map(|r| r[1].as_str()).collect::<Vec<_>>(), ["0", "7", "14"]);
        let (headers, rows) = read_csv(&files[2]);
        assert_eq!(headers, ["t_s", "tick", "text"]);
        assert_eq!(rows, [["1234.567890123", "3", "event at \"3\", ok"]]);
    }

    /// The sample session: one CSV per channel, one row per message, `t_s` exact.
    #[test]
    fn sample_session_exports_one_row_per_message() {
        let dir = TempDir::new("export-sample");
        let path = dir.path().join("s.mcap");
        write_sample(&path, &RecorderConfig::default(), 500);
        let files = export_csv(&Session::open(&path).unwrap(), dir.path()).unwrap();
        let (headers, rows) = read_csv(&files[0]);
        println!("{}: {} rows, columns {headers:?}", files[0].display(), rows.len());
        assert_eq!(
            headers,
            ["t_s", "tick", "q.0", "q.1", "q.2", "q.3", "omega_rad_s.0", "omega_rad_s.1", "omega_rad_s.2"]
        );
        assert_eq!(rows.len(), 500);
        assert_eq!(rows[7][..2], ["0.035000000", "7"]);
        let q1: f64 = rows[321][3].parse().unwrap();
        assert_eq!(q1, attitude(321).q[1]);
        let (headers, rows) = read_csv(&files[2]);
        assert_eq!((headers.len(), rows.len()), (3, 50));
    }

    #[test]
    fn file_names_and_flattening_rules() {
        for (topic, stem) in
            [("/fsw/attitude", "fsw.attitude"), ("a b/c:d", "a_b.c_d"), ("/", "topic"), ("..", "topic..")]
        {
            assert_eq!(file_stem(topic), stem);
        }
        let (mut path, mut leaves) = (String::new(), Vec::new());
        flatten_json(br#"{"a":{"b":[1,{"c":true}]},"e":[],"s":"x"}"#, &mut path, &mut leaves).unwrap();
        println!("{leaves:?}");
        let want = [("a.b.0", "1"), ("a.b.1.c", "true"), ("s", "x")];
        assert_eq!(leaves, want.map(|(a, b)| (a.to_string(), b.to_string())));
        assert!(flatten_json(b"{\"a\":1} trailing", &mut path, &mut leaves).is_err());
        assert_eq!(format_time_s(5_000_000), "0.005000000");
    }
}
