//! Unpacking an FMU archive into a private folder, refusing entries that could escape it.

use std::fs;
use std::io::{Read, Seek};
use std::path::{Component, Path, PathBuf};

use super::error::FmuError;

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

/// Extracts every entry of `archive` below `dest`. All names are checked before anything is
/// written, so a refused archive leaves nothing behind (not even its harmless entries).
pub fn extract<R: Read + Seek>(
    fmu: &str,
    archive: &mut zip::ZipArchive<R>,
    dest: &Path,
) -> Result<(), FmuError> {
    let zip_err = |source| FmuError::Zip {
        fmu: fmu.to_string(),
        source,
    };
    let mut targets: Vec<(usize, PathBuf, bool)> = Vec::with_capacity(archive.len());
    for index in 0..archive.len() {
        let entry = archive.by_index_raw(index).map_err(zip_err)?;
        let name = entry.name().to_string();
        if let Some(why) = unsafe_entry_reason(&name) {
            return Err(FmuError::UnsafeEntry {
                fmu: fmu.to_string(),
                entry: name,
                why,
            });
        }
        targets.push((index, dest.join(&name), entry.is_dir()));
    }
    for (index, target, is_dir) in targets {
        let io_err = |what: &str, source| FmuError::Io {
            fmu: fmu.to_string(),
            what: format!("{what} {}", target.display()),
            source,
        };
        if is_dir {
            fs::create_dir_all(&target).map_err(|e| io_err("cannot create", e))?;
            continue;
        }
        if let Some(parent) = target.parent() {
            fs::create_dir_all(parent).map_err(|e| io_err("cannot create the folder of", e))?;
        }
        let mut entry = archive.by_index(index).map_err(zip_err)?;
        // A symlink entry is written as a regular file holding the link text: it cannot point
        // outside the folder that way.
        let mut out = fs::File::create(&target).map_err(|e| io_err("cannot create", e))?;
        std::io::copy(&mut entry, &mut out).map_err(|e| io_err("cannot extract", e))?;
    }
    Ok(())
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
    fn uri_encoding() {
        assert_eq!(
            file_uri(Path::new("/tmp/x y/resources")),
            "file:///tmp/x%20y/resources"
        );
        assert_eq!(file_uri(Path::new("/a/é%#?")), "file:///a/%C3%A9%25%23%3F");
        assert_eq!(file_uri(Path::new("/a-b_c.d~e")), "file:///a-b_c.d~e");
    }
}
