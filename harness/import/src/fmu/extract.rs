//! Unpacking the parts of an FMU archive a run needs into a folder, refusing entries that could
//! escape it, archives that inflate beyond a limit, and entries that share bytes (zip bombs).

use std::collections::{BTreeSet, HashSet};
use std::fs;
use std::io::{Read, Seek, Write};
use std::path::{Component, Path};

use serde::{Deserialize, Serialize};

use super::PLATFORM;
use super::error::FmuError;

/// Default of [`Limits::max_total_bytes`]: 1 GiB.
pub const DEFAULT_MAX_TOTAL_BYTES: u64 = 1 << 30;
/// Default of [`Limits::max_entry_bytes`]: 512 MiB.
pub const DEFAULT_MAX_ENTRY_BYTES: u64 = 512 << 20;
/// Default of [`Limits::max_entries`].
pub const DEFAULT_MAX_ENTRIES: usize = 100_000;

/// What extracting one FMU may cost. Sizes count the bytes actually inflated (the sizes an
/// archive declares are checked too, but never trusted).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Bytes written for all extracted entries together.
    pub max_total_bytes: u64,
    /// Bytes written for one entry.
    pub max_entry_bytes: u64,
    /// Entries in the archive's central directory (extracted or not).
    pub max_entries: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_total_bytes: DEFAULT_MAX_TOTAL_BYTES,
            max_entry_bytes: DEFAULT_MAX_ENTRY_BYTES,
            max_entries: DEFAULT_MAX_ENTRIES,
        }
    }
}

/// Why an entry name is refused, or `None` if it is a safe relative path.
/// Checked on the raw name, before any path is built: `..` components, absolute paths,
/// backslashes (a Windows separator, so `..\x` would escape there), drive letters, NUL.
pub fn unsafe_entry_reason(name: &str) -> Option<&'static str> {
    if name.is_empty() {
        return Some("empty name");
    }
    if name.contains('\0') {
        return Some("NUL byte in the name");
    }
    if name.contains('\\') {
        return Some("backslash in the name (zip entries use '/')");
    }
    if name.starts_with('/') {
        return Some("absolute path");
    }
    let bytes = name.as_bytes();
    if bytes.len() >= 2 && bytes[0].is_ascii_alphabetic() && bytes[1] == b':' {
        return Some("drive letter");
    }
    if name.split('/').any(|c| c == "..") {
        return Some("'..' component escapes the extraction folder");
    }
    // Belt and braces: the name as a path must consist of normal components only.
    let all_normal = Path::new(name)
        .components()
        .all(|c| matches!(c, Component::Normal(_) | Component::CurDir));
    if !all_normal {
        return Some("not a plain relative path");
    }
    None
}

/// A safe name without `.` and empty components: `./a//b/` is `a/b`.
fn normalized(name: &str) -> String {
    name.split('/')
        .filter(|c| !c.is_empty() && *c != ".")
        .collect::<Vec<_>>()
        .join("/")
}

/// Whether a run needs the entry (a normalized name): the description, this platform's binary
/// folder and the resources. Other platforms' binaries and the documentation stay packed.
pub fn is_needed(name: &str) -> bool {
    name == "modelDescription.xml"
        || name == "resources"
        || name.starts_with("resources/")
        || name.strip_prefix("binaries/").is_some_and(|rest| {
            rest.strip_prefix(PLATFORM)
                .is_some_and(|r| r.is_empty() || r.starts_with('/'))
        })
}

/// One extracted file: its normalized relative path, its size and CRC-32 as written.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileEntry {
    pub path: String,
    pub size: u64,
    pub crc32: u32,
}

/// What [`extract`] wrote: every folder and file, relative to the destination. The cache keeps
/// it beside an extracted FMU to verify the copy it hands out.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Manifest {
    pub dirs: Vec<String>,
    pub files: Vec<FileEntry>,
}

struct Planned {
    index: usize,
    name: String,
    is_dir: bool,
}

/// Extracts the entries a run needs ([`is_needed`]) from `archive` (of `archive_len` bytes)
/// below `dest`. Before anything is written, every entry is checked: a safe name, unique, its
/// bytes inside the archive and shared with no other entry, within the limits by its declared
/// size. While inflating, the real byte counts are held to the limits. The folders of the other
/// platforms' binaries are created empty, so the layout shows which platforms the FMU has.
pub fn extract<R: Read + Seek>(
    fmu: &str,
    archive: &mut zip::ZipArchive<R>,
    archive_len: u64,
    dest: &Path,
    limits: &Limits,
) -> Result<Manifest, FmuError> {
    let zip_err = |source| FmuError::Zip {
        fmu: fmu.to_string(),
        source,
    };
    if archive.len() > limits.max_entries {
        return Err(FmuError::TooLarge {
            fmu: fmu.to_string(),
            what: format!(
                "the archive has {} entries, more than the limit of {}",
                archive.len(),
                limits.max_entries
            ),
        });
    }
    let mut planned = Vec::new();
    let mut names = HashSet::with_capacity(archive.len());
    // (start of the local header, end of the data, name) of every entry.
    let mut spans: Vec<(u64, u64, String)> = Vec::with_capacity(archive.len());
    let mut platforms = BTreeSet::new();
    let mut declared_total: u64 = 0;
    for index in 0..archive.len() {
        let entry = archive.by_index_raw(index).map_err(zip_err)?;
        let raw = entry.name().to_string();
        if let Some(why) = unsafe_entry_reason(&raw) {
            return Err(FmuError::UnsafeEntry {
                fmu: fmu.to_string(),
                entry: raw,
                why,
            });
        }
        let name = normalized(&raw);
        let is_dir = entry.is_dir();
        // A folder may be listed once as `a/` and implied by `a/b`; a file name only once.
        if !name.is_empty() && !names.insert((name.clone(), is_dir)) {
            return Err(FmuError::UnsafeEntry {
                fmu: fmu.to_string(),
                entry: raw,
                why: "the name appears twice in the archive",
            });
        }
        let end = entry.data_start().saturating_add(entry.compressed_size());
        if end > archive_len {
            return Err(FmuError::TooLarge {
                fmu: fmu.to_string(),
                what: format!(
                    "zip entry '{raw}' claims bytes up to offset {end}, past the end of the {archive_len}-byte archive"
                ),
            });
        }
        spans.push((entry.header_start(), end, raw.clone()));
        if let Some(rest) = name.strip_prefix("binaries/")
            && let Some(p) = rest.split('/').next()
            && !p.is_empty()
        {
            platforms.insert(p.to_string());
        }
        if name.is_empty() || !is_needed(&name) {
            continue;
        }
        if !is_dir {
            let size = entry.size();
            if size > limits.max_entry_bytes {
                return Err(entry_too_large(fmu, &raw, size, limits, "declares"));
            }
            declared_total = declared_total.saturating_add(size);
            if declared_total > limits.max_total_bytes {
                return Err(total_too_large(fmu, declared_total, limits, "declare"));
            }
        }
        planned.push(Planned {
            index,
            name,
            is_dir,
        });
    }
    // Entries whose bytes overlap: several central-directory records pointing into one local
    // entry inflate the same data again and again (a zip bomb); honest archives never do it.
    spans.sort();
    for pair in spans.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        if b.0 < a.1.max(a.0 + 1) {
            return Err(FmuError::OverlappingEntries {
                fmu: fmu.to_string(),
                first: a.2.clone(),
                second: b.2.clone(),
            });
        }
    }

    let mut manifest = Manifest::default();
    let io_err = |what: &str, path: &Path, source| FmuError::Io {
        fmu: fmu.to_string(),
        what: format!("{what} {}", path.display()),
        source,
    };
    let mut dirs = BTreeSet::new();
    for p in &platforms {
        if p != PLATFORM {
            dirs.insert(format!("binaries/{p}"));
        }
    }
    for p in &planned {
        if p.is_dir {
            dirs.insert(p.name.clone());
        }
        // Every parent folder of a file or folder, so the manifest lists each one.
        let mut parent = Path::new(&p.name).parent();
        while let Some(d) = parent.filter(|d| !d.as_os_str().is_empty()) {
            dirs.insert(d.to_string_lossy().into_owned());
            parent = d.parent();
        }
    }
    for d in &dirs {
        let target = dest.join(d);
        fs::create_dir_all(&target).map_err(|e| io_err("cannot create", &target, e))?;
    }
    manifest.dirs = dirs.into_iter().collect();

    let mut total: u64 = 0;
    let mut buf = vec![0u8; 64 * 1024];
    for p in planned.iter().filter(|p| !p.is_dir) {
        let target = dest.join(&p.name);
        let mut entry = archive.by_index(p.index).map_err(zip_err)?;
        // A symlink entry is written as a regular file holding the link text: it cannot point
        // outside the folder that way.
        let mut out = fs::File::create(&target).map_err(|e| io_err("cannot create", &target, e))?;
        let mut crc = crc32fast::Hasher::new();
        let mut size: u64 = 0;
        loop {
            let n = entry
                .read(&mut buf)
                .map_err(|e| io_err("cannot extract", &target, e))?;
            if n == 0 {
                break;
            }
            size += n as u64;
            total += n as u64;
            if size > limits.max_entry_bytes {
                return Err(entry_too_large(
                    fmu,
                    entry.name(),
                    size,
                    limits,
                    "inflates to",
                ));
            }
            if total > limits.max_total_bytes {
                return Err(total_too_large(fmu, total, limits, "inflate to"));
            }
            crc.update(&buf[..n]);
            out.write_all(&buf[..n])
                .map_err(|e| io_err("cannot write", &target, e))?;
        }
        manifest.files.push(FileEntry {
            path: p.name.clone(),
            size,
            crc32: crc.finalize(),
        });
    }
    Ok(manifest)
}

fn entry_too_large(fmu: &str, entry: &str, size: u64, limits: &Limits, verb: &str) -> FmuError {
    FmuError::TooLarge {
        fmu: fmu.to_string(),
        what: format!(
            "zip entry '{entry}' {verb} at least {size} bytes, more than the limit of {} per entry (FMI2_IMPORT_MAX_ENTRY_BYTES)",
            limits.max_entry_bytes
        ),
    }
}

fn total_too_large(fmu: &str, total: u64, limits: &Limits, verb: &str) -> FmuError {
    FmuError::TooLarge {
        fmu: fmu.to_string(),
        what: format!(
            "the entries to extract {verb} at least {total} bytes, more than the limit of {} (FMI2_IMPORT_MAX_BYTES)",
            limits.max_total_bytes
        ),
    }
}

/// A `file:` URI for an absolute path: `file://` followed by the path with every byte outside
/// RFC 3986's unreserved set and `/` written as `%XX` (`/tmp/x y` gives `file:///tmp/x%20y`).
pub fn file_uri(path: &Path) -> String {
    use std::os::unix::ffi::OsStrExt;
    let bytes = path.as_os_str().as_bytes();
    let mut uri = String::with_capacity(7 + bytes.len());
    uri.push_str("file://");
    for &b in bytes {
        if b.is_ascii_alphanumeric() || matches!(b, b'-' | b'.' | b'_' | b'~' | b'/') {
            uri.push(b as char);
        } else {
            uri.push_str(&format!("%{b:02X}"));
        }
    }
    uri
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entry_names() {
        assert_eq!(unsafe_entry_reason("binaries/linux64/a.so"), None);
        assert_eq!(unsafe_entry_reason("./modelDescription.xml"), None);
        assert_eq!(unsafe_entry_reason("resources/"), None);
        assert!(unsafe_entry_reason("../evil.txt").is_some());
        assert!(unsafe_entry_reason("a/../../evil.txt").is_some());
        assert!(unsafe_entry_reason("/abs").is_some());
        assert!(unsafe_entry_reason("a\\b").is_some());
        assert!(unsafe_entry_reason("C:/x").is_some());
        assert!(unsafe_entry_reason("c:x").is_some());
        assert!(unsafe_entry_reason("").is_some());
    }

    #[test]
    fn needed_entries() {
        assert_eq!(normalized("./a//b/"), "a/b");
        for yes in [
            "modelDescription.xml",
            "resources",
            "resources/x/y.txt",
            "binaries/linux64",
            "binaries/linux64/M.so",
        ] {
            assert!(is_needed(yes), "{yes}");
        }
        for no in [
            "binaries/win64/M.dll",
            "binaries/linux64x/M.so",
            "binaries",
            "documentation/index.html",
            "sources/m.c",
            "modelDescription.xml.bak",
            "resourcesX/a",
        ] {
            assert!(!is_needed(no), "{no}");
        }
    }

    #[test]
    fn uri_encoding() {
        assert_eq!(
            file_uri(Path::new("/tmp/x y/resources")),
            "file:///tmp/x%20y/resources"
        );
        assert_eq!(file_uri(Path::new("/a/é%#?")), "file:///a/%C3%A9%25%23%3F");
        assert_eq!(file_uri(Path::new("/a-b_c.d~e")), "file:///a-b_c.d~e");
    }
}
