//! Write-then-rename, so readers (ParaView, a resumed run) never see a
//! half-written file under the final name.

use std::fs::{self, File};
use std::io::{self, BufWriter};
use std::path::{Path, PathBuf};

/// Large enough that a frame of ~100k particles is written in a few syscalls.
const BUF_CAPACITY: usize = 1 << 20;

/// The temporary sibling of `path`: same directory (so `rename` stays on one
/// file system and is atomic), file name with `.tmp` appended.
pub(crate) fn tmp_path(path: &Path) -> io::Result<PathBuf> {
    let name = path.file_name().ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{} has no file name", path.display()),
        )
    })?;
    let mut tmp = name.to_os_string();
    tmp.push(".tmp");
    Ok(path.with_file_name(tmp))
}

/// Runs `write` on a buffered temporary file, then renames it to `path`.
/// On any error the temporary file is removed and `path` is left untouched.
pub(crate) fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>,
) -> io::Result<()> {
    let tmp = tmp_path(path)?;
    let result = File::create(&tmp).and_then(|file| {
        let mut w = BufWriter::with_capacity(BUF_CAPACITY, file);
        write(&mut w)?;
        // `into_inner` flushes and reports the flush error, unlike drop.
        w.into_inner().map_err(io::IntoInnerError::into_error)?;
        fs::rename(&tmp, path)
    });
    if result.is_err() {
        // Best effort: the original error is the one worth reporting.
        let _ = fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::scratch_dir;
    use std::io::Write;

    #[test]
    fn tmp_path_is_a_sibling() {
        assert_eq!(
            tmp_path(Path::new("a/b/c.vtp")).unwrap(),
            Path::new("a/b/c.vtp.tmp")
        );
        assert!(tmp_path(Path::new("/")).is_err());
    }

    #[test]
    fn failed_write_keeps_old_file_and_removes_tmp() {
        let dir = scratch_dir("atomic_fail");
        let path = dir.join("f.txt");
        write_atomic(&path, |w| w.write_all(b"old")).unwrap();
        let err = write_atomic(&path, |w| {
            w.write_all(b"partial")?;
            Err(io::Error::other("boom"))
        })
        .unwrap_err();
        assert_eq!(err.to_string(), "boom");
        assert_eq!(fs::read(&path).unwrap(), b"old");
        assert!(!tmp_path(&path).unwrap().exists());
    }

    #[test]
    fn success_replaces_file_and_leaves_no_tmp() {
        let dir = scratch_dir("atomic_ok");
        let path = dir.join("f.txt");
        write_atomic(&path, |w| w.write_all(b"old")).unwrap();
        write_atomic(&path, |w| w.write_all(b"new")).unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"new");
        assert!(!tmp_path(&path).unwrap().exists());
    }
}
