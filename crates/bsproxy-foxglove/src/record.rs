//! The MCAP recording: every channel (schemas included) to a file, in chunks small enough that a
//! file a crash cut short is readable up to its last chunk, closed cleanly (summary and index)
//! at the end. With rotation the next file opens before the last closes, so no message falls
//! between two files (one may be in both).

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use foxglove::{Context, FoxgloveError, McapWriteOptions, McapWriter, McapWriterHandle};

use crate::config::Recording;

/// A chunk per this many bytes: at the KHR-2's four streams (about 40 KB/s) a crash loses well
/// under a second.
const CHUNK_BYTES: u64 = 16 * 1024;

type Handle = McapWriterHandle<BufWriter<File>>;

/// The file being written, and what rotates it.
pub struct Recorder {
    context: Arc<Context>,
    recording: Recording,
    handle: Option<Handle>,
    path: PathBuf,
    opened: Instant,
    files: u32,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("path", &self.path)
            .finish()
    }
}

/// `run.mcap` as the `n`th file of a rotation: `run-0001.mcap`.
fn numbered(path: &Path, n: u32) -> PathBuf {
    let stem = path
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let ext = path
        .extension()
        .map_or_else(|| "mcap".into(), |e| e.to_string_lossy().into_owned());
    path.with_file_name(format!("{stem}-{n:04}.{ext}"))
}

fn open(context: &Arc<Context>, path: &Path) -> Result<Handle, FoxgloveError> {
    let options = McapWriteOptions::default().chunk_size(Some(CHUNK_BYTES));
    McapWriter::with_options(options)
        .context(context)
        .create_new_buffered_file(path)
}

impl Recorder {
    /// Starts recording `context`'s channels as `recording` says.
    pub fn start(context: &Arc<Context>, recording: Recording) -> Result<Recorder, FoxgloveError> {
        let rotating = recording.max_bytes.is_some() || recording.max_duration.is_some();
        let path = if rotating {
            numbered(&recording.path, 1)
        } else {
            recording.path.clone()
        };
        let handle = open(context, &path)?;
        tracing::info!("recording to {}", path.display());
        Ok(Recorder {
            context: Arc::clone(context),
            recording,
            handle: Some(handle),
            path,
            opened: Instant::now(),
            files: 1,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Starts the next file if this one is past its size or age.
    pub fn rotate_if_due(&mut self) -> Result<bool, FoxgloveError> {
        let size = std::fs::metadata(&self.path).map_or(0, |m| m.len());
        let full = self.recording.max_bytes.is_some_and(|max| size >= max);
        let old = self
            .recording
            .max_duration
            .is_some_and(|max| self.opened.elapsed() >= max);
        if !(full || old) {
            return Ok(false);
        }
        self.files += 1;
        let path = numbered(&self.recording.path, self.files);
        let next = open(&self.context, &path)?;
        if let Some(done) = self.handle.replace(next) {
            done.close()?;
        }
        tracing::info!(
            "recording to {} (closed {})",
            path.display(),
            self.path.display()
        );
        self.path = path;
        self.opened = Instant::now();
        Ok(true)
    }

    /// Closes the file: its summary and index written.
    pub fn close(mut self) -> Result<PathBuf, FoxgloveError> {
        if let Some(handle) = self.handle.take() {
            handle.close()?;
        }
        Ok(self.path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotated_files_are_numbered() {
        assert_eq!(
            numbered(Path::new("/tmp/run.mcap"), 2),
            PathBuf::from("/tmp/run-0002.mcap")
        );
        assert_eq!(
            numbered(Path::new("run"), 12),
            PathBuf::from("run-0012.mcap")
        );
    }
}
