//! The front door under random input: mutated scenario files, `--set` values and checkpoint
//! bytes must give a scenario or an error, never a panic, an abort or a hang.
//!
//! Each target runs `RACEWAY_FUZZ_CASES` cases (1,500 by default, so that the suite stays short;
//! docs/validation.md gives the counts of the longer runs). The inputs are drawn from a fixed
//! seed, so a failure names a case that repeats.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sim::checkpoint;
use sim::scenario::parse_str;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

/// Longer than this for one case is a hang (the slowest valid parse takes milliseconds).
const HANG: Duration = Duration::from_secs(20);

fn cases() -> usize {
    std::env::var("RACEWAY_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1500)
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The shipped and the good test scenarios (not the sweep files, which `sweep` reads).
fn seeds() -> Vec<String> {
    let mut out = Vec::new();
    for dir in ["examples", "tests/scenarios/good"] {
        let mut paths: Vec<PathBuf> = std::fs::read_dir(root().join(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        paths.sort();
        for p in paths {
            let text = std::fs::read_to_string(&p).unwrap();
            if !text.lines().any(|l| l.trim_start().starts_with("base")) {
                out.push(text);
            }
        }
    }
    assert!(out.len() >= 10, "the seeds are the shipped scenarios");
    out
}

/// Values a careless or hostile user might give any key.
const VALUES: &[&str] = &[
    "0",
    "-0",
    "-1",
    "1",
    "3",
    "1e308",
    "1e-308",
    "1e400",
    "-1e400",
    "nan",
    "inf",
    "-inf",
    "1e-300",
    "-1e9",
    "18446744073709551616",
    "9223372036854775807",
    "4294967296",
    "0.5",
    "\"x\"",
    "\"\"",
    "[]",
    "[1.0]",
    "[0.0, 0.0, 0.0]",
    "[1e308, 1e308, 1e308]",
    "true",
    "{}",
    "[[1]]",
    "\"z-\"",
    "\"raceway\"",
    "1979-05-27",
];

/// Bytes that matter to TOML or to a reader of numbers.
const CHARS: &[char] = &[
    '[', ']', '{', '}', '=', '"', '\'', '#', '.', ',', '-', '+', 'e', '\n', ' ', '\0', '\\', '0',
    '9', 'é', '∞', '\u{feff}',
];

/// The dotted keys of a scenario text: `table.key` for each `key = value` line.
fn keys(text: &str) -> Vec<String> {
    let mut table = String::new();
    let mut out = Vec::new();
    for line in text.lines().map(str::trim) {
        if line.starts_with('[') {
            table = line.trim_matches(|c| c == '[' || c == ']').to_string();
        } else if let Some((k, _)) = line.split_once('=') {
            if !line.starts_with('#') && !table.is_empty() {
                out.push(format!("{table}.{}", k.trim()));
            }
        }
    }
    out
}

/// One to four random edits of `text`.
fn mutate(rng: &mut ChaCha8Rng, text: &str, keys: &[String]) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    for _ in 0..rng.gen_range(1..=4) {
        if lines.is_empty() {
            lines.push(String::new());
        }
        let i = rng.gen_range(0..lines.len());
        match rng.gen_range(0..8) {
            0 => {
                // A value replaced.
                if let Some((k, _)) = lines[i].split_once('=') {
                    lines[i] = format!("{k}= {}", VALUES[rng.gen_range(0..VALUES.len())]);
                }
            }
            1 => {
                lines.remove(i);
            }
            2 => {
                let l = lines[i].clone();
                lines.insert(i, l);
            }
            3 => {
                let j = rng.gen_range(0..lines.len());
                lines.swap(i, j);
            }
            4 => {
                let chars: Vec<char> = lines[i].chars().collect();
                let at = rng.gen_range(0..=chars.len());
                let c = CHARS[rng.gen_range(0..CHARS.len())];
                lines[i] = chars[..at]
                    .iter()
                    .chain([c].iter())
                    .chain(&chars[at..])
                    .collect();
            }
            5 => {
                let chars: Vec<char> = lines[i].chars().collect();
                lines[i] = chars[..rng.gen_range(0..=chars.len())].iter().collect();
            }
            6 => {
                // A known key in the wrong place.
                let k = &keys[rng.gen_range(0..keys.len())];
                let leaf = k.rsplit('.').next().unwrap();
                let v = VALUES[rng.gen_range(0..VALUES.len())];
                lines.insert(i, format!("{leaf} = {v}"));
            }
            _ => lines.truncate(i),
        }
    }
    lines.join("\n")
}

/// Random `--set KEY=VALUE` strings: mostly known keys, some malformed.
fn sets(rng: &mut ChaCha8Rng, keys: &[String]) -> Vec<String> {
    (0..rng.gen_range(1..=3))
        .map(|_| {
            let k = &keys[rng.gen_range(0..keys.len())];
            let v = VALUES[rng.gen_range(0..VALUES.len())];
            match rng.gen_range(0..6) {
                0 => k.clone(),
                1 => format!("{k}.x={v}"),
                2 => format!("={v}"),
                3 => format!("{k}=={v}"),
                _ => format!("{k}={v}"),
            }
        })
        .collect()
}

/// Runs `check` on every input, each on a worker thread, failing with the input on a panic or
/// a hang.
fn drive<T: Send + Clone + 'static>(
    inputs: impl Iterator<Item = T>,
    check: fn(&T),
    describe: fn(&T) -> String,
) -> usize {
    let (to_worker, jobs) = mpsc::channel::<T>();
    let (done, results) = mpsc::channel::<Result<(), String>>();
    let worker = std::thread::spawn(move || {
        for input in jobs {
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| check(&input)));
            let _ = done.send(r.map_err(|e| {
                e.downcast_ref::<String>()
                    .cloned()
                    .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default()
            }));
        }
    });
    let mut n = 0;
    for input in inputs {
        to_worker.send(input.clone()).unwrap();
        match results.recv_timeout(HANG) {
            Ok(Ok(())) => n += 1,
            Ok(Err(panic)) => panic!("case {n} panicked ({panic}) on {}", describe(&input)),
            Err(_) => panic!("case {n} took longer than {HANG:?} on {}", describe(&input)),
        }
    }
    drop(to_worker);
    worker.join().unwrap();
    n
}

#[test]
fn mutated_scenarios_and_sets_give_errors_not_panics() {
    let seeds = seeds();
    let keys: Vec<String> = seeds.iter().flat_map(|s| keys(s)).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(20261217);
    let n = cases();
    let inputs = (0..n).map(move |k| {
        let seed = &seeds[rng.gen_range(0..seeds.len())];
        let text = if k % 4 == 3 {
            seed.clone()
        } else {
            mutate(&mut rng, seed, &keys)
        };
        let sets = if k % 2 == 1 {
            sets(&mut rng, &keys)
        } else {
            Vec::new()
        };
        (text, sets)
    });
    let ran = drive(
        inputs,
        |(text, sets)| {
            // Only the outcome's kind matters: an error must carry a message.
            if let Err(e) = parse_str("fuzz.toml", text, sets) {
                assert!(!e.to_string().trim().is_empty());
            }
        },
        |input| format!("{input:?}"),
    );
    assert_eq!(ran, n);
}

/// A checkpoint of a short coupled run, as bytes.
fn checkpoint_bytes() -> Vec<u8> {
    let text = std::fs::read_to_string(root().join("tests/scenarios/good/tuyere-slot.toml"))
        .unwrap()
        .replace("end_time = ", "end_time = 0.002 #");
    let sc = parse_str("ck.toml", &text, &[]).unwrap_or_else(|e| panic!("{e}"));
    let prepared = sim::build::prepare(&sc).unwrap_or_else(|e| panic!("{e}"));
    let dir = std::env::temp_dir().join(format!("raceway-fuzz-ck-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let stop = std::sync::atomic::AtomicBool::new(false);
    sim::run::run(&sc, prepared, &dir, &mut |_| {}, &stop).unwrap_or_else(|e| panic!("{e}"));
    let bytes = std::fs::read(dir.join(checkpoint::FILE)).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    bytes
}

#[test]
fn damaged_checkpoints_give_errors_not_panics() {
    let good = checkpoint_bytes();
    let header = 24;
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let n = cases();
    let inputs = (0..n).map(move |k| {
        let mut b = good.clone();
        match rng.gen_range(0..4) {
            0 => {
                for _ in 0..rng.gen_range(1..=8) {
                    let i = rng.gen_range(0..b.len());
                    b[i] ^= 1 << rng.gen_range(0..8);
                }
            }
            1 => b.truncate(rng.gen_range(0..b.len())),
            2 => b.extend((0..rng.gen_range(1..64)).map(|_| rng.gen::<u8>())),
            _ => {
                let i = rng.gen_range(header..b.len());
                let len = rng.gen_range(1..=16).min(b.len() - i);
                rng.fill(&mut b[i..i + len]);
            }
        }
        // Half the damage is sealed with a fresh length and checksum, as a faulty writer would,
        // so that the decoder itself meets it.
        if k % 2 == 1 && b.len() >= header {
            let body_len = (b.len() - header) as u64;
            let crc = crc32fast::hash(&b[header..]);
            b[12..20].copy_from_slice(&body_len.to_le_bytes());
            b[20..24].copy_from_slice(&crc.to_le_bytes());
        }
        b
    });
    let ran = drive(
        inputs,
        |bytes| {
            let path = std::env::temp_dir().join(format!(
                "raceway-fuzz-{}-{:?}.bin",
                std::process::id(),
                std::thread::current().id()
            ));
            std::fs::write(&path, bytes).unwrap();
            if let Err(e) = checkpoint::read(&path, false) {
                assert!(!e.to_string().trim().is_empty());
            }
        },
        |b| format!("{} bytes (the case repeats from the fixed seed)", b.len()),
    );
    assert_eq!(ran, n);
}
