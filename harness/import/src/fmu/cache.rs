//! Extracted FMUs cached by the SHA-256 of the archive, so a run does not inflate the same
//! binary again. Each entry is a folder `<hash>/` holding the extracted files and `manifest.toml`
//! (every folder and file with its size and CRC-32).
//!
//! Safe against concurrent processes and crashes: an entry is extracted into a private `.tmp-*`
//! folder of the cache and renamed into place in one step, so a half-written entry never has
//! its final name; the loser of a race drops its copy and uses the winner's. The cache is never
//! handed to an FMU: every open copies the entry into its own private folder, checking each
//! file's size and CRC-32 against the manifest on the way, so an entry that was damaged after
//! the fact is detected, removed and extracted again, and an FMU that writes into its resources
//! cannot change what the next run gets.

use std::fs;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use sha2::{Digest, Sha256};

use super::extract::{Manifest, unsafe_entry_reason};

const MANIFEST: &str = "manifest.toml";
/// Changes whenever the layout or the choice of extracted entries changes.
const FORMAT: u32 = 1;
/// Leftovers of crashed extractions older than this are removed.
const STALE: Duration = Duration::from_secs(3600);

#[derive(serde::Serialize, serde::Deserialize)]
struct ManifestFile {
    format: u32,
    #[serde(flatten)]
    manifest: Manifest,
}

/// The SHA-256 of everything `r` yields, in lower-case hex.
pub(crate) fn content_hash(r: &mut impl Read) -> std::io::Result<String> {
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 256 * 1024];
    loop {
        let n = r.read(&mut buf)?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// The default cache folder: `$FMI2_IMPORT_CACHE` if set (`off` or empty: no cache), else
/// `$XDG_CACHE_HOME/fmi2-import`, else `$HOME/.cache/fmi2-import`.
pub fn default_dir() -> Option<PathBuf> {
    match std::env::var_os("FMI2_IMPORT_CACHE") {
        Some(v) if v.is_empty() || v == "off" => return None,
        Some(v) => return Some(PathBuf::from(v)),
        None => {}
    }
    let base = std::env::var_os("XDG_CACHE_HOME")
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
        .or_else(|| {
            std::env::var_os("HOME")
                .filter(|v| !v.is_empty())
                .map(|h| PathBuf::from(h).join(".cache"))
        })?;
    Some(base.join("fmi2-import"))
}

/// Why the cache could not serve an FMU (the caller then extracts without it).
#[derive(Debug)]
pub(crate) enum Miss {
    /// The entry is absent or was found damaged (and removed).
    Absent,
    /// The cache folder cannot be used: says why.
    Unusable(String),
}

impl std::fmt::Display for Miss {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Miss::Absent => f.write_str("the entry did not verify"),
            Miss::Unusable(why) => f.write_str(why),
        }
    }
}

fn entry_dir(cache: &Path, hash: &str) -> PathBuf {
    cache.join(hash)
}

fn read_manifest(dir: &Path) -> Option<Manifest> {
    let text = fs::read_to_string(dir.join(MANIFEST)).ok()?;
    let m: ManifestFile = toml::from_str(&text).ok()?;
    if m.format != FORMAT {
        return None;
    }
    // A tampered manifest must not make the copy step read or write outside its folders.
    let safe = |p: &String| unsafe_entry_reason(p).is_none() && p != MANIFEST;
    if !m.manifest.dirs.iter().all(safe) || !m.manifest.files.iter().all(|f| safe(&f.path)) {
        return None;
    }
    Some(m.manifest)
}

/// Copies the cached entry `hash` into `dest` (an empty folder), verifying every file. `Ok`
/// with the manifest when the copy is complete and intact; a damaged entry is removed.
pub(crate) fn copy_out(cache: &Path, hash: &str, dest: &Path) -> Result<Manifest, Miss> {
    let dir = entry_dir(cache, hash);
    if !dir.is_dir() {
        return Err(Miss::Absent);
    }
    let Some(manifest) = read_manifest(&dir) else {
        discard(cache, &dir);
        return Err(Miss::Absent);
    };
    match copy_verified(&dir, &manifest, dest) {
        Ok(()) => Ok(manifest),
        Err(CopyError::Damaged) => {
            discard(cache, &dir);
            Err(Miss::Absent)
        }
        Err(CopyError::Dest(e)) => Err(Miss::Unusable(e)),
    }
}

enum CopyError {
    /// The cached files do not match their manifest (or cannot be read).
    Damaged,
    /// The destination cannot be written: not the cache's fault.
    Dest(String),
}

fn copy_verified(src: &Path, manifest: &Manifest, dest: &Path) -> Result<(), CopyError> {
    for d in &manifest.dirs {
        let p = dest.join(d);
        fs::create_dir_all(&p).map_err(|e| CopyError::Dest(format!("{}: {e}", p.display())))?;
    }
    let mut buf = vec![0u8; 256 * 1024];
    for f in &manifest.files {
        let from = src.join(&f.path);
        // Only a regular file, not followed through a link: a FIFO planted in the cache would
        // block the open, a symlink would copy something from elsewhere.
        let regular = fs::symlink_metadata(&from).is_ok_and(|m| m.file_type().is_file());
        if !regular {
            return Err(CopyError::Damaged);
        }
        let mut input = fs::File::open(&from).map_err(|_| CopyError::Damaged)?;
        let target = dest.join(&f.path);
        if let Some(parent) = target.parent() {
            fs::create_dir_all(parent)
                .map_err(|e| CopyError::Dest(format!("{}: {e}", parent.display())))?;
        }
        let mut out = fs::File::create(&target)
            .map_err(|e| CopyError::Dest(format!("{}: {e}", target.display())))?;
        let mut crc = crc32fast::Hasher::new();
        let mut size: u64 = 0;
        loop {
            let n = input.read(&mut buf).map_err(|_| CopyError::Damaged)?;
            if n == 0 {
                break;
            }
            size += n as u64;
            if size > f.size {
                return Err(CopyError::Damaged);
            }
            crc.update(&buf[..n]);
            out.write_all(&buf[..n])
                .map_err(|e| CopyError::Dest(format!("{}: {e}", target.display())))?;
        }
        if size != f.size || crc.finalize() != f.crc32 {
            return Err(CopyError::Damaged);
        }
    }
    Ok(())
}

/// Moves a damaged entry out of the way (a rename, so no reader sees it half removed), then
/// removes it.
fn discard(cache: &Path, dir: &Path) {
    if let Ok(trash) = tempfile::Builder::new().prefix(".trash-").tempdir_in(cache) {
        let target = trash.path().join("entry");
        if fs::rename(dir, &target).is_ok() {
            drop(trash); // removes the damaged entry with it
            return;
        }
    }
    let _ = fs::remove_dir_all(dir);
}

/// A private folder in the cache to extract a new entry into; [`publish`] renames it into place.
pub(crate) fn staging(cache: &Path) -> Result<tempfile::TempDir, Miss> {
    create_cache_dir(cache)?;
    remove_stale(cache);
    tempfile::Builder::new()
        .prefix(".tmp-")
        .tempdir_in(cache)
        .map_err(|e| Miss::Unusable(format!("{}: {e}", cache.display())))
}

fn create_cache_dir(cache: &Path) -> Result<(), Miss> {
    use std::os::unix::fs::DirBuilderExt;
    // Private to the user: another user must not be able to plant an entry.
    fs::DirBuilder::new()
        .recursive(true)
        .mode(0o700)
        .create(cache)
        .map_err(|e| Miss::Unusable(format!("cannot create {}: {e}", cache.display())))
}

/// Writes the manifest into the staged folder and renames it to the entry's name. When another
/// process published the same entry first, ours is dropped: the contents are the same.
pub(crate) fn publish(
    cache: &Path,
    hash: &str,
    staged: tempfile::TempDir,
    manifest: &Manifest,
) -> Result<(), Miss> {
    let unusable = |e: String| Miss::Unusable(e);
    let text = toml::to_string(&ManifestFile {
        format: FORMAT,
        manifest: manifest.clone(),
    })
    .map_err(|e| unusable(e.to_string()))?;
    let path = staged.path().join(MANIFEST);
    let mut f =
        fs::File::create(&path).map_err(|e| unusable(format!("{}: {e}", path.display())))?;
    f.write_all(text.as_bytes())
        .and_then(|()| f.sync_all())
        .map_err(|e| unusable(format!("{}: {e}", path.display())))?;
    let target = entry_dir(cache, hash);
    let staged = staged.keep();
    match fs::rename(&staged, &target) {
        Ok(()) => Ok(()),
        Err(e) => {
            let _ = fs::remove_dir_all(&staged);
            if target.is_dir() {
                Ok(())
            } else {
                Err(unusable(format!("{}: {e}", target.display())))
            }
        }
    }
}

/// Removes `.tmp-*` and `.trash-*` folders left by crashed processes.
fn remove_stale(cache: &Path) {
    let Ok(rd) = fs::read_dir(cache) else {
        return;
    };
    let now = SystemTime::now();
    for e in rd.flatten() {
        let name = e.file_name();
        let name = name.to_string_lossy();
        if !(name.starts_with(".tmp-") || name.starts_with(".trash-")) {
            continue;
        }
        let old = e
            .metadata()
            .and_then(|m| m.modified())
            .is_ok_and(|t| now.duration_since(t).is_ok_and(|age| age > STALE));
        if old {
            let _ = fs::remove_dir_all(e.path());
        }
    }
}
