//! Extraction against crafted archives: only what a run needs is written, the size limits hold
//! on the real inflated bytes (a header that lies is caught), entries sharing bytes (a zip bomb)
//! and paths that are not regular files (a FIFO, without waiting) are refused; and the cache of
//! extracted FMUs: hit, damaged entry, half-written leftovers, concurrent opens, a crashed user.

mod support;

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

use fmi2_import::fmu::{Fmu, FmuError, Limits, OpenOptions};
use tempfile::TempDir;

fn no_cache() -> OpenOptions {
    OpenOptions::default()
}

fn cached(cache: &Path) -> OpenOptions {
    OpenOptions {
        cache: Some(cache.to_path_buf()),
        ..OpenOptions::default()
    }
}

fn limits(total: u64, entry: u64) -> OpenOptions {
    OpenOptions {
        limits: Limits {
            max_total_bytes: total,
            max_entry_bytes: entry,
            ..Limits::default()
        },
        ..OpenOptions::default()
    }
}

fn open_err(path: &Path, opts: &OpenOptions) -> FmuError {
    match Fmu::open_with(path, opts) {
        Ok(f) => panic!("{} opened: {f:?}", path.display()),
        Err(e) => e,
    }
}

/// Every file below `root`, relative, sorted; folders end with '/'.
fn tree(root: &Path) -> Vec<String> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<String>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(root).unwrap().to_string_lossy().into_owned();
            if p.is_dir() {
                out.push(format!("{rel}/"));
                walk(root, &p, out);
            } else {
                out.push(rel);
            }
        }
    }
    let mut out = Vec::new();
    walk(root, root, &mut out);
    out.sort();
    out
}

fn dahlquist(dir: &Path, extra: &[(&str, &[u8])]) -> PathBuf {
    support::fmu(dir, "D", "D", &support::xml("D"), extra)
}

// ---- what is extracted -------------------------------------------------------------------

#[test]
fn only_the_description_this_platforms_binary_and_the_resources_are_extracted() {
    let dir = TempDir::new().unwrap();
    let path = dahlquist(
        dir.path(),
        &[
            ("binaries/win64/D.dll", &[b'M'; 4096]),
            ("binaries/darwin64/D.dylib", b"macho"),
            ("documentation/index.html", b"<html/>"),
            ("sources/d.c", b"int x;"),
            ("resources/data/table.csv", b"1,2\n"),
            ("./resources/readme.txt", b"resource file"),
        ],
    );
    for opts in [no_cache(), cached(&dir.path().join("cache"))] {
        let fmu = Fmu::open_with(&path, &opts).unwrap();
        assert_eq!(
            tree(fmu.extracted_dir()),
            [
                "binaries/",
                "binaries/darwin64/",
                "binaries/linux64/",
                "binaries/linux64/D.so",
                "binaries/win64/",
                "modelDescription.xml",
                "resources/",
                "resources/data/",
                "resources/data/table.csv",
                "resources/readme.txt",
            ]
        );
        let root = fmu.extracted_dir();
        assert_eq!(
            std::fs::read(root.join("binaries/linux64/D.so")).unwrap(),
            support::binary()
        );
        assert_eq!(
            std::fs::read_to_string(root.join("resources/readme.txt")).unwrap(),
            "resource file"
        );
        // harness info still lists every platform of the archive.
        let info = fmi2_import::simulate::info_text(&fmu);
        assert!(
            info.contains("Platforms          darwin64, linux64, win64"),
            "{info}"
        );
    }
}

// ---- limits --------------------------------------------------------------------------------

#[test]
fn limits_on_declared_and_inflated_bytes() {
    let dir = TempDir::new().unwrap();
    let zeros = vec![0u8; 3 << 20];
    let path = dahlquist(dir.path(), &[("resources/zeros.bin", &zeros)]);
    // Within the defaults: extracted.
    let fmu = Fmu::open_with(&path, &no_cache()).unwrap();
    assert_eq!(
        std::fs::metadata(fmu.extracted_dir().join("resources/zeros.bin"))
            .unwrap()
            .len(),
        3 << 20
    );
    // Per entry.
    let err = open_err(&path, &limits(u64::MAX, 1 << 20));
    assert!(matches!(err, FmuError::TooLarge { .. }), "{err:?}");
    let text = err.to_string();
    assert!(text.contains("'resources/zeros.bin' declares"), "{text}");
    assert!(
        text.contains("limit of 1048576 per entry (FMI2_IMPORT_MAX_ENTRY_BYTES)"),
        "{text}"
    );
    // In total: 3 MiB of zeros and the binary against 3 MiB.
    let err = open_err(&path, &limits(3 << 20, u64::MAX));
    assert!(err.to_string().contains("(FMI2_IMPORT_MAX_BYTES)"), "{err}");
    // Entries that are not extracted do not count: a 3 MiB win64 DLL.
    let path = dahlquist(dir.path(), &[("binaries/win64/D.dll", &zeros)]);
    Fmu::open_with(&path, &limits(1 << 20, 1 << 20)).unwrap();
}

/// Rewrites the uncompressed size of `name` in its local header and central-directory record.
fn lie_about_size(archive: &mut [u8], name: &str, size: u32) {
    let mut patched = 0;
    let n = name.as_bytes();
    for i in 0..archive.len().saturating_sub(46) {
        let sig: [u8; 4] = archive[i..i + 4].try_into().unwrap();
        if sig == [0x50, 0x4b, 0x03, 0x04] && archive[i + 30..].starts_with(n) {
            archive[i + 22..i + 26].copy_from_slice(&size.to_le_bytes());
            patched += 1;
        }
        if sig == [0x50, 0x4b, 0x01, 0x02] && archive[i + 46..].starts_with(n) {
            archive[i + 24..i + 28].copy_from_slice(&size.to_le_bytes());
            patched += 1;
        }
    }
    assert_eq!(patched, 2, "local header and central record of {name}");
}

#[test]
fn a_header_that_understates_the_size_is_caught_on_the_real_bytes() {
    let dir = TempDir::new().unwrap();
    let zeros = vec![0u8; 3 << 20];
    let path = dahlquist(dir.path(), &[("resources/zeros.bin", &zeros)]);
    let mut bytes = std::fs::read(&path).unwrap();
    lie_about_size(&mut bytes, "resources/zeros.bin", 1000);
    std::fs::write(&path, &bytes).unwrap();
    let err = open_err(&path, &limits(u64::MAX, 1 << 20));
    assert!(matches!(err, FmuError::TooLarge { .. }), "{err:?}");
    assert!(
        err.to_string()
            .contains("'resources/zeros.bin' inflates to at least"),
        "{err}"
    );
    // Nothing is left of the refused extraction.
    let work = dir.path().join("work");
    std::fs::create_dir(&work).unwrap();
    let opts = OpenOptions {
        parent: Some(work.clone()),
        cache: Some(dir.path().join("cache")),
        ..limits(u64::MAX, 1 << 20)
    };
    open_err(&path, &opts);
    assert!(tree(&work).is_empty(), "{:?}", tree(&work));
    assert!(
        tree(&dir.path().join("cache")).is_empty(),
        "{:?}",
        tree(&dir.path().join("cache"))
    );
}

/// A stored (uncompressed) archive written by hand: `data` once, as one local entry, and one
/// central-directory record per name in `names`, every one pointing at that local entry.
fn overlapping_zip(data: &[u8], names: &[String]) -> Vec<u8> {
    let crc = {
        let mut h = crc32fast::Hasher::new();
        h.update(data);
        h.finalize()
    };
    let first = names[0].as_bytes();
    let mut z = Vec::new();
    let u16le = |z: &mut Vec<u8>, v: u16| z.extend_from_slice(&v.to_le_bytes());
    let u32le = |z: &mut Vec<u8>, v: u32| z.extend_from_slice(&v.to_le_bytes());
    u32le(&mut z, 0x0403_4b50);
    for v in [20u16, 0, 0, 0, 0] {
        u16le(&mut z, v);
    }
    for v in [crc, data.len() as u32, data.len() as u32] {
        u32le(&mut z, v);
    }
    u16le(&mut z, first.len() as u16);
    u16le(&mut z, 0);
    z.extend_from_slice(first);
    z.extend_from_slice(data);
    let cd_start = z.len() as u32;
    for name in names {
        let n = name.as_bytes();
        u32le(&mut z, 0x0201_4b50);
        for v in [20u16, 20, 0, 0, 0, 0] {
            u16le(&mut z, v);
        }
        for v in [crc, data.len() as u32, data.len() as u32] {
            u32le(&mut z, v);
        }
        for v in [n.len() as u16, 0, 0, 0, 0] {
            u16le(&mut z, v);
        }
        u32le(&mut z, 0);
        u32le(&mut z, 0); // every record points at offset 0
        z.extend_from_slice(n);
    }
    let cd_size = z.len() as u32 - cd_start;
    u32le(&mut z, 0x0605_4b50);
    for v in [0u16, 0, names.len() as u16, names.len() as u16] {
        u16le(&mut z, v);
    }
    u32le(&mut z, cd_size);
    u32le(&mut z, cd_start);
    u16le(&mut z, 0);
    z
}

#[test]
fn central_records_sharing_one_local_entry_are_a_zip_bomb() {
    let dir = TempDir::new().unwrap();
    let path = dir.path().join("bomb.fmu");
    // 64 names for one MiB: 64 MiB would be written.
    let names: Vec<String> = (0..64).map(|i| format!("resources/r{i}.bin")).collect();
    std::fs::write(&path, overlapping_zip(&vec![7u8; 1 << 20], &names)).unwrap();
    let t0 = std::time::Instant::now();
    let err = open_err(&path, &no_cache());
    assert!(
        matches!(err, FmuError::OverlappingEntries { .. }),
        "{err:?}"
    );
    assert!(err.to_string().contains("overlap"), "{err}");
    assert!(err.to_string().contains("zip bomb"), "{err}");
    assert!(t0.elapsed() < Duration::from_secs(5));
    // One record alone is an honest archive (that lacks a description).
    std::fs::write(&path, overlapping_zip(b"x", &names[..1])).unwrap();
    let err = open_err(&path, &no_cache());
    assert!(matches!(err, FmuError::MissingFile { .. }), "{err:?}");
}

#[test]
fn a_name_twice_is_refused() {
    let dir = TempDir::new().unwrap();
    let path = dir.path().join("twice.fmu");
    let a = support::xml("D");
    let b = support::xml("E");
    // The zip writer refuses a repeated name; "./" makes a second spelling of the same file.
    support::write_zip(
        &path,
        &[
            ("modelDescription.xml", a.as_bytes()),
            ("./modelDescription.xml", b.as_bytes()),
        ],
    );
    let err = open_err(&path, &no_cache());
    match &err {
        FmuError::UnsafeEntry { why, .. } => assert!(why.contains("twice"), "{why}"),
        other => panic!("{other:?}"),
    }
}

// ---- the FMU path ----------------------------------------------------------------------------

#[test]
fn a_fifo_a_directory_or_a_missing_file_is_a_clear_error_at_once() {
    let dir = TempDir::new().unwrap();
    let fifo = dir.path().join("pipe.fmu");
    let status = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(status.success());
    let (tx, rx) = mpsc::channel();
    let p = fifo.clone();
    std::thread::spawn(move || {
        let _ = tx.send(Fmu::open_with(&p, &no_cache()).map(|_| ()));
    });
    // A blocking open would wait here for a writer that never comes.
    let res = rx
        .recv_timeout(Duration::from_secs(5))
        .expect("opening a FIFO did not return within 5 s");
    let err = res.unwrap_err();
    assert!(matches!(err, FmuError::NotAFile { .. }), "{err:?}");
    assert_eq!(
        err.to_string(),
        format!(
            "{}: not an FMU file: it is a FIFO (named pipe)",
            fifo.display()
        )
    );

    let err = open_err(dir.path(), &no_cache());
    assert_eq!(
        err.to_string(),
        format!(
            "{}: not an FMU file: it is a directory",
            dir.path().display()
        )
    );

    let missing = dir.path().join("nowhere.fmu");
    let err = open_err(&missing, &no_cache());
    assert!(matches!(err, FmuError::Io { .. }), "{err:?}");
    assert!(
        err.to_string()
            .contains("nowhere.fmu: cannot open: No such file"),
        "{err}"
    );
}

// ---- the cache -------------------------------------------------------------------------------

/// The one entry folder of the cache, and the names of everything in the cache folder.
fn cache_entries(cache: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(cache)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_cached_fmu_is_copied_verified_and_private() {
    let dir = TempDir::new().unwrap();
    let cache = dir.path().join("cache");
    let path = dahlquist(dir.path(), &[("resources/readme.txt", b"resource file")]);
    let first = Fmu::open_with(&path, &cached(&cache)).unwrap();
    let entries = cache_entries(&cache);
    assert_eq!(entries.len(), 1, "{entries:?}");
    assert_eq!(entries[0].len(), 64, "a SHA-256 in hex: {entries:?}");
    let entry = cache.join(&entries[0]);
    assert!(entry.join("manifest.toml").is_file());
    assert!(first.warnings().is_empty(), "{:?}", first.warnings());

    // An FMU that writes into its resources changes its own copy only.
    let mine = first.extracted_dir().join("resources/readme.txt");
    std::fs::write(&mine, "changed by the FMU").unwrap();
    let second = Fmu::open_with(&path, &cached(&cache)).unwrap();
    assert_ne!(first.extracted_dir(), second.extracted_dir());
    let read =
        |f: &Fmu| std::fs::read_to_string(f.extracted_dir().join("resources/readme.txt")).unwrap();
    assert_eq!(read(&second), "resource file");
    // Each open loads its own copy of the library, and drives it.
    let mut a = first.instantiate("a", false).unwrap();
    let mut b = second.instantiate("b", false).unwrap();
    a.setup_experiment(0.0, None, None).unwrap();
    b.setup_experiment(0.0, None, None).unwrap();

    // The private folders go with their last user; the cache stays.
    let (d1, d2) = (
        first.extracted_dir().to_path_buf(),
        second.extracted_dir().to_path_buf(),
    );
    drop((first, second, a, b));
    assert!(!d1.exists() && !d2.exists());
    assert!(entry.join("manifest.toml").is_file());

    // A damaged entry (a flipped byte in the cached binary) is detected, removed and redone.
    let so = entry.join("binaries/linux64/D.so");
    let mut bytes = std::fs::read(&so).unwrap();
    bytes[1000] ^= 0xff;
    std::fs::write(&so, &bytes).unwrap();
    let third = Fmu::open_with(&path, &cached(&cache)).unwrap();
    assert_eq!(
        std::fs::read(third.extracted_dir().join("binaries/linux64/D.so")).unwrap(),
        support::binary()
    );
    assert_eq!(std::fs::read(&so).unwrap(), support::binary());
    // A truncated file and a missing manifest likewise.
    std::fs::write(entry.join("resources/readme.txt"), "res").unwrap();
    assert_eq!(
        read(&Fmu::open_with(&path, &cached(&cache)).unwrap()),
        "resource file"
    );
    std::fs::remove_file(entry.join("manifest.toml")).unwrap();
    assert_eq!(
        read(&Fmu::open_with(&path, &cached(&cache)).unwrap()),
        "resource file"
    );
    assert!(entry.join("manifest.toml").is_file());
    // A manifest that names a path outside the entry is a damaged entry, not an escape.
    let m = std::fs::read_to_string(entry.join("manifest.toml")).unwrap();
    std::fs::write(
        entry.join("manifest.toml"),
        m.replace("resources/readme.txt", "../../outside.txt"),
    )
    .unwrap();
    assert_eq!(
        read(&Fmu::open_with(&path, &cached(&cache)).unwrap()),
        "resource file"
    );
    // A FIFO or a symlink in place of a cached file: detected at once, not waited on or
    // followed.
    let res = entry.join("resources/readme.txt");
    std::fs::remove_file(&res).unwrap();
    assert!(
        std::process::Command::new("mkfifo")
            .arg(&res)
            .status()
            .unwrap()
            .success()
    );
    let (tx, rx) = mpsc::channel();
    let (p2, c2) = (path.clone(), cache.clone());
    std::thread::spawn(move || {
        let _ = tx.send(Fmu::open_with(&p2, &cached(&c2)).map(|f| read(&f)));
    });
    let got = rx
        .recv_timeout(Duration::from_secs(5))
        .expect("a FIFO in the cache was waited on");
    assert_eq!(got.unwrap(), "resource file");
    std::fs::remove_file(&res).unwrap();
    std::os::unix::fs::symlink("/etc/hostname", &res).unwrap();
    assert_eq!(
        read(&Fmu::open_with(&path, &cached(&cache)).unwrap()),
        "resource file"
    );
    assert!(
        !std::fs::symlink_metadata(&res)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert_eq!(cache_entries(&cache), entries);
}

#[test]
fn leftovers_of_a_crashed_extraction_are_never_used_and_cleaned_up() {
    let dir = TempDir::new().unwrap();
    let cache = dir.path().join("cache");
    std::fs::create_dir(&cache).unwrap();
    // What a process killed while extracting leaves: a staging folder, never the entry's name.
    let stale = cache.join(".tmp-crashed");
    std::fs::create_dir_all(stale.join("binaries/linux64")).unwrap();
    std::fs::write(stale.join("binaries/linux64/D.so"), b"half").unwrap();
    let fresh = cache.join(".tmp-running");
    std::fs::create_dir(&fresh).unwrap();
    let status = std::process::Command::new("touch")
        .args(["-d", "3 hours ago"])
        .arg(&stale)
        .status()
        .unwrap();
    assert!(status.success());
    let path = dahlquist(dir.path(), &[]);
    let fmu = Fmu::open_with(&path, &cached(&cache)).unwrap();
    assert_eq!(
        std::fs::read(fmu.extracted_dir().join("binaries/linux64/D.so")).unwrap(),
        support::binary()
    );
    let names = cache_entries(&cache);
    // The old leftover is gone; one still young may belong to a running process and stays.
    assert_eq!(names.len(), 2, "{names:?}");
    assert!(names.contains(&".tmp-running".to_string()), "{names:?}");
}

#[test]
fn concurrent_opens_share_one_entry() {
    let dir = TempDir::new().unwrap();
    let cache = dir.path().join("cache");
    let path = dahlquist(dir.path(), &[("resources/readme.txt", b"resource file")]);
    let barrier = std::sync::Barrier::new(8);
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..8)
            .map(|_| {
                s.spawn(|| {
                    barrier.wait();
                    let fmu = Fmu::open_with(&path, &cached(&cache)).unwrap();
                    assert!(fmu.warnings().is_empty(), "{:?}", fmu.warnings());
                    std::fs::read(fmu.extracted_dir().join("binaries/linux64/D.so")).unwrap()
                })
            })
            .collect();
        for h in handles {
            assert_eq!(h.join().unwrap(), support::binary());
        }
    });
    let names = cache_entries(&cache);
    assert_eq!(names.len(), 1, "one entry, no staging leftovers: {names:?}");
}

/// Run as a child process by the test below: opens the FMU through the cache, then dies.
#[test]
#[ignore = "a helper: run as a child process by a_process_that_crashes_..."]
fn crash_child() {
    let (Ok(fmu), Ok(cache)) = (
        std::env::var("EXTRACT_TEST_CRASH_FMU"),
        std::env::var("EXTRACT_TEST_CRASH_CACHE"),
    ) else {
        return; // not the child: nothing to do
    };
    let f = Fmu::open_with(Path::new(&fmu), &cached(Path::new(&cache))).unwrap();
    println!("extracted {}", f.extracted_dir().display());
    std::process::abort();
}

#[test]
fn a_process_that_crashes_with_the_fmu_open_leaves_the_cache_intact() {
    let dir = TempDir::new().unwrap();
    let cache = dir.path().join("cache");
    let path = dahlquist(dir.path(), &[("resources/readme.txt", b"resource file")]);
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "crash_child", "--ignored", "--nocapture"])
        .env("EXTRACT_TEST_CRASH_FMU", &path)
        .env("EXTRACT_TEST_CRASH_CACHE", &cache)
        .output()
        .unwrap();
    assert!(!out.status.success(), "the child was to abort");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout
        .lines()
        .find_map(|l| l.strip_prefix("extracted "))
        .unwrap_or_else(|| panic!("the child opened nothing: {stdout}"));
    // Its private folder is left behind (no destructor ran), the cache entry is whole.
    assert!(Path::new(line).join("modelDescription.xml").is_file());
    let fmu = Fmu::open_with(&path, &cached(&cache)).unwrap();
    assert!(fmu.warnings().is_empty(), "{:?}", fmu.warnings());
    assert_eq!(cache_entries(&cache).len(), 1);
    std::fs::remove_dir_all(line).unwrap();
}

#[test]
fn an_unusable_cache_costs_a_warning_not_the_run() {
    let dir = TempDir::new().unwrap();
    // A file where the cache folder should be.
    let cache = dir.path().join("cache");
    std::fs::write(&cache, b"not a folder").unwrap();
    let path = dahlquist(dir.path(), &[]);
    let fmu = Fmu::open_with(&path, &cached(&cache)).unwrap();
    assert_eq!(fmu.warnings().len(), 1, "{:?}", fmu.warnings());
    assert!(
        fmu.warnings()[0].starts_with("extraction cache"),
        "{:?}",
        fmu.warnings()
    );
    assert_eq!(
        std::fs::read(fmu.extracted_dir().join("binaries/linux64/D.so")).unwrap(),
        support::binary()
    );
}
