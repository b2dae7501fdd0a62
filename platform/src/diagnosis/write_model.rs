//! `platform diagnose --write-model FILE`: the corrected rig configuration. The reference's own
//! TOML text is edited in place (its comments and layout kept); every key a change touches gets
//! the new value and a comment above it saying what the diagnosis found, with its interval, and
//! what the value was. Diagnosing the same recordings against the written model accepts nothing
//! (tested in platform/tests/diagnose.rs).

use super::library::ModelSpec;
use super::search::{AcceptedEffect, Applied, build_model};
use anyhow::{Context, Result, anyhow};
use std::path::Path;

/// A leaf that differs between two serialised configurations: its path and both values.
struct Diff {
    path: Vec<String>,
    old: toml::Value,
    new: toml::Value,
}

fn diffs(a: &toml::Value, b: &toml::Value, path: &mut Vec<String>, out: &mut Vec<Diff>) {
    match (a, b) {
        (toml::Value::Table(ta), toml::Value::Table(tb)) => {
            for (k, vb) in tb {
                path.push(k.clone());
                match ta.get(k) {
                    Some(va) => diffs(va, vb, path, out),
                    None => out.push(Diff {
                        path: path.clone(),
                        old: toml::Value::String("(absent)".into()),
                        new: vb.clone(),
                    }),
                }
                path.pop();
            }
        }
        _ if a != b => out.push(Diff { path: path.clone(), old: a.clone(), new: b.clone() }),
        _ => {}
    }
}

fn to_value(m: &ModelSpec) -> Result<toml::Value> {
    toml::Value::try_from(m.to_rig()).map_err(|e| anyhow!("cannot serialise the model: {e}"))
}

/// The corrected configuration's text: `reference_text` (the reference model's TOML) with each
/// accepted change written in and commented.
pub fn corrected_toml(
    reference_text: &str,
    reference: &ModelSpec,
    applied: &[Applied],
    report: &[AcceptedEffect],
    recordings: &[String],
) -> Result<String> {
    let mut doc: toml_edit::DocumentMut =
        reference_text.parse().map_err(|e| anyhow!("the reference model's TOML does not parse: {e}"))?;
    let mut before = to_value(reference)?;
    let mut summary = Vec::new();
    for (i, a) in applied.iter().enumerate() {
        let after_model = build_model(reference, &applied[..=i]);
        let after = to_value(&after_model)?;
        let mut d = Vec::new();
        diffs(&before, &after, &mut Vec::new(), &mut d);
        let advice = report.get(i).map(|r| r.advice.clone()).unwrap_or_else(|| a.change.label());
        summary.push(format!("#   {}. {} — {advice}", i + 1, a.change.label()));
        for diff in d {
            set(&mut doc, &diff, &format!("diagnose: {} (was {})", a.change.label(), diff.old))?;
        }
        before = after;
    }
    let mut head = String::from("# Corrected by `platform diagnose --write-model` from the recordings\n");
    for r in recordings {
        head.push_str(&format!("#   {r}\n"));
    }
    if summary.is_empty() {
        head.push_str("# No change was accepted: this is the reference model unchanged.\n");
    } else {
        head.push_str("# Changes, in the order they were accepted:\n");
        for s in summary {
            head.push_str(&s);
            head.push('\n');
        }
    }
    head.push('\n');
    Ok(head + &doc.to_string())
}

/// Writes the new value at the diff's path, with `comment` above the key.
fn set(doc: &mut toml_edit::DocumentMut, d: &Diff, comment: &str) -> Result<()> {
    let (key, parents) = d.path.split_last().ok_or_else(|| anyhow!("empty path"))?;
    let mut table = doc.as_table_mut();
    for p in parents {
        table = table
            .entry(p)
            .or_insert_with(toml_edit::table)
            .as_table_mut()
            .ok_or_else(|| anyhow!("{}: not a table in the reference TOML", d.path.join(".")))?;
    }
    let value: toml_edit::Value =
        d.new.to_string().parse().map_err(|e| anyhow!("{}: cannot write {}: {e}", d.path.join("."), d.new))?;
    table.insert(key, toml_edit::Item::Value(value));
    if let Some(mut k) = table.key_mut(key) {
        let old = k.leaf_decor().prefix().and_then(|p| p.as_str()).unwrap_or("").to_string();
        k.leaf_decor_mut().set_prefix(format!("{old}# {comment}\n"));
    }
    Ok(())
}

/// [`corrected_toml`], checked: the text and the rig configuration it loads as (a corrected model
/// that does not validate is an error, never written or run).
pub fn corrected_model(
    reference_text: &str,
    reference: &ModelSpec,
    applied: &[Applied],
    report: &[AcceptedEffect],
    recordings: &[String],
) -> Result<(String, crate::sim::config::RigConfig)> {
    let text = corrected_toml(reference_text, reference, applied, report, recordings)?;
    let rig = crate::sim::config::RigConfig::parse(&text)
        .map_err(|e| anyhow!("the corrected model does not validate: {e}"))?;
    Ok((text, rig))
}

/// Writes the corrected model to `path`.
pub fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("{}: cannot write the corrected model", path.display()))
}
