//! Output files that are either complete or absent: written beside the target under a
//! temporary name and renamed into place only when finished.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The temporary files being written now, so that a signal can remove them
/// ([`remove_partial_files`]) before the process ends.
static PARTIAL: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn partial_files() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    PARTIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn forget(files: &mut Vec<PathBuf>, temp: &Path) {
    files.retain(|p| p != temp);
}

/// Remove every output being written (for a process about to end on a signal): what is not
/// complete is not left behind. Outputs committed before stay.
pub fn remove_partial_files() {
    for temp in partial_files().drain(..) {
        let _ = std::fs::remove_file(temp);
    }
}

/// A file being written; [`AtomicFile::commit`] puts it in place, dropping it removes it.
pub struct AtomicFile {
    target: PathBuf,
    temp: PathBuf,
    writer: Option<BufWriter<File>>,
}

impl AtomicFile {
    pub fn create(target: &Path) -> std::io::Result<Self> {
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let temp = target.with_file_name(format!(".{name}.partial-{}", std::process::id()));
        let mut files = partial_files();
        let file = File::create(&temp)?;
        files.push(temp.clone());
        drop(files);
        Ok(Self {
            target: target.to_path_buf(),
            temp,
            writer: Some(BufWriter::with_capacity(1 << 16, file)),
        })
    }

    pub fn writer(&mut self) -> &mut BufWriter<File> {
        self.writer.as_mut().expect("not committed yet")
    }

    /// Flush, sync and rename into place.
    pub fn commit(mut self) -> std::io::Result<()> {
        let writer = self.writer.take().expect("commit once");
        let renamed = writer
            .into_inner()
            .map_err(|e| e.into_error())
            .and_then(|file| file.sync_all())
            .and_then(|()| {
                // Under the lock: a signal removes the temporary file or sees it renamed.
                let mut files = partial_files();
                let renamed = std::fs::rename(&self.temp, &self.target);
                forget(&mut files, &self.temp);
                renamed
            });
        if renamed.is_err() {
            let mut files = partial_files();
            let _ = std::fs::remove_file(&self.temp);
            forget(&mut files, &self.temp);
        }
        renamed
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.writer.is_some() {
            let mut files = partial_files();
            let _ = std::fs::remove_file(&self.temp);
            forget(&mut files, &self.temp);
        }
    }
}

/// Write a whole file at once, atomically.
pub fn write_file(target: &Path, contents: &[u8]) -> std::io::Result<()> {
    let mut file = AtomicFile::create(target)?;
    file.writer().write_all(contents)?;
    file.commit()
}
