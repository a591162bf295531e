//! Crash-safe file output, the one implementation every gsl crate writes through: the bytes go
//! to a temporary file beside the target (a name no other process or thread uses), which is
//! synced, renamed over the target, and the folder synced, so a kill or a power cut at any
//! moment leaves either the old file or the new one, never half of one. Files get the ordinary
//! 0644 (tempfile creates 0600).

use std::io::Write;
use std::path::Path;

fn parent(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// The rename is durable once the folder's entry is on disk (on systems where a folder can be
/// synced; elsewhere a no-op).
fn sync_dir(dir: &Path) -> std::io::Result<()> {
    #[cfg(unix)]
    std::fs::File::open(dir)?.sync_all()?;
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}

/// Writes `bytes` to `path` atomically and durably.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = parent(path);
    let mut tmp = tempfile::Builder::new().prefix(".gsl-").suffix(".tmp").tempfile_in(dir)?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        tmp.as_file().set_permissions(std::fs::Permissions::from_mode(0o644))?;
    }
    tmp.write_all(bytes)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    sync_dir(dir)
}

/// Moves a finished temporary file (one a library wrote by path, such as a plot) over `path`,
/// durably: synced, renamed, its folder synced.
pub fn persist(tmp: &Path, path: &Path) -> std::io::Result<()> {
    std::fs::File::open(tmp)?.sync_all()?;
    std::fs::rename(tmp, path)?;
    sync_dir(parent(path))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_whole_files_and_leaves_no_temporary_behind() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.bin");
        write_atomic(&path, b"first").unwrap();
        write_atomic(&path, b"second, longer").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second, longer");
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names.len(), 1, "{names:?}");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            assert_eq!(std::fs::metadata(&path).unwrap().permissions().mode() & 0o777, 0o644);
        }
        let tmp = dir.path().join("t.tmp");
        std::fs::write(&tmp, b"plot").unwrap();
        persist(&tmp, &path).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"plot");
        assert!(!tmp.exists());
    }

    #[test]
    fn a_missing_folder_is_an_error_not_a_panic() {
        assert!(write_atomic(Path::new("/nonexistent-gsl-dir/x"), b"x").is_err());
    }
}
