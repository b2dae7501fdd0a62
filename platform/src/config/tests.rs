use super::*;
use serde::Deserialize;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Demo {
    #[allow(dead_code)] // read by serde only: the test is about the errors
    gain: f64,
}

fn parse(text: &str) -> Result<Demo, ConfigError> {
    let d: Demo = parse_toml(text)?;
    check::positive("gain", d.gain)?;
    Ok(d)
}

#[test]
fn errors_name_the_file_the_line_and_the_key() {
    let e = parse("gain = 1.0\nbogus = 2\n").unwrap_err().to_string();
    assert!(e.contains("line 2") && e.contains("bogus"), "{e}");
    assert!(!e.ends_with('\n'));
    let e = parse("gain = -1.0\n").unwrap_err().to_string();
    assert_eq!(e, "gain must be a positive number, got -1");
    let dir = std::env::temp_dir().join(format!("iacs-config-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("demo.toml");
    std::fs::write(&p, "gain = 0.0\n").unwrap();
    let e = load_toml(&p, parse).unwrap_err().to_string();
    assert_eq!(e, format!("{}: gain must be a positive number, got 0", p.display()));
    let missing = dir.join("missing.toml");
    let e = load_toml(&missing, parse).unwrap_err();
    assert_eq!(e.to_string(), format!("{}: cannot read", missing.display()));
    assert!(std::error::Error::source(&e).is_some(), "the I/O error is the source");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn checks_name_key_and_value() {
    assert!(check::finite("k", f64::NAN).unwrap_err().to_string().contains("k must be a finite number"));
    assert!(check::non_negative("k", 0.0).is_ok());
    assert_eq!(
        check::all_finite("v", &[1.0, f64::INFINITY]).unwrap_err().to_string(),
        "v[1] must be a finite number, got inf"
    );
    assert!(check::all_positive(&[("a", 1.0), ("b", 0.0)]).unwrap_err().to_string().starts_with("b "));
    assert!(check::scale_factor_errors("s", &[0.1, -1.0]).is_err());
    assert!(check::unit_vector("u", &[1.0, 1e-4, 0.0], 1e-3).is_ok());
    assert!(check::unit_vector("u", &[1.0, 1e-2, 0.0], 1e-6).is_err());
}

#[test]
fn extends_merges_a_base_and_names_what_is_wrong() {
    let dir = std::env::temp_dir().join(format!("iacs-config-extends-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let builtin = "[a]\nx = 1.0\ny = [1.0, 2.0]\n[b]\nz = 3.0\n";
    let merged = resolve_extends("extends = \"nominal\"\n[a]\ny = [5.0]\n", &dir, builtin).unwrap();
    let t: toml::Table = toml::from_str(&merged).unwrap();
    println!("merged: {t:?}");
    assert_eq!(t["a"]["x"].as_float(), Some(1.0), "a key the file leaves out comes from the base");
    assert_eq!(t["a"]["y"].as_array().map(|a| a.len()), Some(1), "an array replaces the base's whole");
    assert_eq!(t["b"]["z"].as_float(), Some(3.0));
    assert!(!t.contains_key("extends"));
    // A file base, relative to the file, extending the built-in one in turn.
    std::fs::write(dir.join("base.toml"), "extends = \"nominal\"\n[b]\nz = 4.0\n").unwrap();
    let merged = resolve_extends("extends = \"base.toml\"\n", &dir, builtin).unwrap();
    let t: toml::Table = toml::from_str(&merged).unwrap();
    assert_eq!((t["a"]["x"].as_float(), t["b"]["z"].as_float()), (Some(1.0), Some(4.0)));
    // Without `extends` the text is the file's own.
    assert_eq!(resolve_extends("[a]\nx = 2.0\n", &dir, builtin).unwrap(), "[a]\nx = 2.0\n");
    let e = resolve_extends("extends = 3\n", &dir, builtin).unwrap_err().to_string();
    println!("{e}");
    assert!(e.contains("extends must be a string"), "{e}");
    let e = resolve_extends("extends = \"missing.toml\"\n", &dir, builtin).unwrap_err().to_string();
    println!("{e}");
    assert!(e.contains("missing.toml") && e.contains("cannot read"), "{e}");
    std::fs::write(dir.join("loop.toml"), "extends = \"loop.toml\"\n").unwrap();
    let e = resolve_extends("extends = \"loop.toml\"\n", &dir, builtin).unwrap_err().to_string();
    println!("{e}");
    assert!(e.contains("deep"), "{e}");
    std::fs::write(dir.join("bad.toml"), "extends = \"nominal\"\n[a\n").unwrap();
    let e = resolve_extends("extends = \"bad.toml\"\n", &dir, builtin).unwrap_err().to_string();
    println!("{e}");
    assert!(e.contains("bad.toml"), "the error names the base file: {e}");
    let _ = std::fs::remove_dir_all(&dir);
}
