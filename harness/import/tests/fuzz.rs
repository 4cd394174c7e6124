//! A mutation fuzzer over the real modelDescriptions (copies in tests/data/, and the packaged
//! FMUs' when target/fmu has them): byte flips, truncation, element deletion and duplication,
//! long and hostile attribute values, deep nesting. Every mutant goes through the importer's
//! parse + check path (`read_model_description`, the error's message); every accepted one is
//! packed with a real binary, opened and rendered by `harness info`'s `info_text`. Each must
//! give `Ok` or a typed error, never a panic, and none may take more than a few seconds.
//!
//! Bounded by time: `FUZZ_SECONDS` (default 20). Seeded: `FUZZ_SEED` (default from the clock,
//! printed); a failure prints the seed, the case number, the mutations and the mutant, and
//! writes the mutant to a file.

mod support;

use std::io::Read;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::time::{Duration, Instant};

use fmi2_import::fmu::{Fmu, OpenOptions, read_model_description};

/// splitmix64: small, seedable, the same sequence everywhere.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const HOSTILE: &[&str] = &[
    "",
    "-1",
    "0",
    "4294967295",
    "4294967296",
    "-2147483649",
    "1e999",
    "-1e999",
    "1e-400",
    "NaN",
    "INF",
    "-0",
    "0x10",
    "true",
    "2",
    "x",
    "&amp;&lt;&gt;",
    "&#x10FFFF;",
    "&#1;",
    "&undefined;",
    "der(x,1)",
    "a.b[1,2].c",
    "2024-02-30T25:61:61Z",
    "parameter",
    "calculated",
    "continuous",
];

/// Byte ranges `[start, end)` of the elements of `x`: a start tag to its `/>` or its matching
/// end tag. One pass with a stack of open tags (a mutant may be megabytes long).
fn elements(x: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut open: Vec<(&[u8], usize)> = Vec::new();
    let mut i = 0;
    while let Some(off) = x[i..].iter().position(|&b| b == b'<') {
        let start = i + off;
        let Some(gt) = x[start..]
            .iter()
            .position(|&b| b == b'>')
            .map(|p| start + p)
        else {
            break;
        };
        i = gt + 1;
        let closing = x.get(start + 1) == Some(&b'/');
        let name_start = start + 1 + closing as usize;
        let name_end = x[name_start..gt]
            .iter()
            .position(|&b| matches!(b, b' ' | b'/' | b'\n' | b'\t' | b'\r'))
            .map_or(gt, |p| name_start + p);
        let name = &x[name_start..name_end];
        if name.is_empty() || !name[0].is_ascii_alphabetic() {
            continue; // comments, declarations, processing instructions
        }
        if closing {
            if let Some(pos) = open.iter().rposition(|(n, _)| *n == name) {
                let (_, s) = open[pos];
                open.truncate(pos);
                out.push((s, gt + 1));
            }
        } else if x[gt - 1] == b'/' {
            out.push((start, gt + 1));
        } else {
            open.push((name, start));
        }
    }
    out.sort();
    out
}

/// Byte ranges of the attribute values (between the quotes).
fn values(x: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while let Some(off) = x[i..].windows(2).position(|w| w == b"=\"") {
        let s = i + off + 2;
        let Some(len) = x[s..].iter().position(|&b| b == b'"') else {
            break;
        };
        out.push((s, s + len));
        i = s + len + 1;
    }
    out
}

fn splice(x: &mut Vec<u8>, range: (usize, usize), with: &[u8]) {
    x.splice(range.0..range.1, with.iter().copied());
}

/// Applies one to three mutations to `x`; returns their names.
fn mutate(rng: &mut Rng, x: &mut Vec<u8>) -> Vec<String> {
    let mut done = Vec::new();
    for _ in 0..1 + rng.below(3) {
        if x.is_empty() {
            break;
        }
        match rng.below(9) {
            0 => {
                let n = 1 + rng.below(8);
                for _ in 0..n {
                    let i = rng.below(x.len());
                    x[i] ^= 1 << rng.below(8);
                }
                done.push(format!("flip {n} bits"));
            }
            1 => {
                let i = rng.below(x.len());
                x[i] = rng.next() as u8;
                done.push(format!("byte {i} random"));
            }
            2 => {
                let at = rng.below(x.len());
                x.truncate(at);
                done.push(format!("truncate at {at}"));
            }
            3 | 4 => {
                let el = elements(x);
                if el.is_empty() {
                    continue;
                }
                let r = el[rng.below(el.len())];
                if rng.below(2) == 0 {
                    splice(x, r, b"");
                    done.push(format!("delete element {}..{}", r.0, r.1));
                } else {
                    let copy = x[r.0..r.1].to_vec();
                    splice(x, (r.1, r.1), &copy);
                    done.push(format!("duplicate element {}..{}", r.0, r.1));
                }
            }
            5 => {
                let v = values(x);
                if v.is_empty() {
                    continue;
                }
                let r = v[rng.below(v.len())];
                let h = HOSTILE[rng.below(HOSTILE.len())];
                splice(x, r, h.as_bytes());
                done.push(format!("value {}..{} = {h:?}", r.0, r.1));
            }
            6 => {
                let v = values(x);
                if v.is_empty() {
                    continue;
                }
                let r = v[rng.below(v.len())];
                let len = [1_000, 65_535, 65_536, 70_000, 300_000][rng.below(5)];
                let c = [b'a', b'9', b' ', b'.'][rng.below(4)];
                splice(x, r, &vec![c; len]);
                done.push(format!("value {}..{} = {len} x {:?}", r.0, r.1, c as char));
            }
            7 => {
                let el = elements(x);
                if el.is_empty() {
                    continue;
                }
                let r = el[rng.below(el.len())];
                let depth = [10, 63, 64, 65, 1_000, 100_000][rng.below(6)];
                let open = "<a>".repeat(depth);
                let close = "</a>".repeat(depth);
                splice(x, (r.1, r.1), close.as_bytes());
                splice(x, (r.0, r.0), open.as_bytes());
                done.push(format!("nest {}..{} {depth} deep", r.0, r.1));
            }
            _ => {
                // Swap two attribute values (a name into a number, a reference elsewhere).
                let v = values(x);
                if v.len() < 2 {
                    continue;
                }
                let (a, b) = (v[rng.below(v.len())], v[rng.below(v.len())]);
                if a == b {
                    continue;
                }
                let (first, second) = if a.0 < b.0 { (a, b) } else { (b, a) };
                if first.1 > second.0 {
                    continue;
                }
                let (fa, sb) = (x[first.0..first.1].to_vec(), x[second.0..second.1].to_vec());
                splice(x, second, &fa);
                splice(x, first, &sb);
                done.push(format!(
                    "swap values {}..{} and {}..{}",
                    first.0, first.1, second.0, second.1
                ));
            }
        }
    }
    done
}

/// The real descriptions: the checked-in copies, the packaged FMUs' when present, Dahlquist.
fn corpus() -> Vec<(String, Vec<u8>)> {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut out = Vec::new();
    for name in ["QuadController.xml", "Quadcopter.xml"] {
        out.push((
            format!("tests/data/{name}"),
            std::fs::read(here.join("tests/data").join(name)).unwrap(),
        ));
    }
    for name in ["QuadController.fmu", "Quadcopter.fmu"] {
        let p = here.join("../../target/fmu").join(name);
        let Ok(f) = std::fs::File::open(&p) else {
            continue;
        };
        let mut zip = zip::ZipArchive::new(f).unwrap();
        let mut xml = Vec::new();
        zip.by_name("modelDescription.xml")
            .unwrap()
            .read_to_end(&mut xml)
            .unwrap();
        out.push((format!("target/fmu/{name}"), xml));
    }
    out.push(("Dahlquist".into(), support::xml("D").into_bytes()));
    // Every seed itself is valid.
    for (name, xml) in &out {
        let text = std::str::from_utf8(xml).unwrap();
        if let Err(e) = read_model_description(name, text) {
            panic!("{name}: {e}");
        }
    }
    out
}

fn fail(seed: u64, case: u64, origin: &str, done: &[String], mutant: &[u8], what: &str) -> ! {
    let file = std::env::temp_dir().join(format!("fmi2-import-fuzz-{seed}-{case}.xml"));
    let _ = std::fs::write(&file, mutant);
    let shown = String::from_utf8_lossy(&mutant[..mutant.len().min(4000)]);
    panic!(
        "{what}\nFUZZ_SEED={seed}, case {case}, from {origin}, mutations {done:?}\nmutant written to {}\nmutant (first 4000 bytes):\n{shown}",
        file.display()
    );
}

#[test]
fn mutated_model_descriptions_never_panic() {
    let seconds: f64 = std::env::var("FUZZ_SECONDS")
        .ok()
        .map(|s| s.parse().expect("FUZZ_SECONDS: a number of seconds"))
        .unwrap_or(20.0);
    let seed: u64 = std::env::var("FUZZ_SEED")
        .ok()
        .map(|s| s.parse().expect("FUZZ_SEED: an unsigned integer"))
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .unwrap()
                .as_nanos() as u64
        });
    let in_flight = std::env::temp_dir().join(format!("fmi2-import-fuzz-{seed}-in-flight.xml"));
    println!(
        "fuzz: FUZZ_SEED={seed}, {seconds} s; the mutant in flight is in {} (and .txt)",
        in_flight.display()
    );
    let corpus = corpus();
    let dir = tempfile::tempdir().unwrap();
    let budget = Duration::from_secs_f64(seconds);
    let t0 = Instant::now();
    let mut rng = Rng(seed);
    let (mut cases, mut accepted, mut loaded, mut too_long) = (0u64, 0u64, 0u64, 0u64);
    let mut slowest = (Duration::ZERO, 0u64);
    // Panics are caught and reported with the mutant; the hook prints only where it was (a
    // panic that cannot unwind aborts, and this line is then all that is left of it).
    std::panic::set_hook(Box::new(|info| {
        eprintln!("fuzz: panic: {info}");
    }));
    while t0.elapsed() < budget {
        let case = cases;
        cases += 1;
        let (origin, seed_xml) = &corpus[rng.below(corpus.len())];
        let mut mutant = seed_xml.clone();
        let done = mutate(&mut rng, &mut mutant);
        // An abort cannot be caught: the mutant in flight is on disk first.
        let _ = std::fs::write(&in_flight, &mutant);
        let _ = std::fs::write(
            in_flight.with_extension("txt"),
            format!("FUZZ_SEED={seed}, case {case}, from {origin}, mutations {done:?}\n"),
        );
        let started = Instant::now();
        let text = String::from_utf8_lossy(&mutant).into_owned();
        let parsed =
            catch_unwind(|| read_model_description("fuzz", &text).map_err(|e| e.to_string()));
        let parsed = match parsed {
            Ok(r) => r,
            Err(p) => fail(seed, case, origin, &done, &mutant, &panic_text(&p)),
        };
        if let Ok((md, _warnings)) = parsed {
            accepted += 1;
            // Pack it with a real binary under its identifier and render `harness info`.
            let id = md.co_simulation.as_ref().unwrap().model_identifier.clone();
            // A zip entry name has at most 65535 bytes (and the zip writer panics beyond it);
            // no file system takes such a file name anyway.
            if id.len() > 255 {
                too_long += 1;
                continue;
            }
            let res = catch_unwind(AssertUnwindSafe(|| {
                let path = dir.path().join(format!("m{}.fmu", case % 4));
                let so = format!("binaries/linux64/{id}.so");
                support::write_zip(
                    &path,
                    &[
                        ("modelDescription.xml", text.as_bytes()),
                        (&so, support::binary()),
                    ],
                );
                match Fmu::open_with(&path, &OpenOptions::default()) {
                    Ok(fmu) => Some(fmi2_import::simulate::info_text(&fmu).len()),
                    Err(e) => {
                        let _ = e.to_string();
                        None
                    }
                }
            }));
            match res {
                Ok(Some(_)) => loaded += 1,
                Ok(None) => {}
                Err(p) => fail(seed, case, origin, &done, &mutant, &panic_text(&p)),
            }
        }
        let took = started.elapsed();
        if took > slowest.0 {
            slowest = (took, case);
        }
        if took > Duration::from_secs(5) {
            fail(
                seed,
                case,
                origin,
                &done,
                &mutant,
                &format!("took {took:?}"),
            );
        }
    }
    let _ = std::panic::take_hook();
    let _ = std::fs::remove_file(&in_flight);
    let _ = std::fs::remove_file(in_flight.with_extension("txt"));
    println!(
        "fuzz: {cases} mutants in {:.1} s, {accepted} accepted by the checks, {loaded} loaded and rendered ({too_long} with a modelIdentifier too long for a file name not packed); slowest {:?} (case {})",
        t0.elapsed().as_secs_f64(),
        slowest.0,
        slowest.1
    );
    assert!(cases > 0);
}

fn panic_text(p: &Box<dyn std::any::Any + Send>) -> String {
    let msg = p
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "(a panic without a message)".into());
    format!("panicked: {msg}")
}

#[test]
fn the_mutators_do_what_they_say() {
    let x = br#"<a x="1"><b y="2"/><a z="3"></a></a><c/>"#;
    let el = elements(x);
    let s = |r: (usize, usize)| std::str::from_utf8(&x[r.0..r.1]).unwrap().to_string();
    let got: Vec<String> = el.iter().map(|&r| s(r)).collect();
    assert_eq!(
        got,
        [
            r#"<a x="1"><b y="2"/><a z="3"></a></a>"#,
            r#"<b y="2"/>"#,
            r#"<a z="3"></a>"#,
            "<c/>"
        ]
    );
    let v: Vec<String> = values(x).iter().map(|&r| s(r)).collect();
    assert_eq!(v, ["1", "2", "3"]);
    // The same seed, the same mutants.
    let run = |seed| {
        let mut rng = Rng(seed);
        (0..50)
            .map(|_| {
                let mut m = x.to_vec();
                mutate(&mut rng, &mut m);
                m
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(run(7), run(7));
    assert_ne!(run(7), run(8));
}
