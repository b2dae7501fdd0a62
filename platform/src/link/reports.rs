//! The diagnosis reports in the reports folder (`platform diagnose --report DIR/NAME`): the list
//! clients see and safe file lookup, as for sessions.

use shared::protocol::ReportEntry;
use std::path::{Path, PathBuf};

/// Files a report folder may serve.
const FILES: [&str; 2] = ["index.html", "diagnosis.json"];

/// Every sub-folder of `dir` with an `index.html`, by name; its accepted effects from
/// `diagnosis.json`. A missing folder is an empty list (nothing diagnosed yet).
pub fn list(dir: &Path) -> Result<Vec<ReportEntry>, String> {
    let rd = match std::fs::read_dir(dir) {
        Ok(rd) => rd,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(format!("{}: cannot list reports: {e}", dir.display())),
    };
    let mut out = Vec::new();
    for e in rd.flatten() {
        let p = e.path();
        let Some(name) = p.file_name().and_then(|n| n.to_str()).map(str::to_string) else { continue };
        if !p.join("index.html").is_file() || !plain(&name) {
            continue;
        }
        let accepted = std::fs::read_to_string(p.join("diagnosis.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| {
                v.get("accepted")?
                    .as_array()
                    // The change's label (`dead_zone:over_modelled`); reports from before changes had kinds: the effect.
                    .map(|a| {
                        a.iter()
                            .filter_map(|x| x.get("label").or_else(|| x.get("effect"))?.as_str().map(str::to_string))
                            .collect::<Vec<_>>()
                    })
            })
            .unwrap_or_default();
        out.push(ReportEntry { url: format!("/reports/{name}/index.html"), name, accepted });
    }
    out.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(out)
}

fn plain(name: &str) -> bool {
    !name.is_empty() && !name.starts_with('.') && name.chars().all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
}

/// `dir/name/file` if both are plain names and `file` is one a report serves.
pub fn resolve(dir: &Path, name: &str, file: &str) -> Option<PathBuf> {
    if !plain(name) || !FILES.contains(&file) {
        return None;
    }
    let p = dir.join(name).join(file);
    p.is_file().then_some(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_reports_and_refuses_paths_outside() {
        let dir = std::env::temp_dir().join(format!("iacs-reports-{}", std::process::id()));
        let r = dir.join("rig-a");
        std::fs::create_dir_all(&r).unwrap();
        std::fs::write(r.join("index.html"), "<html></html>").unwrap();
        std::fs::write(r.join("diagnosis.json"), r#"{"accepted":[{"effect":"dead_zone"}]}"#).unwrap();
        std::fs::create_dir_all(dir.join("empty")).unwrap();
        let list = list(&dir).unwrap();
        println!("{list:?}");
        assert_eq!(list.len(), 1);
        assert_eq!(list[0].accepted, vec!["dead_zone".to_string()]);
        assert_eq!(list[0].url, "/reports/rig-a/index.html");
        assert!(resolve(&dir, "rig-a", "index.html").is_some());
        assert!(resolve(&dir, "..", "index.html").is_none());
        assert!(resolve(&dir, "rig-a", "../../etc/passwd").is_none());
        assert!(list_missing_is_empty());
        std::fs::remove_dir_all(&dir).ok();
    }

    fn list_missing_is_empty() -> bool {
        list(Path::new("/nonexistent/iacs-reports")).map(|l| l.is_empty()).unwrap_or(false)
    }
}
