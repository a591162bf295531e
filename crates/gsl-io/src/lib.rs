//! Crash-safe file output, the one implementation every gsl crate writes through: the bytes go
//! to a temporary file beside the target (a name no other process or thread uses), which is
//! synced, renamed over the target, and the folder synced, so a kill or a power cut at any
//! moment leaves either the old file or the new one, never half of one. Files get the ordinary
//! 0644 (tempfile creates 0600).
//!
//! And the one way a gsl crate reads a file a user named ([`read_capped`]): only a regular
//! file, opened without blocking (a FIFO does not hang it), and never more than a cap chosen
//! per kind of file (a link to `/dev/zero` does not fill memory).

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

/// The names of [`write_atomic`]'s temporaries: `.gsl-<random>.tmp`.
const TMP_PREFIX: &str = ".gsl-";
const TMP_SUFFIX: &str = ".tmp";

/// Whether `name` is one of [`write_atomic`]'s temporaries (a kill mid-write leaves one behind).
pub fn is_temporary(name: &std::ffi::OsStr) -> bool {
    name.to_str().is_some_and(|n| n.starts_with(TMP_PREFIX) && n.ends_with(TMP_SUFFIX))
}

/// Writes `bytes` to `path` atomically and durably.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = parent(path);
    let mut tmp = tempfile::Builder::new().prefix(TMP_PREFIX).suffix(TMP_SUFFIX).tempfile_in(dir)?;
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

/// Makes `base/rel` a folder (each missing part created), refusing to go through a link or a
/// non-folder on the way: what an output folder's writer calls before writing under it, so a
/// link planted inside `--out` (`OUT/faucet-0000 -> /elsewhere`) is an error, never a way out.
/// `base` itself is the caller's (checked by it); `rel` must be relative, without `..`.
pub fn real_dir_under(base: &Path, rel: &Path) -> std::io::Result<std::path::PathBuf> {
    use std::io::{Error, ErrorKind};
    let mut at = base.to_path_buf();
    for part in rel.components() {
        let std::path::Component::Normal(name) = part else {
            return Err(Error::new(
                ErrorKind::InvalidInput,
                format!("{}: not a plain relative path", rel.display()),
            ));
        };
        at.push(name);
        match std::fs::symlink_metadata(&at) {
            Ok(m) if m.file_type().is_dir() => {}
            Ok(_) => {
                return Err(Error::new(
                    ErrorKind::AlreadyExists,
                    format!(
                        "{}: a link or a file, not a folder: nothing is written through it",
                        at.display()
                    ),
                ))
            }
            Err(e) if e.kind() == ErrorKind::NotFound => match std::fs::create_dir(&at) {
                Ok(()) => {}
                // Made by someone else meanwhile: fine if it is a real folder.
                Err(e)
                    if e.kind() == ErrorKind::AlreadyExists && std::fs::symlink_metadata(&at)?.is_dir() => {}
                Err(e) => return Err(e),
            },
            Err(e) => return Err(e),
        }
    }
    Ok(at)
}

/// Why [`read_capped`] refused a file (the caller names the file).
#[derive(Debug)]
pub enum ReadError {
    Io(std::io::Error),
    /// A FIFO, a device, a socket or a folder.
    NotRegular,
    /// Larger than the cap for its kind.
    TooLarge {
        cap: u64,
    },
}

impl std::fmt::Display for ReadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ReadError::Io(e) => write!(f, "cannot read: {e}"),
            ReadError::NotRegular => write!(f, "not a regular file (a FIFO, device, socket or folder)"),
            ReadError::TooLarge { cap } => {
                write!(f, "larger than the {} allowed for this kind of file", human(*cap))
            }
        }
    }
}

impl std::error::Error for ReadError {}

fn human(bytes: u64) -> String {
    match bytes {
        b if b >= 1 << 30 && b % (1 << 30) == 0 => format!("{} GiB", b >> 30),
        b if b >= 1 << 20 && b % (1 << 20) == 0 => format!("{} MiB", b >> 20),
        b if b >= 1 << 10 && b % (1 << 10) == 0 => format!("{} KiB", b >> 10),
        b => format!("{b} bytes"),
    }
}

/// The bytes of `path`, which must be a regular file of at most `cap` bytes. Opened
/// non-blocking, so a FIFO is refused instead of waited on; read through a limit, so a file
/// that grows or lies about its size (`/proc`, a device behind a link) stops at the cap.
pub fn read_capped(path: &Path, cap: u64) -> Result<Vec<u8>, ReadError> {
    use std::io::Read;
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::custom_flags(&mut options, libc::O_NONBLOCK);
    let file = options.open(path).map_err(ReadError::Io)?;
    let meta = file.metadata().map_err(ReadError::Io)?;
    if !meta.is_file() {
        return Err(ReadError::NotRegular);
    }
    if meta.len() > cap {
        return Err(ReadError::TooLarge { cap });
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(cap + 1).read_to_end(&mut bytes).map_err(ReadError::Io)?;
    if bytes.len() as u64 > cap {
        return Err(ReadError::TooLarge { cap });
    }
    Ok(bytes)
}

/// [`read_capped`] for a UTF-8 text file.
pub fn read_text_capped(path: &Path, cap: u64) -> Result<String, ReadError> {
    String::from_utf8(read_capped(path, cap)?).map_err(|e| {
        ReadError::Io(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        ))
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn folders_under_an_output_never_go_through_a_link() {
        let dir = tempfile::tempdir().unwrap();
        let (out, victim) = (dir.path().join("out"), dir.path().join("victim"));
        std::fs::create_dir_all(&out).unwrap();
        std::fs::create_dir_all(&victim).unwrap();
        assert_eq!(real_dir_under(&out, Path::new("a/b")).unwrap(), out.join("a/b"));
        assert!(out.join("a/b").is_dir());
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(&victim, out.join("faucet-0000")).unwrap();
            let e = real_dir_under(&out, Path::new("faucet-0000/textured_objs")).unwrap_err();
            assert!(e.to_string().contains("a link"), "{e}");
            assert_eq!(std::fs::read_dir(&victim).unwrap().count(), 0, "written through the link");
        }
        assert!(real_dir_under(&out, Path::new("../x")).is_err());
    }

    #[test]
    fn reads_refuse_fifos_folders_and_files_over_the_cap() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("a.toml");
        std::fs::write(&file, b"x = 1\n").unwrap();
        assert_eq!(read_capped(&file, 6).unwrap(), b"x = 1\n");
        assert!(matches!(read_capped(&file, 5), Err(ReadError::TooLarge { cap: 5 })));
        assert!(matches!(read_capped(dir.path(), 100), Err(ReadError::NotRegular)));
        #[cfg(unix)]
        {
            let fifo = dir.path().join("fifo");
            let c = std::ffi::CString::new(fifo.as_os_str().as_encoded_bytes()).unwrap();
            assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
            // Returns at once (no writer ever comes).
            assert!(matches!(read_capped(&fifo, 100), Err(ReadError::NotRegular)));
            // A link to an endless device: refused as what it leads to.
            let zero = dir.path().join("zero");
            std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
            assert!(matches!(read_capped(&zero, 100), Err(ReadError::NotRegular)));
        }
        let err = read_text_capped(&file, 2).unwrap_err().to_string();
        assert!(err.contains("2 bytes"), "{err}");
    }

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
