//! Files that appear whole or not at all: written under a temporary name in the same folder,
//! then renamed over the final one (a rename within one file system is atomic), so a reader,
//! or a run killed midway, never sees half a file. The temporary file is removed when writing
//! fails.

use anyhow::Context;
use std::fs;
use std::path::Path;

/// Writes `contents` to `path` through `<path minus extension>.tmp` and a rename.
pub fn write_atomic(path: &Path, contents: impl AsRef<[u8]>) -> anyhow::Result<()> {
    let tmp = path.with_extension("tmp");
    create_atomic(path, &tmp, |tmp| {
        fs::write(tmp, contents).with_context(|| format!("cannot write {}", tmp.display()))
    })
}

/// Lets `write` make the file at `tmp`, then renames it to `path`; for writers that pick the
/// format by the file name (plotters: `tmp` keeps the extension).
pub fn create_atomic(
    path: &Path,
    tmp: &Path,
    write: impl FnOnce(&Path) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let done = write(tmp).and_then(|()| {
        fs::rename(tmp, path).with_context(|| format!("cannot write {}", path.display()))
    });
    if done.is_err() {
        let _ = fs::remove_file(tmp);
    }
    done
}
