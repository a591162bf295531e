//! Output files: crash-safe writes (through `gsl-io`, the one implementation), checked output
//! paths, and result files with checksums.

use anyhow::{Context, Result};
use std::path::Path;

/// [`gsl_io::write_atomic`], its error naming the file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    gsl_io::write_atomic(path, bytes).with_context(|| format!("cannot write {}", path.display()))
}

/// Every CSV table gsl writes (metrics.csv, table.csv, a features file's ids): csv + serde, one
/// row per record, the header from the record's field names (so the header and the rows are
/// one list, the struct's). Floats are written as `ryu` writes them (`1.0`, `1e-7`): they read
/// back exactly.
pub fn csv_bytes<T: serde::Serialize>(rows: &[T]) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for row in rows {
        w.serialize(row).expect("a CSV record of plain fields, written to memory");
    }
    w.into_inner().expect("writing to memory")
}

/// The header line of `T`'s table (with its newline), for a file that starts with no rows.
pub fn csv_header<T: serde::Serialize + Default>() -> String {
    let text = String::from_utf8(csv_bytes(&[T::default()])).expect("CSV of UTF-8 fields");
    text.lines().next().unwrap_or_default().to_string() + "\n"
}

/// One row of `T`'s table without the header (with its newline), to append to a file.
pub fn csv_row<T: serde::Serialize>(row: &T) -> String {
    let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(Vec::new());
    w.serialize(row).expect("a CSV record of plain fields, written to memory");
    String::from_utf8(w.into_inner().expect("writing to memory")).expect("CSV of UTF-8 fields")
}

/// Checks that a named output may be written: nothing there, or (with `force`) a regular file
/// to replace. A directory, a device, a FIFO or a link is never replaced.
pub fn check_output_file(path: &Path, force: bool) -> Result<()> {
    match std::fs::symlink_metadata(path) {
        Err(_) => Ok(()),
        Ok(m) if !m.file_type().is_file() => anyhow::bail!(
            "{}: exists and is not a regular file (a directory, device, FIFO or link); it is not replaced",
            path.display()
        ),
        Ok(_) if force => Ok(()),
        Ok(_) => anyhow::bail!("{}: exists; pass --force to replace it", path.display()),
    }
}

/// `path` with links resolved, for a path that may not exist yet: its deepest existing ancestor
/// canonicalised, the rest appended.
fn resolved(path: &Path) -> Option<std::path::PathBuf> {
    let abs = if path.is_absolute() { path.to_path_buf() } else { std::env::current_dir().ok()?.join(path) };
    let mut rest = Vec::new();
    let mut at = abs.as_path();
    loop {
        if let Ok(c) = std::fs::canonicalize(at) {
            return Some(rest.iter().rev().fold(c, |p, part| p.join(part)));
        }
        rest.push(at.file_name()?.to_owned());
        at = at.parent()?;
    }
}

/// Checks that `dir` may receive an output folder's contents: absent, empty, or (with `force`)
/// a directory to write into; never `source` or anything inside it.
pub fn check_output_dir(dir: &Path, force: bool, source: Option<&Path>) -> Result<()> {
    if let (Some(src), Some(d)) = (source, resolved(dir)) {
        if let Ok(s) = std::fs::canonicalize(src) {
            if d.starts_with(&s) {
                anyhow::bail!(
                    "{}: is (inside) the source folder {}; write somewhere else",
                    dir.display(),
                    src.display()
                );
            }
        }
    }
    match std::fs::symlink_metadata(dir) {
        Err(_) => Ok(()),
        Ok(m) if !m.is_dir() => anyhow::bail!("{}: exists and is not a directory", dir.display()),
        Ok(_) if force => Ok(()),
        Ok(_) => {
            let empty = std::fs::read_dir(dir)
                .with_context(|| format!("cannot read {}", dir.display()))?
                .next()
                .is_none();
            if empty {
                Ok(())
            } else {
                anyhow::bail!("{}: exists and is not empty; pass --force to write into it", dir.display())
            }
        }
    }
}

/// The first line inside a result file's outer braces: `"crc32": "<8 hex digits>",`, the CRC-32
/// of the file's text without that line. Written by [`write_json`], verified by [`read_json`].
const CHECKSUM_PREFIX: &str = "{\n  \"crc32\": \"";

/// Writes `value` (a JSON object) as pretty JSON with its checksum line, atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    write_atomic(path, json_with_checksum(value)?.as_bytes())
}

/// The text [`write_json`] writes.
pub fn json_with_checksum<T: serde::Serialize>(value: &T) -> Result<String> {
    let plain = serde_json::to_string_pretty(value)?;
    let Some(body) = plain.strip_prefix("{\n") else {
        anyhow::bail!("internal: a result file must hold a non-empty JSON object");
    };
    let crc = crc32fast::hash(plain.as_bytes());
    Ok(format!("{CHECKSUM_PREFIX}{crc:08x}\",\n{body}"))
}

/// Reads a JSON file written by [`write_json`]: its checksum must match and must be there (a
/// file changed by hand, damaged on disk, or stripped of its checksum line is an error naming
/// it).
pub fn read_json<T: for<'de> serde::Deserialize<'de>>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let plain = verified_json(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    serde_json::from_str(&plain).with_context(|| format!("{}: unreadable", path.display()))
}

/// `text` without its checksum line, once the checksum matches.
fn verified_json(text: &str) -> std::result::Result<std::borrow::Cow<'_, str>, String> {
    let Some(rest) = text.strip_prefix(CHECKSUM_PREFIX) else {
        return Err("has no checksum line (`\"crc32\": \"…\"` first): written by hand, damaged, or made by a gsl before checksums; remove the phase's DONE file to redo it".into());
    };
    let (hex, body) = rest
        .split_once("\",\n")
        .filter(|(hex, _)| hex.len() == 8)
        .ok_or("damaged (its checksum line is malformed)")?;
    let want = u32::from_str_radix(hex, 16).map_err(|_| "damaged (its checksum is not hexadecimal)")?;
    let plain = format!("{{\n{body}");
    let got = crc32fast::hash(plain.as_bytes());
    if got != want {
        return Err(format!(
            "checksum mismatch (file says {want:08x}, content gives {got:08x}): changed by hand or damaged; remove the phase's DONE file to redo it"
        ));
    }
    Ok(plain.into())
}

#[cfg(test)]
mod checksum_tests {
    use super::*;

    #[derive(serde::Serialize, serde::Deserialize, PartialEq, Debug)]
    struct Row {
        id: String,
        rate: f64,
    }

    #[test]
    fn round_trip_and_detects_one_changed_byte() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("r.json");
        let row = Row { id: "faucet-0001".into(), rate: 0.25 };
        write_json(&path, &row).unwrap();
        assert_eq!(read_json::<Row>(&path).unwrap(), row);
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("{\n  \"crc32\": \""), "{text}");
        // A digit edited: still valid JSON, a different value, caught.
        std::fs::write(&path, text.replace("0.25", "0.75")).unwrap();
        let err = read_json::<Row>(&path).unwrap_err().to_string();
        assert!(err.contains("r.json") && err.contains("checksum mismatch"), "{err}");
        // A malformed checksum line.
        std::fs::write(&path, text.replacen("\"crc32\": \"", "\"crc32\": \"zz", 1)).unwrap();
        assert!(read_json::<Row>(&path).unwrap_err().to_string().contains("damaged"));
    }

    #[test]
    fn a_file_without_its_checksum_line_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("old.json");
        std::fs::write(&path, "{\n  \"id\": \"a\",\n  \"rate\": 1.0\n}").unwrap();
        let err = read_json::<Row>(&path).unwrap_err().to_string();
        assert!(err.contains("old.json") && err.contains("no checksum"), "{err}");
        // A misspelt key is no checksum either.
        write_json(&path, &Row { id: "a".into(), rate: 1.0 }).unwrap();
        let text = std::fs::read_to_string(&path).unwrap().replacen("crc32", "crc23", 1);
        std::fs::write(&path, text).unwrap();
        assert!(read_json::<Row>(&path).unwrap_err().to_string().contains("no checksum"));
    }

    #[test]
    fn arrays_are_refused_as_result_files() {
        assert!(json_with_checksum(&vec![1, 2]).is_err());
    }
}
