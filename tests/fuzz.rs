//! Fuzzing the three parsers of user input (issue 13): the scene loader with its validator,
//! the parameter-file readers (text and YAML) and the speed-range parser, on mutated copies of
//! the shipped scenes and the parameter files the tests use.
//!
//! The evidence is two invariants that hold whatever the input: no parse panics (each runs
//! under `catch_unwind`; a panic fails the test and prints the seed, the case number and the
//! input), and nothing accepted holds a non-finite number (every float of an accepted scene,
//! every parameter and uncertainty of an accepted bicycle; every speed of an accepted range is
//! finite, at most STOP and increasing).
//!
//! Deterministic: case `i` is generated from its own generator seeded by `SEED` and `i`, so a
//! failure is reproduced by its case number alone.

use bikecheck::bicycle::{params_file, presets, Bicycle, PARAMETER_KEYS};
use bikecheck::range::parse_speed_range;
use bikecheck::scene;
use std::panic::{catch_unwind, AssertUnwindSafe};

const SEED: u64 = 0x6b69_6b65_6368_6b21;
const SCENE_CASES: usize = 40_000;
const PARAMS_CASES: usize = 40_000;
const RANGE_CASES: usize = 30_000;

/// SplitMix64 (Steele, Lea & Flood 2014): small, fast, and good enough to pick mutations.
struct Rng(u64);

impl Rng {
    fn for_case(stream: u64, case: usize) -> Rng {
        let mut r = Rng(SEED ^ stream.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ case as u64);
        r.next();
        r
    }
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in 0..n (n > 0).
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

/// What the mutations insert: extreme numbers and the characters of each grammar.
const TOKENS: &[&str] = &[
    "1e308",
    "-1e308",
    "1e309",
    "-0",
    "-0.0",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "+inf",
    "1e-300",
    "5e-324",
    "0",
    "-1",
    "1e16",
    "0.5",
    "\n",
    "=",
    "[",
    "]",
    "[[",
    "\"",
    "'",
    "#",
    ":",
    ",",
    "{",
    "}",
    "+/-",
    "+/--",
    ".",
    "_",
    " ",
    "\t",
    "\u{feff}",
    "é",
    "\r\n",
    "true",
    "w",
    "mB",
    "bicycle",
    "overrides",
    "initial",
    "speed",
    "dt",
    "friction",
    "values:",
    "  ",
];

/// One random edit of `text`: a byte flipped, a token inserted or put in place of a number,
/// a span deleted, a line duplicated or two lines swapped.
fn mutate_once(rng: &mut Rng, text: &mut Vec<u8>) {
    let n = text.len();
    match rng.below(7) {
        0 if n > 0 => {
            let i = rng.below(n);
            text[i] ^= 1 << rng.below(8);
        }
        1 => {
            let i = rng.below(n + 1);
            let t = rng.pick(TOKENS).as_bytes();
            text.splice(i..i, t.iter().copied());
        }
        2 if n > 0 => {
            let i = rng.below(n);
            let len = 1 + rng.below(16.min(n - i));
            text.drain(i..i + len);
        }
        3 => {
            // A number (a run of digits, '.', 'e', '-') replaced by a token.
            let starts: Vec<usize> = (0..n)
                .filter(|&i| text[i].is_ascii_digit() && (i == 0 || !text[i - 1].is_ascii_digit()))
                .collect();
            if let Some(&i) = starts.get(rng.below(starts.len().max(1))) {
                let end = (i..n)
                    .find(|&j| !(text[j].is_ascii_digit() || b".eE-+".contains(&text[j])))
                    .unwrap_or(n);
                let t = rng.pick(&TOKENS[..16]).as_bytes();
                text.splice(i..end, t.iter().copied());
            }
        }
        4 | 5 => {
            let lines: Vec<Vec<u8>> = text.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect();
            if lines.len() < 2 {
                return;
            }
            let mut lines = lines;
            let a = rng.below(lines.len());
            let b = rng.below(lines.len());
            if rng.below(2) == 0 {
                let dup = lines[a].clone();
                lines.insert(b, dup);
            } else {
                lines.swap(a, b);
            }
            *text = lines.join(&b'\n');
        }
        _ => {
            let i = rng.below(n + 1);
            text.truncate(i.max(n.saturating_sub(8)));
        }
    }
}

/// `seed` with 1 to 4 random edits, as text (invalid UTF-8 replaced, as a reader would).
fn mutate(rng: &mut Rng, seed: &str) -> String {
    let mut bytes = seed.as_bytes().to_vec();
    for _ in 0..1 + rng.below(4) {
        mutate_once(rng, &mut bytes);
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

/// Run `f`; a panic fails the test with the case and its input.
fn no_panic<T>(what: &str, case: usize, input: &str, f: impl FnOnce() -> T) -> T {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(v) => v,
        Err(_) => panic!("{what} panicked on case {case} (seed {SEED:#x}); input:\n{input:?}"),
    }
}

/// Every float in a TOML value (a serialised scene), with its dotted path.
fn floats(v: &toml::Value, path: &str, out: &mut Vec<(String, f64)>) {
    match v {
        toml::Value::Float(x) => out.push((path.to_string(), *x)),
        toml::Value::Table(t) => {
            for (k, x) in t {
                floats(x, &format!("{path}.{k}"), out);
            }
        }
        toml::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                floats(x, &format!("{path}[{i}]"), out);
            }
        }
        _ => {}
    }
}

fn assert_finite_bicycle(b: &Bicycle, case: usize, input: &str) {
    for key in PARAMETER_KEYS {
        let v = b.get(key).unwrap();
        assert!(
            v.is_finite(),
            "case {case}: accepted bicycle has {key} = {v}; input:\n{input:?}"
        );
    }
}

/// The parameter files the tests read: each preset written by bikecheck, the benchmark in
/// BicycleParameters' own layout (comments, uncertainties, averaged values, redundant and
/// ignored keys), and as a YAML parameter set.
fn parameter_seeds() -> Vec<(String, bool)> {
    let mut out: Vec<(String, bool)> = presets::PRESET_NAMES
        .iter()
        .map(|n| (params_file::to_text(&presets::by_name(n).unwrap()), false))
        .collect();
    let b = presets::benchmark();
    let mut bp = String::from("# BicycleParameters-style file\n");
    for key in PARAMETER_KEYS {
        let v = b.get(key).unwrap();
        match key {
            "mB" => bp.push_str(&format!("{key} = {v}+/-0.5, {v}+/-0.7 # two weighings\n")),
            "IRxx" => bp.push_str(&format!("{key} = {v}+/-0.001\nIRzz = {v}+/-0.001\n")),
            _ => bp.push_str(&format!("{key} = {v}+/-0.0\n")),
        }
    }
    bp.push_str("yB = 0.0\nmG = 2.0\nv = 5.0\n");
    out.push((bp, false));
    let mut yaml = String::from(
        "parameterization: benchmark\nparameters: fuzz\ndescription: |\n  a block\n  scalar\nvalues:\n",
    );
    for key in PARAMETER_KEYS {
        yaml.push_str(&format!("  {key}: {}\n", b.get(key).unwrap()));
    }
    out.push((yaml, true));
    out
}

#[test]
fn mutated_scenes_parameter_files_and_ranges_never_panic_or_accept_non_finite_values() {
    let started = std::time::Instant::now();
    let base = tempfile::tempdir().unwrap();
    // Scene seeds: the shipped scenes (sweep files are scenes' siblings, not scenes).
    let scenes: Vec<&str> = scene::EMBEDDED.iter().map(|(_, t)| *t).collect();
    let mut accepted_scenes = 0;
    for case in 0..SCENE_CASES {
        let mut rng = Rng::for_case(1, case);
        let seed = scenes[rng.below(scenes.len())];
        let input = mutate(&mut rng, seed);
        let loaded = no_panic("scene::parse", case, &input, || {
            scene::parse(&input, "fuzz.toml", base.path())
        });
        let Ok(loaded) = loaded else { continue };
        accepted_scenes += 1;
        let value = toml::Value::try_from(&loaded.scene).expect("a scene serialises");
        let mut found = Vec::new();
        floats(&value, "scene", &mut found);
        for (path, x) in found {
            assert!(
                x.is_finite(),
                "case {case}: accepted scene has {path} = {x}; input:\n{input:?}"
            );
        }
        let b = no_panic("LoadedScene::bicycle", case, &input, || loaded.bicycle())
            .expect("an accepted scene's bicycle resolves");
        assert_finite_bicycle(&b, case, &input);
        no_panic(
            "the scene's plausibility and engine checks",
            case,
            &input,
            || {
                let _ = loaded.implausible();
                let _ = loaded.check_engine(&b);
            },
        );
    }

    let params = parameter_seeds();
    let mut accepted_params = 0;
    for case in 0..PARAMS_CASES {
        let mut rng = Rng::for_case(2, case);
        let (seed, yaml) = &params[rng.below(params.len())];
        let input = mutate(&mut rng, seed);
        let parsed = no_panic("params_file", case, &input, || {
            if *yaml {
                params_file::parse_yaml(&input, "benchmark-fuzz.yml")
            } else {
                params_file::parse(&input, "FuzzBenchmark.txt")
            }
        });
        let Ok(f) = parsed else { continue };
        accepted_params += 1;
        assert_finite_bicycle(&f.bicycle, case, &input);
        for (key, u) in &f.uncertainty {
            assert!(
                u.is_finite() && *u >= 0.0,
                "case {case}: accepted uncertainty {key} = {u}; input:\n{input:?}"
            );
        }
    }

    let range_seeds = ["0:10:0.01", "2:8:0.25", "1e-9:15:1", "0.5:0.5:1", "3:7:0.5"];
    let mut accepted_ranges = 0;
    for case in 0..RANGE_CASES {
        let mut rng = Rng::for_case(3, case);
        let input = if rng.below(2) == 0 {
            let seed = range_seeds[rng.below(range_seeds.len())];
            mutate(&mut rng, seed)
        } else {
            // Three numbers drawn from the extreme tokens and random magnitudes.
            let num = |rng: &mut Rng| match rng.below(3) {
                0 => rng.pick(&TOKENS[..16]).to_string(),
                _ => format!(
                    "{:e}",
                    (rng.next() >> 11) as f64 / (1u64 << 53) as f64
                        * 10f64.powi(rng.below(40) as i32 - 20)
                ),
            };
            format!("{}:{}:{}", num(&mut rng), num(&mut rng), num(&mut rng))
        };
        let max = 10_000;
        let r = no_panic("parse_speed_range", case, &input, || {
            parse_speed_range(&input, 0.0, max, "0:10:0.01")
        });
        let Ok(v) = r else { continue };
        accepted_ranges += 1;
        let stop: f64 = input.split(':').nth(1).unwrap().trim().parse().unwrap();
        assert!(
            !v.is_empty() && v.len() <= max,
            "case {case}: {input}: {} speeds",
            v.len()
        );
        for w in v.windows(2) {
            assert!(w[1] > w[0], "case {case}: {input}: {} then {}", w[0], w[1]);
        }
        for x in &v {
            assert!(
                x.is_finite() && *x <= stop,
                "case {case}: {input}: speed {x}"
            );
        }
    }
    let total = SCENE_CASES + PARAMS_CASES + RANGE_CASES;
    eprintln!(
        "fuzz: {total} inputs in {:.1} s (seed {SEED:#x}): scenes {accepted_scenes}/{SCENE_CASES}, \
         parameter files {accepted_params}/{PARAMS_CASES}, ranges {accepted_ranges}/{RANGE_CASES} accepted",
        started.elapsed().as_secs_f64()
    );
    assert!(total >= 100_000);
    // Mutations that keep the input valid must occur, or the invariants were never tested.
    assert!(accepted_scenes > 1000 && accepted_params > 1000 && accepted_ranges > 1000);
}
