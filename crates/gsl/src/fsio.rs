//! Crash-safe file output: write to a temporary file beside the target, then rename, so a kill
//! at any moment leaves either the old file or the new one, never half of one.

use anyhow::{Context, Result};
use std::io::Write;
use std::path::Path;

pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut tmp = tempfile::Builder::new()
        .prefix(".gsl-")
        .suffix(".tmp")
        .tempfile_in(dir)
        .with_context(|| format!("cannot create a temporary file in {}", dir.display()))?;
    // tempfile creates 0600; an output file gets the ordinary 0644.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        tmp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(0o644))
            .with_context(|| format!("cannot set the permissions of {}", path.display()))?;
    }
    tmp.write_all(bytes).with_context(|| format!("cannot write {}", path.display()))?;
    tmp.as_file().sync_all().with_context(|| format!("cannot sync {}", path.display()))?;
    tmp.persist(path).with_context(|| format!("cannot rename the temporary file to {}", path.display()))?;
    Ok(())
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
