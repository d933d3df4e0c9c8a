//! Mutates the scene files in `scenes/` and counts what happens to each
//! mutant: accepted (parsed and validated), refused by the parser, refused
//! by validation, or a panic (must be 0). Accepted mutants are written and
//! read back (must be equal) and measured (must not panic).
//!
//! `cargo run -p particula-core --release --example fuzz_scenes -- [N] [SEED]`
//! (default N = 20 000 mutants, SEED = 1). Exits non-zero on a panic or a
//! round-trip mismatch.

use particula_core::rng::SplitMix64;
use particula_core::{measure, LoadError, Scene};
use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// Literals that replace a number: out of range, non-finite spellings,
/// beyond f32, tiny, negative, integer edges.
const NASTY: [&str; 14] = [
    "1e39",
    "1e400",
    "-1",
    "0",
    "1e-50",
    "NaN",
    "null",
    "4294967295",
    "4294967296",
    "1e20",
    "-1e300",
    "5e-324",
    "\"1\"",
    "[]",
];

fn pick(rng: &mut SplitMix64, n: usize) -> usize {
    (rng.range(0.0, n as f64) as usize).min(n.saturating_sub(1))
}

/// Byte ranges `(start, end)`.
type Spans = Vec<(usize, usize)>;

/// Byte ranges of the object keys (`"name":`) and numbers of `text`.
fn tokens(text: &[u8]) -> (Spans, Spans) {
    let (mut keys, mut numbers) = (Vec::new(), Vec::new());
    let mut i = 0;
    while i < text.len() {
        match text[i] {
            b'"' => {
                let end = text[i + 1..]
                    .iter()
                    .position(|&c| c == b'"')
                    .map_or(text.len(), |p| i + 1 + p);
                let after = text[end.min(text.len())..]
                    .iter()
                    .skip(1)
                    .find(|c| !c.is_ascii_whitespace());
                if after == Some(&b':') {
                    keys.push((i + 1, end));
                }
                i = end + 1;
            }
            b'-' | b'0'..=b'9' => {
                let end = text[i..]
                    .iter()
                    .position(|c| !matches!(c, b'-' | b'+' | b'.' | b'e' | b'E' | b'0'..=b'9'))
                    .map_or(text.len(), |p| i + p);
                numbers.push((i, end));
                i = end;
            }
            _ => i += 1,
        }
    }
    (keys, numbers)
}

fn mutate(rng: &mut SplitMix64, src: &[u8]) -> (Vec<u8>, &'static str) {
    let mut b = src.to_vec();
    let (keys, numbers) = tokens(&b);
    let kind = pick(rng, 6);
    let at = pick(rng, b.len().max(1));
    match kind {
        0 if !keys.is_empty() => {
            // Misspell a key: drop, double or swap a character.
            let (s, e) = keys[pick(rng, keys.len())];
            let i = s + pick(rng, (e - s).max(1));
            match pick(rng, 3) {
                0 if e > s + 1 => {
                    b.remove(i);
                }
                1 => b.insert(i, b[i.min(b.len() - 1)]),
                _ if i + 1 < e => b.swap(i, i + 1),
                _ => b.insert(i, b'x'),
            }
            (b, "misspelt key")
        }
        1 if !numbers.is_empty() => {
            let (s, e) = numbers[pick(rng, numbers.len())];
            let lit = NASTY[pick(rng, NASTY.len())];
            b.splice(s..e, lit.bytes());
            (b, "nasty number")
        }
        2 => {
            b.remove(at.min(b.len() - 1));
            (b, "deleted byte")
        }
        3 => {
            let c = b"{}[],:\"0123456789.-e \xff\xc3"[pick(rng, 22)];
            b.insert(at, c);
            (b, "inserted byte")
        }
        4 => {
            let end = (at + 1 + pick(rng, 40)).min(b.len());
            let run = b[at..end].to_vec();
            b.splice(at..at, run);
            (b, "duplicated run")
        }
        _ => {
            let end = (at + 1 + pick(rng, 40)).min(b.len());
            b.drain(at..end);
            (b, "deleted run")
        }
    }
}

#[derive(Default)]
struct Counts {
    accepted: usize,
    parse: usize,
    parse_with_hint: usize,
    encoding: usize,
    validation: usize,
    panics: usize,
    round_trip_mismatch: usize,
    fields: BTreeMap<String, usize>,
    kinds: BTreeMap<&'static str, [usize; 3]>,
}

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(20_000);
    let seed: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(1);
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes");
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(&dir)
        .expect("scenes/ directory")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .map(|p| {
            (
                p.display().to_string(),
                std::fs::read(&p).expect("readable scene file"),
            )
        })
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no scene files in {}", dir.display());
    // Panics are counted, not printed.
    std::panic::set_hook(Box::new(|_| {}));
    let mut rng = SplitMix64::new(seed);
    let mut c = Counts::default();
    for _ in 0..n {
        let (_, src) = &files[pick(&mut rng, files.len())];
        let (bytes, kind) = mutate(&mut rng, src);
        let outcome = catch_unwind(AssertUnwindSafe(|| match Scene::from_json_bytes(&bytes) {
            Err(LoadError::Parse { nearest, .. }) => Err((0, nearest.is_some(), String::new())),
            Err(_) => Err((1, false, String::new())),
            Ok(scene) => match scene.validate() {
                Err(e) => Err((2, false, format!("{} {}", e.item, e.field))),
                Ok(plan) => {
                    let x = &plan.scene().particles.positions;
                    let d = vec![glam::DVec3::ZERO; x.len()];
                    let _ = measure(&plan, x, &d).expect("buffers of the right length");
                    let text = scene.to_json().expect("an accepted scene writes");
                    Ok(Scene::from_json_str(&text).ok() == Some(scene))
                }
            },
        }));
        let k = c.kinds.entry(kind).or_default();
        match outcome {
            Err(_) => c.panics += 1,
            Ok(Ok(equal)) => {
                c.accepted += 1;
                k[0] += 1;
                if !equal {
                    c.round_trip_mismatch += 1;
                }
            }
            Ok(Err((0, hint, _))) => {
                c.parse += 1;
                k[1] += 1;
                c.parse_with_hint += usize::from(hint);
            }
            Ok(Err((1, ..))) => {
                c.encoding += 1;
                k[1] += 1;
            }
            Ok(Err((_, _, field))) => {
                c.validation += 1;
                k[2] += 1;
                *c.fields.entry(field).or_default() += 1;
            }
        }
    }
    let _ = std::panic::take_hook();
    println!(
        "{n} mutants of {} files in scenes/ (seed {seed})",
        files.len()
    );
    println!("  accepted (parsed and validated): {}", c.accepted);
    println!(
        "  refused by parse:                {} ({} unknown names with a nearest-name hint)",
        c.parse, c.parse_with_hint
    );
    println!("  refused as non-UTF-8:            {}", c.encoding);
    println!("  refused by validation:           {}", c.validation);
    println!("  panics:                          {}", c.panics);
    println!(
        "  round-trip mismatches:           {}",
        c.round_trip_mismatch
    );
    println!("  by mutation (accepted / parse / validation):");
    for (kind, [a, p, v]) in &c.kinds {
        println!("    {kind:<16} {a:>6} {p:>6} {v:>6}");
    }
    println!("  validation refusals by item and field:");
    for (field, count) in &c.fields {
        println!("    {field:<32} {count:>6}");
    }
    if c.panics > 0 || c.round_trip_mismatch > 0 {
        std::process::exit(1);
    }
}
