//! Property test: malformed and adversarial scenario files and `--set` values (huge numbers,
//! negative masses, NaN strings, deep nesting, wrong types, empty files, binary garbage, cut
//! files) never make `Scenario::from_toml`, `dfav check` or `dfav run` panic; what they refuse
//! they refuse with one clear line and a non-zero exit. A small deterministic generator (xorshift),
//! no new dependency: the same cases on every run.

use crate::common::*;
use std::path::Path;

/// xorshift64*: deterministic, good enough to pick cases.
struct Gen(u64);

impl Gen {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn pick<'a>(&mut self, items: &[&'a str]) -> &'a str {
        items[self.below(items.len())]
    }
}

/// Values that a schema must refuse or survive.
const ADVERSARIAL: &[&str] = &[
    "1e308",
    "-1e308",
    "1e999",
    "-1",
    "-0.0",
    "0",
    "5e-324",
    "nan",
    "-nan",
    "inf",
    "-inf",
    "\"nan\"",
    "\"NaN\"",
    "\"inf\"",
    "\"\"",
    "\"heavy\"",
    "true",
    "[]",
    "[1, \"a\"]",
    "{}",
    "{ a = 1 }",
    "18446744073709551616",
    "-9223372036854775809",
    "9223372036854775807",
    "1979-05-27T07:32:00Z",
    "[[1]]",
    "\"\\u0000\"",
    "'''x'''",
    "0x7fffffff",
    "1_000_000",
];

/// Fragments that break the syntax.
const JUNK: &[&str] = &[
    "=",
    "[[",
    "]]",
    "[",
    "\"",
    "'''",
    "{",
    "}",
    ",",
    "\\",
    "\u{0}",
    "\u{feff}",
    "key = ",
    "= 1",
    "[vehicle]\n[vehicle]",
    "[[phase]]\n[phase.law]\nkind = 3",
    "a.b.c.d = 1",
    "[phase.0]",
    "\n\n\n",
    "#",
    "\u{202e}",
];

fn scenario_texts() -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> = std::fs::read_dir(repo().join("scenarios"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| {
            (
                p.display().to_string(),
                std::fs::read_to_string(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// One adversarial variant of `base`.
fn mutate(g: &mut Gen, base: &str) -> String {
    let lines: Vec<&str> = base.lines().collect();
    match g.below(7) {
        // A value replaced by an adversarial one.
        0 | 1 => {
            let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
            let candidates: Vec<usize> = (0..lines.len())
                .filter(|i| lines[*i].contains('=') && !lines[*i].trim_start().starts_with('#'))
                .collect();
            if let Some(&i) = candidates.get(g.below(candidates.len().max(1))) {
                let key = lines[i].split('=').next().unwrap();
                out[i] = format!("{key}= {}", g.pick(ADVERSARIAL));
            }
            out.join("\n")
        }
        // A known key of another table with an adversarial value.
        2 => {
            let key = g.pick(&[
                "[vehicle]\nm",
                "[vehicle]\nJ",
                "[sim]\nrate",
                "[sim]\nsubsteps",
                "duration",
                "[initial]\nz",
                "[initial]\nmode",
                "[world]\nwall_x",
                "[motor]\ntau",
                "[model]\nplant",
                "[sim]\nend_on",
                "[vehicle]\nu_M_max",
                "[initial]\nphi",
            ]);
            format!("{base}\n{key} = {}\n", g.pick(ADVERSARIAL))
        }
        // Junk spliced in at a random place.
        3 => {
            let at = floor_char_boundary(base, g.below(base.len() + 1));
            format!("{}{}{}", &base[..at], g.pick(JUNK), &base[at..])
        }
        // Cut short (a file truncated mid-write).
        4 => base[..floor_char_boundary(base, g.below(base.len() + 1))].to_string(),
        // Deep nesting of arrays, inline tables or dotted tables.
        5 => {
            let n = [10, 100, 1_000, 50_000][g.below(4)];
            match g.below(3) {
                0 => format!("name = {}{}\n", "[".repeat(n), "]".repeat(n)),
                1 => format!("x = {}1{}\n", "{a = ".repeat(n), "}".repeat(n)),
                _ => format!("[{}]\nk = 1\n", vec!["a"; n].join(".")),
            }
        }
        // Binary garbage.
        _ => {
            let bytes: Vec<u8> = (0..g.below(2000)).map(|_| g.next() as u8).collect();
            String::from_utf8_lossy(&bytes).into_owned()
        }
    }
}

fn floor_char_boundary(s: &str, mut i: usize) -> usize {
    while i > 0 && !s.is_char_boundary(i) {
        i -= 1;
    }
    i.min(s.len())
}

/// A `--set` value: a real path or a wrong one, with an adversarial value.
fn adversarial_set(g: &mut Gen) -> String {
    let path = g.pick(&[
        "vehicle.m",
        "vehicle.J",
        "vehicle.u_M_max",
        "sim.rate",
        "sim.substeps",
        "duration",
        "initial.z",
        "initial.mode",
        "phase.0.law.kp",
        "phase.999999999999.law.kp",
        "phase.-1.law.kp",
        "phase.0.law.reference.x_moves",
        "a.b.c.d.e.f.g",
        "",
        ".",
        "vehicle.",
        "vehicle..m",
        "model.plant",
        "world.wall_x",
        "sim.end_on",
    ]);
    match g.below(10) {
        0 => path.to_string(),
        1 => format!("{path}={}", "9".repeat(g.below(5000))),
        _ => format!("{path}={}", g.pick(ADVERSARIAL)),
    }
}

/// The library never panics, and its errors are one line naming where.
#[test]
fn from_toml_and_overrides_never_panic_and_errors_are_one_line() {
    let mut g = Gen(0x9e37_79b9_7f4a_7c15);
    let bases = scenario_texts();
    let mut refused = 0;
    for case in 0..3000 {
        let (_, base) = &bases[case % bases.len()];
        let text = mutate(&mut g, base);
        let parsed = std::panic::catch_unwind(|| scenario::Scenario::from_toml(&text, "fuzz.toml"));
        let parsed =
            parsed.unwrap_or_else(|_| panic!("from_toml panicked on case {case}: {text:?}"));
        match parsed {
            Err(e) => {
                refused += 1;
                let msg = e.to_string();
                assert!(
                    !msg.trim().is_empty() && !msg.contains('\n'),
                    "case {case}: {msg:?}"
                );
                assert!(msg.starts_with("fuzz.toml"), "case {case}: {msg}");
            }
            Ok(s) => {
                let sets: Vec<String> = (0..1 + g.below(3))
                    .map(|_| adversarial_set(&mut g))
                    .collect();
                let r = std::panic::catch_unwind(|| s.with_overrides(&sets).map(|s| s.to_toml()));
                let r = r.unwrap_or_else(|_| panic!("with_overrides panicked: {sets:?}"));
                if let Err(e) = r {
                    assert!(!e.to_string().contains('\n'), "{sets:?}: {e}");
                }
            }
        }
    }
    assert!(
        refused > 1000,
        "the generator should mostly produce refused files: {refused}"
    );
}

/// What a refused command line must look like: non-zero, exactly one `dfav: error` line, and
/// never a panic (exit 101, "panicked") in dfav or in any process log.
fn assert_clean_outcome(what: &str, o: &std::process::Output, logs: Option<&Path>) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "{what}: panic: {err}");
    assert_ne!(o.status.code(), Some(101), "{what}: panic exit");
    assert!(
        o.status.code().is_some(),
        "{what}: killed by a signal: {err}"
    );
    if let Some(dir) = logs {
        for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
            let log = std::fs::read_to_string(entry.path()).unwrap_or_default();
            assert!(
                !log.contains("panicked"),
                "{what}: {}: {log}",
                entry.path().display()
            );
        }
    }
    if o.status.code() == Some(2) {
        let lines: Vec<&str> = err
            .lines()
            .filter(|l| l.starts_with("dfav: error"))
            .collect();
        assert_eq!(lines.len(), 1, "{what}: one-line reason expected: {err}");
        assert!(
            lines[0].len() > "dfav: error: ".len(),
            "{what}: empty reason"
        );
    }
}

#[test]
fn dfav_check_and_run_refuse_bad_files_with_one_line() {
    let mut g = Gen(0xdead_beef_cafe_f00d);
    let bases = scenario_texts();
    let dir = out_dir("fuzz_files");
    let mut refused = 0;
    for case in 0..80 {
        let (_, base) = &bases[case % bases.len()];
        let text = match case {
            0 => String::new(),
            1 => "# only a comment\n".into(),
            2 => "\n \t\n".into(),
            _ => mutate(&mut g, base),
        };
        let file = dir.join(format!("case{case}.toml"));
        std::fs::write(&file, &text).unwrap();
        let o = dfav().arg("check").arg(&file).output().unwrap();
        assert_clean_outcome(&format!("check case {case}"), &o, None);
        if case < 3 {
            assert_eq!(
                o.status.code(),
                Some(2),
                "an empty scenario file is refused"
            );
        }
        if o.status.code() == Some(2) {
            refused += 1;
            continue;
        }
        // Accepted by check: a very short run must not panic either.
        let out = dir.join(format!("run{case}"));
        let o = dfav()
            .args([
                "run",
                file.to_str().unwrap(),
                "--no-bridge",
                "--duration",
                "0.02",
                "--out",
            ])
            .arg(&out)
            .output()
            .unwrap();
        assert_clean_outcome(&format!("run case {case}"), &o, Some(&out.join("logs")));
    }
    assert!(refused > 40, "{refused}");
}

#[test]
fn dfav_run_refuses_bad_set_values_with_one_line() {
    let mut g = Gen(0x0123_4567_89ab_cdef);
    let dir = out_dir("fuzz_sets");
    let hover = scenario("hover-step.toml");
    for case in 0..40 {
        let set = adversarial_set(&mut g);
        let out = dir.join(format!("run{case}"));
        let o = dfav()
            .args([
                "run",
                &hover,
                "--no-bridge",
                "--duration",
                "0.02",
                "--set",
                &set,
                "--out",
            ])
            .arg(&out)
            .output()
            .unwrap();
        assert_clean_outcome(&format!("--set {set}"), &o, Some(&out.join("logs")));
    }
    // The named adversaries of the issue, each refused with a reason that names the field.
    for (set, field) in [
        ("vehicle.m=-1", "vehicle.m"),
        ("vehicle.m=nan", "vehicle.m"),
        ("vehicle.m=\"nan\"", "vehicle.m"),
        ("vehicle.m=1e999", "vehicle.m"),
        ("sim.rate=inf", "sim.rate"),
        ("sim.rate=1e308", "sim.rate"),
        ("duration=-5", "duration"),
        ("vehicle.m=[1]", "vehicle.m"),
    ] {
        let o = dfav()
            .args(["check", &hover, "--set", set])
            .output()
            .unwrap();
        assert_clean_outcome(set, &o, None);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{set} must be refused: {err}");
        assert!(err.contains(field), "{set}: {err}");
    }
}
