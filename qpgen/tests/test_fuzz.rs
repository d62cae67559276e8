//! Fuzzing over the whole generation path: parse, validate, generate, render, for every
//! method and scalar type. The property: every input ends in a clear error or in a solver
//! source that parses; never a panic and never a hang.
//!
//! Inputs are the example polytopes (`polytopes/`, `tests/fixtures/valid/`, the corpus),
//! mutated with a fixed-seed PRNG: random and extreme values (`1e-300`, `1e300`, subnormals,
//! `-0.0`) in `A`, `b`, the interior point and the weights; rows zeroed, duplicated, rescaled
//! by `1e-12` or `1e12` or deleted; vertex lists; bad versions, names and variables; fields of
//! the wrong type; and byte-level damage of the JSON text.
//!
//! `QPGEN_FUZZ_CASES` sets the number of inputs (default [`DEFAULT_CASES`], about a minute in a
//! debug build), `QPGEN_FUZZ_SEED` the seed, `QPGEN_FUZZ_THREADS` the worker threads and
//! `QPGEN_FUZZ_CASE_LIMIT_S` the seconds after which a case counts as a hang.
//! A failing input is printed and written to `<target>/tmp/fuzz-failures/`; once fixed, add it
//! to `tests/fuzz_corpus/`, whose files are replayed (all methods and scalars) on every run.
// Test code: the generator of random inputs converts counts to floats and exponents to i32
// on purpose, and the main loop is one long list of cases.
#![allow(
    clippy::cast_precision_loss,
    clippy::cast_possible_truncation,
    clippy::cast_possible_wrap,
    clippy::too_many_lines,
    clippy::unreadable_literal,
    clippy::single_match_else
)]

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use qpgen::math::geometry;
use qpgen::{Header, Method, Options, Scalar};
use serde_json::{json, Value};

/// Inputs of one default run: about a minute in a debug build on two cores.
const DEFAULT_CASES: usize = 500;
/// The default seed.
const DEFAULT_SEED: u64 = 0x5eed_f022;
/// Progress is printed every this many inputs.
const PROGRESS_EVERY: usize = 5000;
/// A case running longer than this (wall time) is a hang; `QPGEN_FUZZ_CASE_LIMIT_S` raises it
/// on a loaded machine.
const CASE_LIMIT_S: u64 = 10;
/// Explicit solvers are built up to this many regions in the fuzz loop (beyond: a clear
/// error), so that a case stays fast.
const FUZZ_MAX_REGIONS: usize = 200;
/// The explicit method is fuzzed up to this dimension (it is meant for small `n`).
const EXPLICIT_MAX_DIM: usize = 4;
/// Every this many successful generations, the source is also parsed with `syn::parse_file`.
const PARSE_EVERY: usize = 8;

const METHODS: [Method; 3] = [Method::ActiveSet, Method::Explicit, Method::InteriorPoint];
const SCALARS: [Scalar; 2] = [Scalar::F32, Scalar::F64];

/// splitmix64: a tiny, fixed PRNG, so that case `i` of seed `s` is the same input everywhere.
struct Rng(u64);

impl Rng {
    fn new(seed: u64, case: u64) -> Self {
        let mut rng = Rng(seed ^ case.wrapping_mul(0x9e37_79b9_7f4a_7c15));
        rng.next();
        rng
    }

    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (`n > 0`).
    fn below(&mut self, n: usize) -> usize {
        usize::try_from(self.next() % n as u64).unwrap()
    }

    fn chance(&mut self, one_in: usize) -> bool {
        self.below(one_in) == 0
    }

    /// Uniform in `[0, 1)`.
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }

    /// A number: extreme values often, else a random magnitude and sign.
    fn number(&mut self) -> f64 {
        const EXTREME: [f64; 16] = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            1e-300,
            -1e-300,
            1e300,
            -1e300,
            5e-324,
            2.2250738585072014e-308,
            f64::MAX,
            f64::MIN,
            1e-12,
            1e12,
            3.5e38,
            1e-40,
        ];
        if self.chance(3) {
            return *self.pick(&EXTREME);
        }
        let exponent = self.below(41) as i32 - 20;
        let sign = if self.chance(2) { -1.0 } else { 1.0 };
        sign * (0.1 + 9.9 * self.unit()) * 10f64.powi(exponent)
    }
}

fn num(v: f64) -> Value {
    serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number)
}

/// The rows of `key` (`A` or `vertices`) as a mutable array, if there are any.
fn rows_mut<'a>(file: &'a mut Value, key: &str) -> Option<&'a mut Vec<Value>> {
    file.get_mut(key)?
        .as_array_mut()
        .filter(|rows| !rows.is_empty())
}

/// A random entry of a random row of `key`.
fn entry_mut<'a>(rng: &mut Rng, file: &'a mut Value, key: &str) -> Option<&'a mut Value> {
    let rows = rows_mut(file, key)?;
    let i = rng.below(rows.len());
    let row = rows[i].as_array_mut().filter(|r| !r.is_empty())?;
    let k = rng.below(row.len());
    Some(&mut row[k])
}

fn vector_entry_mut<'a>(rng: &mut Rng, file: &'a mut Value, key: &str) -> Option<&'a mut Value> {
    let v = file
        .get_mut(key)?
        .as_array_mut()
        .filter(|v| !v.is_empty())?;
    let k = rng.below(v.len());
    Some(&mut v[k])
}

/// `A` if the file has rows there, else `vertices`.
fn rows_key(file: &Value) -> &'static str {
    if file
        .get("A")
        .and_then(Value::as_array)
        .is_some_and(|a| !a.is_empty())
    {
        "A"
    } else {
        "vertices"
    }
}

fn dim(file: &Value) -> usize {
    ["A", "vertices"]
        .iter()
        .find_map(|k| file.get(k)?.get(0)?.as_array().map(Vec::len))
        .unwrap_or(2)
}

/// Applies one structured mutation to `file`.
#[allow(clippy::too_many_lines)]
fn mutate(rng: &mut Rng, file: &mut Value) {
    let n = dim(file);
    match rng.below(20) {
        0 | 1 => {
            let v = rng.number();
            let key = rows_key(file);
            if let Some(e) = entry_mut(rng, file, key) {
                *e = num(v);
            }
        }
        2 => {
            let v = rng.number();
            if let Some(e) = vector_entry_mut(rng, file, "b") {
                *e = num(v);
            }
        }
        3 => {
            let v = rng.number();
            match vector_entry_mut(rng, file, "interior_point") {
                Some(e) => *e = num(v),
                None => {
                    let p: Vec<Value> = (0..n).map(|_| num(rng.number() * 1e-3)).collect();
                    file["interior_point"] = Value::Array(p);
                }
            }
        }
        4 => {
            let v = rng.number();
            match vector_entry_mut(rng, file, "weights") {
                Some(e) if rng.chance(2) => *e = num(v),
                _ => {
                    let w: Vec<Value> = (0..n)
                        .map(|_| num(rng.number().abs() + f64::from(u8::from(rng.chance(2)))))
                        .collect();
                    file["weights"] = Value::Array(w);
                }
            }
        }
        5 => {
            // Zero a row.
            if let Some(rows) = rows_mut(file, "A") {
                let i = rng.below(rows.len());
                if let Some(row) = rows[i].as_array_mut() {
                    for v in row.iter_mut() {
                        *v = num(0.0);
                    }
                }
            }
        }
        6 => {
            // Duplicate a row (with its b), possibly slightly perturbed.
            let i = match rows_mut(file, "A") {
                Some(rows) => rng.below(rows.len()),
                None => return,
            };
            let tweak = if rng.chance(2) { 1.0 } else { 1.0 + 1e-13 };
            let row = file["A"][i].clone();
            let row = match row.as_array() {
                Some(r) => Value::Array(
                    r.iter()
                        .map(|v| num(v.as_f64().unwrap_or(0.0) * tweak))
                        .collect(),
                ),
                None => row,
            };
            file["A"].as_array_mut().unwrap().push(row);
            let b = file.get("b").and_then(|b| b.get(i)).cloned();
            if let (Some(bv), Some(arr)) = (b, file.get_mut("b").and_then(Value::as_array_mut)) {
                arr.push(bv);
            }
        }
        7 => {
            // Rescale a row and its b by 1e-12 or 1e12.
            let factor = *rng.pick(&[1e-12, 1e12, 1e-200, 1e200]);
            let i = match rows_mut(file, "A") {
                Some(rows) => rng.below(rows.len()),
                None => return,
            };
            if let Some(row) = file["A"][i].as_array_mut() {
                for v in row {
                    *v = num(v.as_f64().unwrap_or(0.0) * factor);
                }
            }
            if let Some(b) = file.get_mut("b").and_then(|b| b.get_mut(i)) {
                *b = num(b.as_f64().unwrap_or(0.0) * factor);
            }
        }
        8 => {
            // Delete a row (from A and b, or from one of them only).
            let key = rows_key(file);
            let Some(rows) = rows_mut(file, key) else {
                return;
            };
            let i = rng.below(rows.len());
            rows.remove(i);
            if rng.chance(4) {
                return;
            }
            if let Some(b) = file.get_mut("b").and_then(Value::as_array_mut) {
                if i < b.len() {
                    b.remove(i);
                }
            }
        }
        9 => {
            // A vertex list instead of the inequalities.
            let count = n + 1 + rng.below(10);
            let scale = if rng.chance(4) {
                rng.number().abs()
            } else {
                1.0
            };
            let vs: Vec<Value> = (0..count)
                .map(|_| {
                    Value::Array(
                        (0..n)
                            .map(|_| num(scale * (2.0 * rng.unit() - 1.0)))
                            .collect(),
                    )
                })
                .collect();
            let obj = file.as_object_mut().unwrap();
            obj.remove("A");
            obj.remove("b");
            obj.remove("interior_point");
            obj.insert("vertices".into(), Value::Array(vs));
        }
        10 => {
            let version = rng
                .pick(&[
                    json!(0),
                    json!(1),
                    json!(2),
                    json!(-1),
                    json!(1e10),
                    json!("1"),
                    json!(null),
                    json!(4_294_967_296u64),
                ])
                .clone();
            file["version"] = version;
        }
        11 => {
            let name = rng
                .pick(&[
                    json!(""),
                    json!("fn"),
                    json!("self"),
                    json!("_"),
                    json!("123abc"),
                    json!("Übergröße ✓"),
                    json!("a\u{0}b"),
                    json!("r#match"),
                    json!("x".repeat(300)),
                    json!(42),
                    json!(null),
                ])
                .clone();
            file["name"] = name;
        }
        12 => {
            let names = match rng.below(4) {
                0 => json!(["x"]),
                1 => json!(vec!["same"; n]),
                2 => json!(vec![""; n]),
                _ => json!((0..n).map(|i| format!("\"q{i}\\")).collect::<Vec<_>>()),
            };
            file["variables"] = names;
        }
        13 => {
            // Remove a field, or add an unknown one.
            let obj = file.as_object_mut().unwrap();
            if rng.chance(3) {
                obj.insert("colour".into(), json!("red"));
            } else if !obj.is_empty() {
                let key = obj.keys().nth(rng.below(obj.len())).unwrap().clone();
                obj.remove(&key);
            }
        }
        14 => {
            // A row one entry too short or too long.
            let key = rows_key(file);
            if let Some(rows) = rows_mut(file, key) {
                let i = rng.below(rows.len());
                if let Some(row) = rows[i].as_array_mut() {
                    if rng.chance(2) {
                        row.pop();
                    } else {
                        row.push(num(1.0));
                    }
                }
            }
        }
        15 => {
            // A value of the wrong type.
            let key = *rng.pick(&["A", "b", "weights", "interior_point", "vertices", "unit"]);
            let value = rng
                .pick(&[
                    json!("1.0"),
                    json!(1),
                    json!([]),
                    json!([[]]),
                    json!({}),
                    json!(true),
                ])
                .clone();
            file[key] = value;
        }
        16 => {
            // Every b scaled: a polytope far from or near the origin, huge or tiny.
            let factor = rng.number();
            if let Some(b) = file.get_mut("b").and_then(Value::as_array_mut) {
                for v in b {
                    *v = num(v.as_f64().unwrap_or(0.0) * factor);
                }
            }
        }
        17 => {
            // The interior point moved onto, or just off, a facet; or far away.
            let factor = *rng.pick(&[0.0, 1e300, -1e300, 1e-300]);
            if let Some(p) = file.get_mut("interior_point").and_then(Value::as_array_mut) {
                for v in p {
                    *v = num(v.as_f64().unwrap_or(0.0) * factor + factor);
                }
            }
        }
        18 => {
            // Extreme weights: the issue's pattern, and neighbours of the limit.
            let w: Vec<Value> = (0..n)
                .map(|k| {
                    let v = *rng.pick(&[1e-300, 1e300, 1.0, 1e-6, 1e6, 1e-12, 5e-324, 1e-20]);
                    num(v * (1.0 + k as f64 * 1e-3))
                })
                .collect();
            file["weights"] = Value::Array(w);
        }
        _ => {
            // Many random entries at once.
            for _ in 0..=rng.below(5) {
                let v = rng.number();
                if let Some(e) = entry_mut(rng, file, "A") {
                    *e = num(v);
                }
            }
        }
    }
}

/// Byte-level damage of the JSON text.
fn damage(rng: &mut Rng, text: &mut Vec<u8>) {
    const TOKENS: [&[u8]; 10] = [
        b"NaN",
        b"Infinity",
        b"-Infinity",
        b"1e999",
        b"-0",
        b"\xef\xbb\xbf",
        b"\xff",
        b"[[[[[[[[[[",
        b"\"\\u0000\"",
        b"4.9e-324",
    ];
    for _ in 0..=rng.below(3) {
        let at = rng.below(text.len() + 1);
        match rng.below(5) {
            0 => text.truncate(at),
            1 if at < text.len() => text[at] = u8::try_from(rng.below(256)).unwrap(),
            2 if at < text.len() => {
                text.remove(at);
            }
            3 => {
                let token = rng.pick(&TOKENS);
                text.splice(at..at, token.iter().copied());
            }
            _ => {
                // Replace a number with a token (a number starts after ':', '[' or ',').
                if let Some(pos) = text[at.min(text.len())..]
                    .iter()
                    .position(u8::is_ascii_digit)
                {
                    let start = at + pos;
                    let end = text[start..]
                        .iter()
                        .position(|c| !(c.is_ascii_digit() || b".eE-+".contains(c)))
                        .map_or(text.len(), |e| start + e);
                    let token = rng.pick(&TOKENS);
                    text.splice(start..end, token.iter().copied());
                }
            }
        }
    }
}

fn manifest_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The JSON files of `dir`, sorted.
fn json_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    files
}

/// The seed files: every example polytope, the valid fixtures and the corpus.
fn seeds() -> Vec<(String, Value)> {
    let root = manifest_dir();
    let mut files = json_files(&root.join("../polytopes"));
    files.extend(json_files(&root.join("tests/fixtures/valid")));
    files.extend(json_files(&root.join("tests/fuzz_corpus")));
    files
        .iter()
        .map(|p| {
            let text = std::fs::read_to_string(p).unwrap();
            let value: Value = serde_json::from_str(&text).unwrap();
            (p.file_name().unwrap().to_string_lossy().into_owned(), value)
        })
        .collect()
}

/// Case `index`: the input text and the options it is generated with.
fn input(seeds: &[(String, Value)], seed: u64, index: usize) -> (Vec<u8>, Options) {
    let mut rng = Rng::new(seed, index as u64);
    let (_, base) = rng.pick(seeds);
    let mut file = base.clone();
    // Most cases get one or two mutations; some none (the seeds themselves, all options).
    let mutations = match rng.below(8) {
        0 => 0,
        1..=4 => 1,
        5 | 6 => 2,
        _ => 3 + rng.below(4),
    };
    for _ in 0..mutations {
        mutate(&mut rng, &mut file);
    }
    let mut text = serde_json::to_vec(&file).unwrap();
    if rng.chance(6) {
        damage(&mut rng, &mut text);
    }
    let mut options = Options::default()
        .method(*rng.pick(&METHODS))
        .scalar(*rng.pick(&SCALARS))
        .worst_case_points(0)
        .max_regions(FUZZ_MAX_REGIONS);
    if rng.chance(10) {
        options = options.module_name(
            *rng.pick(&["", "fn", "solver", "_", "9lives", "a b", "r#x", "é", "self"]),
        );
    }
    if rng.chance(10) {
        options = options.max_iterations(*rng.pick(&[0, 1, 3, u32::MAX]));
    }
    (text, options)
}

/// How one input ended.
#[derive(Debug, PartialEq, Eq)]
enum Outcome {
    /// Rejected by `parse_str` or `validate`.
    Rejected,
    /// Valid, but the options do not fit it.
    OptionsError,
    /// A solver source was rendered.
    Generated,
}

/// Runs one input through the whole path, as the CLI does. Errors are outcomes; a broken
/// property (an empty error message, a source that does not parse) panics.
fn run_case(text: &[u8], options: &Options, parse_source: bool) -> Outcome {
    let path = Path::new("fuzz.json");
    let Ok(text) = std::str::from_utf8(text) else {
        // `qpgen::read` rejects such files as IO errors before parsing.
        return Outcome::Rejected;
    };
    let file = match qpgen::parse_str(text, path) {
        Ok(file) => file,
        Err(e) => {
            assert!(!e.to_string().is_empty());
            return Outcome::Rejected;
        }
    };
    let poly = match qpgen::validate(&file, path) {
        Ok(poly) => poly,
        Err(e) => {
            let message = e.to_string();
            assert!(message.starts_with("fuzz.json: "), "{message}");
            return Outcome::Rejected;
        }
    };
    if parse_source {
        // What `qpgen check` prints besides: vertices, active counts and the volume.
        let normals: Vec<Vec<f64>> = poly.rows.iter().map(|r| r.normal.clone()).collect();
        let offsets: Vec<f64> = poly.rows.iter().map(|r| r.offset).collect();
        if let Some(vertices) = geometry::vertices(&normals, &offsets, &poly.center) {
            let _ = geometry::active_counts(&normals, &offsets, &poly.center, &vertices);
            let _ = geometry::volume(&normals, &offsets, &poly.center, &vertices);
        }
    }
    if options.method_kind() == Method::Explicit && poly.dim > EXPLICIT_MAX_DIM {
        // The explicit method is meant for small n: its region tree (vertex enumeration of
        // clipped regions over row subsets) grows quickly beyond n = 4.
        return Outcome::OptionsError;
    }
    let tokens = match qpgen::generate(&poly, options) {
        Ok(tokens) => tokens,
        Err(e) => {
            assert!(
                matches!(e, qpgen::Error::Options(_)),
                "generation failed with {e:?}"
            );
            return Outcome::OptionsError;
        }
    };
    let report = qpgen::worst_case(&poly, options)
        .expect("the worst-case report of a solver that generated")
        .lines();
    let command = qpgen::regenerate_command("fuzz.json", None, options);
    let source = qpgen::render(
        &tokens,
        &Header {
            source: "fuzz.json",
            command: &command,
            report: &report,
        },
    )
    .expect("the generated tokens render");
    assert!(source.contains("pub fn project("));
    if parse_source {
        syn::parse_file(&source).expect("the rendered source parses as a Rust file");
    }
    Outcome::Generated
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic with a non-string payload".into())
}

fn env_number(name: &str, default: u64) -> u64 {
    std::env::var(name).map_or(default, |v| {
        let v = v.trim();
        v.strip_prefix("0x")
            .map_or_else(|| v.parse(), |hex| u64::from_str_radix(hex, 16))
            .unwrap_or_else(|_| panic!("{name}={v:?} is not a number"))
    })
}

/// Writes a failing input where it can be picked up for the corpus.
fn save_failure(index: usize, text: &[u8]) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz-failures");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("case-{index}.json"));
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn fuzzed_files_end_in_an_error_or_a_solver() {
    let cases = usize::try_from(env_number("QPGEN_FUZZ_CASES", DEFAULT_CASES as u64)).unwrap();
    let seed = env_number("QPGEN_FUZZ_SEED", DEFAULT_SEED);
    let case_limit = Duration::from_secs(env_number("QPGEN_FUZZ_CASE_LIMIT_S", CASE_LIMIT_S));
    let threads = usize::try_from(env_number(
        "QPGEN_FUZZ_THREADS",
        std::thread::available_parallelism().map_or(1, |n| n.get().min(2)) as u64,
    ))
    .unwrap()
    .max(1);
    let seeds = seeds();
    // Panics are caught and reported with their input; the default hook's lines would only
    // repeat them.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));

    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let running: Vec<Mutex<Option<(usize, Instant)>>> =
        (0..threads).map(|_| Mutex::new(None)).collect();
    let failures: Mutex<Vec<(usize, String)>> = Mutex::new(Vec::new());
    let counts: Mutex<[usize; 3]> = Mutex::new([0; 3]);
    let generated_count = AtomicUsize::new(0);
    let start = Instant::now();
    let mut hung = None;
    std::thread::scope(|scope| {
        for slot in &running {
            let (next, stop, failures, counts, seeds, generated_count) =
                (&next, &stop, &failures, &counts, &seeds, &generated_count);
            scope.spawn(move || loop {
                let index = next.fetch_add(1, Ordering::Relaxed);
                if index >= cases || stop.load(Ordering::Relaxed) {
                    return;
                }
                let (text, options) = input(seeds, seed, index);
                *slot.lock().unwrap() = Some((index, Instant::now()));
                let parse = generated_count.load(Ordering::Relaxed) % PARSE_EVERY == 0;
                let result = catch_unwind(AssertUnwindSafe(|| run_case(&text, &options, parse)));
                *slot.lock().unwrap() = None;
                match result {
                    Ok(outcome) => {
                        let k = match outcome {
                            Outcome::Rejected => 0,
                            Outcome::OptionsError => 1,
                            Outcome::Generated => {
                                generated_count.fetch_add(1, Ordering::Relaxed);
                                2
                            }
                        };
                        counts.lock().unwrap()[k] += 1;
                    }
                    Err(payload) => {
                        let message = format!(
                            "panic: {} (options {options:?}; input saved to {})",
                            panic_message(payload.as_ref()),
                            save_failure(index, &text).display()
                        );
                        failures.lock().unwrap().push((index, message));
                    }
                }
            });
        }
        // Watch for hangs: a case that runs too long cannot be interrupted, so report it and
        // stop the run (the hung thread is left behind when the test process exits).
        let mut reported = 0;
        while next.load(Ordering::Relaxed) < cases + threads && hung.is_none() {
            std::thread::sleep(Duration::from_millis(50));
            let done = next.load(Ordering::Relaxed).min(cases);
            if done >= reported + PROGRESS_EVERY {
                reported = done - done % PROGRESS_EVERY;
                eprintln!(
                    "fuzz: {reported} inputs started in {:.0} s, {} failures so far",
                    start.elapsed().as_secs_f64(),
                    failures.lock().unwrap().len()
                );
            }
            for slot in &running {
                if let Some((index, since)) = *slot.lock().unwrap() {
                    if since.elapsed() > case_limit {
                        hung = Some(index);
                    }
                }
            }
            if running.iter().all(|s| s.lock().unwrap().is_none())
                && next.load(Ordering::Relaxed) >= cases
            {
                break;
            }
        }
        if let Some(index) = hung {
            stop.store(true, Ordering::Relaxed);
            let (text, options) = input(&seeds, seed, index);
            let saved = save_failure(index, &text);
            let _ = std::panic::take_hook();
            panic!(
                "case {index} (seed {seed:#x}) ran longer than {case_limit:?}: a hang \
                 (options {options:?}; input saved to {})",
                saved.display()
            );
        }
    });
    std::panic::set_hook(hook);
    let [rejected, options_errors, generated] = *counts.lock().unwrap();
    let failures = failures.into_inner().unwrap();
    eprintln!(
        "fuzz: {cases} inputs (seed {seed:#x}, {threads} threads) in {:.1} s: {rejected} \
         rejected, {options_errors} option errors, {generated} solvers generated, {} failures",
        start.elapsed().as_secs_f64(),
        failures.len()
    );
    if !failures.is_empty() {
        let mut report = failures;
        report.sort();
        let shown: Vec<String> = report
            .iter()
            .take(10)
            .map(|(i, m)| format!("case {i}: {m}"))
            .collect();
        panic!(
            "{} of {cases} inputs failed (seed {seed:#x}):\n{}",
            report.len(),
            shown.join("\n")
        );
    }
    // The mutations must leave enough valid files for the generators to be exercised.
    assert!(
        cases < 100 || generated * 20 >= cases,
        "only {generated} of {cases} inputs generated a solver"
    );
}

/// Every input that once failed, for every method and scalar type, with the full source
/// parsed: still an error or a solver, never a panic.
#[test]
fn corpus_inputs_end_in_an_error_or_a_solver() {
    let files = json_files(&manifest_dir().join("tests/fuzz_corpus"));
    assert!(!files.is_empty(), "tests/fuzz_corpus is empty");
    for file in &files {
        let text = std::fs::read(file).unwrap();
        for method in METHODS {
            for scalar in SCALARS {
                let options = Options::default()
                    .method(method)
                    .scalar(scalar)
                    .worst_case_points(0);
                let result = catch_unwind(|| run_case(&text, &options, true));
                assert!(
                    result.is_ok(),
                    "{} ({method:?}, {scalar:?}) panicked",
                    file.display()
                );
            }
        }
    }
}

/// The issue's file: accepted by nothing, with the weights named as the reason.
#[test]
fn extreme_weights_are_a_validation_error() {
    let path = manifest_dir().join("tests/fuzz_corpus/pyramid_apex.json");
    let file = qpgen::read(&path).unwrap();
    let err = qpgen::validate(&file, &path).unwrap_err();
    let message = err.to_string();
    assert!(
        message.contains("weights: the dynamic range is too large"),
        "{message}"
    );
}

/// A polytope whose right-hand sides fit `f64` but overflow `f32` (validation's LPs do not
/// reach such sizes, so the rows are scaled after it): an options error naming the constant,
/// for every method, instead of a panic in a literal.
#[test]
fn constants_beyond_f32_are_an_options_error() {
    let text = r#"{"A": [[1, 0], [0, 1], [-1, 0], [0, -1]], "b": [1, 1, 1, 1]}"#;
    let path = Path::new("box.json");
    let mut poly = qpgen::validate(&qpgen::parse_str(text, path).unwrap(), path).unwrap();
    for row in &mut poly.rows {
        row.offset *= 1e39;
    }
    for method in METHODS {
        let options = Options::default()
            .method(method)
            .scalar(Scalar::F32)
            .worst_case_points(0);
        let err = qpgen::generate(&poly, &options).unwrap_err();
        assert!(matches!(err, qpgen::Error::Options(_)), "{err:?}");
        assert_eq!(
            err.to_string(),
            "invalid options: B[0] (row A[0]): 1e39 overflows f32 (the polytope's \
             coordinates are too large for this scalar type)"
        );
    }
    // Scaled down instead, the tolerances would be flushed to zero.
    for row in &mut poly.rows {
        row.offset *= 1e-78;
    }
    poly.center = vec![0.0; 2];
    let err = qpgen::generate(&poly, &Options::default().scalar(Scalar::F32)).unwrap_err();
    assert!(
        err.to_string().contains("below the smallest normal f32"),
        "{err}"
    );
}

/// A small sample of fuzzed inputs that generate: their sources parse as Rust files.
#[test]
fn sampled_generated_sources_parse() {
    let seeds = seeds();
    let mut parsed = 0;
    for index in 0..2000 {
        let (text, options) = input(&seeds, DEFAULT_SEED ^ 1, index);
        if run_case(&text, &options, true) == Outcome::Generated {
            parsed += 1;
            if parsed == 12 {
                return;
            }
        }
    }
    panic!("only {parsed} of 2000 inputs generated a solver");
}
