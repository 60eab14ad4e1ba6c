//! Files that are either whole or absent: every output goes to a temporary name beside its target and is
//! renamed into place, so a crash or a kill never leaves a truncated result; JSONL files are appended one
//! whole line at a time and read back without a partial last line.

use crate::error::{CliError, Result};
use std::io::Write;
use std::path::Path;

/// The temporary name [`write_atomic`] writes `name` under before renaming it.
fn temporary_name(name: &str) -> String {
    format!(".{name}.tmp-{}", std::process::id())
}

/// Removes the temporaries a killed process left in `dir` (names `.X.tmp-PID`): a process resuming in `dir`
/// is its only writer. Errors are ignored; a leftover temporary is only clutter.
pub fn remove_temporaries(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let name = e.file_name();
        let n = name.to_string_lossy();
        if n.starts_with('.') && n.contains(".tmp-") && e.file_type().is_ok_and(|t| t.is_file()) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Test hook: with `DECOHERE_CRASH_IN_WRITE=N` the process aborts in the middle of its N-th atomic write,
/// after half the bytes reached the temporary file, as a kill at that moment would (the resume tests use it to
/// hit a write deterministically).
fn crash_in_write(f: &mut std::fs::File, bytes: &[u8]) {
    static WRITES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    static AT: std::sync::OnceLock<Option<usize>> = std::sync::OnceLock::new();
    let Some(at) = *AT.get_or_init(|| std::env::var("DECOHERE_CRASH_IN_WRITE").ok().and_then(|v| v.parse().ok()))
    else {
        return;
    };
    if WRITES.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1 == at {
        let _ = f.write_all(&bytes[..bytes.len() / 2]);
        let _ = f.sync_all();
        std::process::abort();
    }
}

/// Writes `bytes` to `path` atomically (temporary file in the same directory, fsync, rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| CliError(format!("cannot create directory {}: {e}", dir.display())))?;
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("out");
    let tmp = dir.join(temporary_name(name));
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        crash_in_write(&mut f, bytes);
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(CliError(format!("cannot write {}: {e}", path.display())));
    }
    Ok(())
}

/// Reads a whole text file, naming it in the error.
pub fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| CliError(format!("cannot read {}: {e}", path.display())))
}

/// Reads the whole lines of a JSONL file, dropping (and cutting off) a trailing partial line a kill left.
pub fn read_jsonl<T: for<'de> serde::Deserialize<'de>>(path: &Path, repair: bool) -> Result<Vec<T>> {
    let Ok(text) = std::fs::read_to_string(path) else { return Ok(vec![]) };
    let complete = match text.rfind('\n') {
        Some(i) => &text[..=i],
        None => "",
    };
    if repair && complete.len() != text.len() {
        let f = std::fs::OpenOptions::new().write(true).open(path)?;
        f.set_len(complete.len() as u64)?;
        f.sync_all()?;
    }
    complete
        .lines()
        .filter(|l| !l.trim().is_empty())
        .enumerate()
        .map(|(i, l)| serde_json::from_str(l).map_err(|e| CliError(format!("{} line {}: {e}", path.display(), i + 1))))
        .collect()
}

/// Appends one line and syncs it to disk (one `write` of the whole line, so a kill leaves at most a partial
/// last line, which [`read_jsonl`] drops).
pub fn append_line(path: &Path, line: &str) -> Result<()> {
    let mut f = std::fs::OpenOptions::new().create(true).append(true).open(path)?;
    let mut buf = line.as_bytes().to_vec();
    buf.push(b'\n');
    f.write_all(&buf)?;
    f.sync_data()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_whole_files_and_leaves_no_temporaries() {
        let dir = std::env::temp_dir().join(format!("decohere-io-{}", std::process::id()));
        let p = dir.join("sub/x.txt");
        write_atomic(&p, b"hello").unwrap();
        write_atomic(&p, b"again").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "again");
        let names: Vec<_> = std::fs::read_dir(dir.join("sub")).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names.len(), 1);
        std::fs::remove_dir_all(dir).unwrap();
    }
}
