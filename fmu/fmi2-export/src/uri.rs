//! The resource location URI of `fmi2Instantiate` (FMI 2.0 section 2.1.5): a `file` URI of the
//! FMU's extracted `resources` folder. Masters write it in several spellings.

use std::path::PathBuf;

/// Decodes `file:///path`, `file:/path` and `file://localhost/path` (scheme and host
/// case-insensitive) into a path, with `%XX` escapes decoded. Any other scheme or host, or a
/// malformed escape, is an error naming the URI.
pub fn resource_path_from_uri(uri: &str) -> Result<PathBuf, String> {
    let rest = strip_prefix_ignore_case(uri, "file:")
        .ok_or_else(|| format!("resource location '{uri}' is not a file: URI"))?;
    let path = if let Some(after) = rest.strip_prefix("//") {
        // "//" introduces an authority: empty (file:///p) or localhost (file://localhost/p).
        let slash = after.find('/').unwrap_or(after.len());
        let host = &after[..slash];
        if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
            return Err(format!(
                "resource location '{uri}' names the host '{host}'; only local files are supported"
            ));
        }
        &after[slash..]
    } else {
        rest
    };
    if !path.starts_with('/') {
        return Err(format!(
            "resource location '{uri}' has no absolute path after the scheme"
        ));
    }
    let bytes = percent_decode(path).map_err(|e| format!("resource location '{uri}': {e}"))?;
    bytes_to_path(bytes, uri)
}

fn strip_prefix_ignore_case<'a>(s: &'a str, prefix: &str) -> Option<&'a str> {
    let head = s.get(..prefix.len())?;
    head.eq_ignore_ascii_case(prefix)
        .then(|| &s[prefix.len()..])
}

fn percent_decode(s: &str) -> Result<Vec<u8>, String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = b
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok())
                .and_then(|h| u8::from_str_radix(h, 16).ok())
                .ok_or_else(|| format!("malformed escape at byte {i} (expected %XX)"))?;
            out.push(hex);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    Ok(out)
}

#[cfg(unix)]
fn bytes_to_path(bytes: Vec<u8>, _uri: &str) -> Result<PathBuf, String> {
    use std::os::unix::ffi::OsStringExt;
    Ok(PathBuf::from(std::ffi::OsString::from_vec(bytes)))
}

#[cfg(not(unix))]
fn bytes_to_path(bytes: Vec<u8>, uri: &str) -> Result<PathBuf, String> {
    let s = String::from_utf8(bytes)
        .map_err(|_| format!("resource location '{uri}' does not decode to UTF-8"))?;
    // file:///C:/dir -> "/C:/dir": drop the slash before a drive letter.
    let b = s.as_bytes();
    let s = if b.len() >= 3 && b[0] == b'/' && b[1].is_ascii_alphabetic() && b[2] == b':' {
        s[1..].to_string()
    } else {
        s
    };
    Ok(PathBuf::from(s))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn triple_slash_with_escapes() {
        assert_eq!(
            resource_path_from_uri("file:///tmp/a%20b/resources").unwrap(),
            Path::new("/tmp/a b/resources")
        );
        assert_eq!(
            resource_path_from_uri("file:///tmp/%C3%A9t%c3%a9/r%25").unwrap(),
            Path::new("/tmp/été/r%")
        );
    }

    #[test]
    fn single_slash_and_localhost() {
        assert_eq!(resource_path_from_uri("file:/x").unwrap(), Path::new("/x"));
        assert_eq!(
            resource_path_from_uri("file://localhost/x").unwrap(),
            Path::new("/x")
        );
        assert_eq!(
            resource_path_from_uri("FILE://LocalHost/x/y/").unwrap(),
            Path::new("/x/y/")
        );
    }

    #[test]
    fn refusals_name_the_uri() {
        for bad in [
            "http://example.org/r",
            "file://server/share",
            "file:relative/path",
            "file:///bad%2",
            "file:///bad%zz",
            "",
        ] {
            let e = resource_path_from_uri(bad).unwrap_err();
            assert!(e.contains(&format!("'{bad}'")), "{bad}: {e}");
        }
    }
}
