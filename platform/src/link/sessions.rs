//! The recorded sessions in the sessions folder: the list clients see, and safe file lookup.

use crate::session::Session;
use shared::protocol::SessionEntry;
use std::path::{Path, PathBuf};

/// Every `.mcap` in `dir`, newest name last; the live one is marked and not opened.
pub fn list(dir: &Path, live: &str) -> Result<Vec<SessionEntry>, String> {
    let rd = std::fs::read_dir(dir).map_err(|e| format!("{}: cannot list sessions: {e}", dir.display()))?;
    let mut out = Vec::new();
    for e in rd.flatten() {
        let p = e.path();
        if p.extension().and_then(|x| x.to_str()) != Some("mcap") {
            continue;
        }
        let Some(name) = p.file_name().and_then(|n| n.to_str()).map(str::to_string) else { continue };
        let bytes = e.metadata().map(|m| m.len()).unwrap_or(0);
        let is_live = name == live;
        let duration_s = if is_live {
            None
        } else {
            Session::open(&p).ok().and_then(|s| s.time_range_ns()).map(|(a, b)| (b - a) as f64 * 1e-9)
        };
        out.push(SessionEntry { name, bytes, duration_s, live: is_live });
    }
    out.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(out)
}

/// `dir/name` if `name` is a plain `.mcap` file name (no path parts) that exists.
pub fn resolve(dir: &Path, name: &str) -> Option<PathBuf> {
    let plain = !name.is_empty()
        && !name.starts_with('.')
        && !name.contains(['/', '\\'])
        && name.ends_with(".mcap")
        && Path::new(name).components().count() == 1;
    let p = dir.join(name);
    (plain && p.is_file()).then_some(p)
}
