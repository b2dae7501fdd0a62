//! Operator tokens: read from a file or the environment, or generated on first start; compared
//! in constant time.

use anyhow::{Context, Result, bail};
use rand::RngCore;
use std::path::Path;

/// The environment variable that may hold the operator token.
pub const TOKEN_ENV: &str = "IACS_OPERATOR_TOKEN";

/// Where the token came from (said once at start-up).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TokenSource {
    File,
    Environment,
    /// Generated now; written to the token file when one was named.
    Generated,
}

/// A fresh token: 32 random bytes from the OS-seeded CSPRNG, as hex.
pub fn generate() -> String {
    let mut b = [0u8; 32];
    rand::rng().fill_bytes(&mut b);
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// The operator token: `token_file` if it exists, else the environment, else a fresh one (written
/// to `token_file` when given, readable by the owner only).
pub fn load(token_file: Option<&Path>) -> Result<(String, TokenSource)> {
    if let Some(p) = token_file
        && p.exists()
    {
        let t = std::fs::read_to_string(p).with_context(|| format!("{}: cannot read the token file", p.display()))?;
        let t = t.trim().to_string();
        if t.len() < 16 {
            bail!("{}: the operator token must be at least 16 characters", p.display());
        }
        return Ok((t, TokenSource::File));
    }
    if let Ok(t) = std::env::var(TOKEN_ENV) {
        let t = t.trim().to_string();
        if t.len() < 16 {
            bail!("{TOKEN_ENV}: the operator token must be at least 16 characters");
        }
        return Ok((t, TokenSource::Environment));
    }
    let t = generate();
    if let Some(p) = token_file {
        write_private(p, &t).with_context(|| format!("{}: cannot write the new token", p.display()))?;
    }
    Ok((t, TokenSource::Generated))
}

fn write_private(p: &Path, t: &str) -> std::io::Result<()> {
    use std::io::Write;
    let mut o = std::fs::OpenOptions::new();
    o.write(true).create_new(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        o.mode(0o600);
    }
    let mut f = o.open(p)?;
    writeln!(f, "{t}")
}

/// Equal-length comparison whose time does not depend on where the strings differ.
pub fn constant_time_eq(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    let mut diff = (a.len() ^ b.len()) as u64;
    for i in 0..a.len().max(b.len()) {
        let x = a.get(i).copied().unwrap_or(0);
        let y = b.get(i).copied().unwrap_or(0);
        diff |= u64::from(x ^ y);
    }
    diff == 0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_compare_and_generate() {
        let t = generate();
        println!("generated token of {} hex characters", t.len());
        assert_eq!(t.len(), 64);
        assert_ne!(t, generate());
        assert!(constant_time_eq(&t, &t.clone()));
        assert!(!constant_time_eq(&t, &t[..63]));
        assert!(!constant_time_eq("abcdefghijklmnop", "abcdefghijklmnoq"));
        assert!(!constant_time_eq("", "x"));
    }

    #[test]
    fn a_missing_token_file_gets_a_fresh_private_token() {
        let p = std::env::temp_dir().join(format!("iacs-token-{}", std::process::id()));
        let _ = std::fs::remove_file(&p);
        let (t, src) = load(Some(&p)).expect("generated");
        assert_eq!(src, TokenSource::Generated);
        let (t2, src2) = load(Some(&p)).expect("read back");
        assert_eq!((t2, src2), (t, TokenSource::File));
        std::fs::write(&p, "short\n").expect("write");
        let e = load(Some(&p)).expect_err("too short");
        println!("{e:#}");
        assert!(format!("{e:#}").contains("at least 16"));
        let _ = std::fs::remove_file(&p);
    }
}
