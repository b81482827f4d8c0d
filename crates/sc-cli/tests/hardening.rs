//! The bad-input corpus (issue 16): every case runs the `sc` binary on a bad input, with a
//! 5 s limit per run, and must end with exit code 1 and an `error: ...` line naming the cause,
//! without touching its inputs or leaving a temporary file. The tolerable inputs at the end
//! must be accepted.
//!
//! The corpus is generated from one good slider-crank trace and one good axis record (both
//! simulated by `sc simulate`), so each case is one small, named mutation.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const PAPER_PARAMS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/paper_params.json");
const AXIS_PARAMS: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../data/emps/emps_reference.json"
);
/// Longest a run may take, s.
const LIMIT: Duration = Duration::from_secs(5);

/// Run `sc args` in `dir` with the time limit; panics (naming the case) on a timeout.
fn run(dir: &Path, case: &str, args: &[String]) -> (Output, Duration) {
    let started = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_sc"))
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run sc");
    loop {
        if child.try_wait().expect("wait").is_some() {
            break;
        }
        if started.elapsed() > LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            panic!("case `{case}`: sc {args:?} ran longer than {LIMIT:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let out = child.wait_with_output().expect("output");
    (out, started.elapsed())
}

/// The contents of every file in `dir` (what a run must not change), by name.
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&p).unwrap())
        })
        .collect()
}

struct Corpus {
    dir: tempfile::TempDir,
    /// Good slider-crank trace, its text.
    trace: String,
    /// Good axis record, its text.
    axis: String,
}

impl Corpus {
    fn new() -> Corpus {
        let dir = tempfile::tempdir().unwrap();
        let sim = |args: &[&str], name: &str| {
            let mut all: Vec<String> = args.iter().map(|s| s.to_string()).collect();
            all.extend(["--out".into(), name.into()]);
            let (out, _) = run(dir.path(), "setup", &all);
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            std::fs::read_to_string(dir.path().join(name)).unwrap()
        };
        let trace = sim(
            &[
                "simulate",
                "--t-end",
                "1",
                "--dt",
                "0.002",
                "--input",
                "square:amp=0.4,period=0.5",
            ],
            "good.csv",
        );
        let axis = sim(
            &[
                "simulate",
                "--params",
                AXIS_PARAMS,
                "--input",
                "square:amp=60,period=1",
                "--t-end",
                "2",
            ],
            "axis.csv",
        );
        std::fs::copy(PAPER_PARAMS, dir.path().join("paper.json")).unwrap();
        std::fs::copy(AXIS_PARAMS, dir.path().join("emps.json")).unwrap();
        Corpus { dir, trace, axis }
    }

    fn path(&self) -> &Path {
        self.dir.path()
    }

    fn write(&self, name: &str, data: impl AsRef<[u8]>) -> PathBuf {
        let p = self.path().join(name);
        std::fs::write(&p, data).unwrap();
        p
    }

    /// The good trace with the cell of 0-based data row `row`, column `col` replaced.
    fn trace_with(&self, row: usize, col: usize, value: &str) -> String {
        mutate(&self.trace, row, col, value)
    }

    fn axis_with(&self, row: usize, col: usize, value: &str) -> String {
        mutate(&self.axis, row, col, value)
    }
}

fn mutate(text: &str, row: usize, col: usize, value: &str) -> String {
    text.lines()
        .enumerate()
        .map(|(i, line)| {
            if i == row + 1 {
                let mut cells: Vec<&str> = line.split(',').collect();
                cells[col] = value;
                cells.join(",")
            } else {
                line.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

/// Every row's time multiplied by `scale`.
fn scale_time(text: &str, scale: f64) -> String {
    let mut lines = text.lines();
    let mut out = format!("{}\n", lines.next().unwrap());
    for line in lines {
        let (t, rest) = line.split_once(',').unwrap();
        let t: f64 = t.parse().unwrap();
        out.push_str(&format!("{},{rest}\n", t * scale));
    }
    out
}

/// A case: its name, the arguments, and the words the error must contain.
struct Case {
    name: &'static str,
    args: Vec<String>,
    needles: Vec<&'static str>,
}

fn case(name: &'static str, args: &[&str], needles: &[&'static str]) -> Case {
    Case {
        name,
        args: args.iter().map(|s| s.to_string()).collect(),
        needles: needles.to_vec(),
    }
}

/// The bad-trace cases, each given to `sc identify` and `sc diagnose`.
fn trace_cases(c: &Corpus) -> Vec<Case> {
    let mut files: Vec<(&'static str, String, Vec<&'static str>)> = vec![
        (
            "iq_1e200",
            c.trace_with(98, 4, "1e200"),
            vec!["line 100, column 5 (`iq`)", "implausibly large"],
        ),
        (
            "theta_1e308",
            c.trace_with(10, 1, "1e308"),
            vec!["line 12, column 2 (`theta`)", "implausibly large"],
        ),
        (
            "iq_subnormal",
            c.trace_with(20, 4, "1e-320"),
            vec!["line 22", "subnormal"],
        ),
        (
            "omega_absurd",
            c.trace_with(5, 2, "5e9"),
            vec!["`omega`", "implausibly"],
        ),
        (
            "alpha_absurd",
            c.trace_with(5, 3, "-1e100"),
            vec!["`alpha`", "implausibly"],
        ),
        (
            "x_b_absurd",
            c.trace_with(5, 5, "1e30"),
            vec!["`x_b`", "implausibly"],
        ),
        (
            "theta_nan",
            c.trace_with(3, 1, "nan"),
            vec!["line 5, column 2 (`theta`)", "not finite"],
        ),
        (
            "iq_inf",
            c.trace_with(3, 4, "inf"),
            vec!["`iq`", "not finite"],
        ),
        (
            "iq_text",
            c.trace_with(7, 4, "0.4A"),
            vec!["line 9, column 5", "not a number"],
        ),
        (
            "t_microseconds",
            scale_time(&c.trace, 1e6),
            vec!["column `t`", "microseconds", "1e-6"],
        ),
        (
            "t_attoseconds",
            scale_time(&c.trace, 1e-15),
            vec!["column `t`", "median time step"],
        ),
        (
            "t_glitch",
            c.trace_with(30, 0, "0.0580000000001"),
            vec!["glitched timestamp"],
        ),
        (
            "t_decreasing",
            c.trace_with(30, 0, "0.01"),
            vec!["line 32", "not greater than the previous"],
        ),
        (
            "t_empty",
            c.trace_with(30, 0, ""),
            vec!["line 32, column 1 (`t`)", "empty value"],
        ),
        ("empty_file", String::new(), vec!["empty file"]),
        (
            "header_only",
            "t,theta,iq\n".into(),
            vec!["0 samples found, at least 10"],
        ),
        (
            "no_iq_column",
            c.trace
                .replace("t,theta,omega,alpha,iq,", "t,theta,omega,alpha,current,"),
            vec!["lacks the required column `iq`"],
        ),
        (
            "duplicate_column",
            c.trace.replace("x_b,v_b", "theta,v_b"),
            vec!["`theta` appears more than once"],
        ),
        (
            "case_of_header",
            c.trace.replacen("t,theta", "T,Theta", 1),
            vec!["case-sensitive"],
        ),
        (
            "extra_field",
            c.trace_with(4, 6, "0,17"),
            vec!["line 6, column 8", "beyond the last header column"],
        ),
        (
            "too_few_rows",
            c.trace.lines().take(5).collect::<Vec<_>>().join("\n"),
            vec!["4 samples found"],
        ),
    ];
    let mut quote = c.trace_with(2, 1, "\"0");
    for i in 0..30_000 {
        quote.push_str(&format!("{},0,0,0,0.4,0.2,0\n", 2.0 + i as f64 * 1e-3));
    }
    files.push(("stray_quote_30k_rows", quote, vec!["line 4", "unbalanced"]));
    let mut bad_utf8 = c.trace_with(6, 4, "0.4").into_bytes();
    let at = bad_utf8.len() - 3;
    bad_utf8[at] = 0xff;
    let mut cases = Vec::new();
    for (name, text, needles) in files {
        let file = format!("{name}.csv");
        c.write(&file, text);
        cases.push(Case {
            name,
            args: vec!["identify".into(), "--no-progress".into(), file.clone()],
            needles: needles.clone(),
        });
        cases.push(Case {
            name,
            args: vec![
                "diagnose".into(),
                file.clone(),
                "--out".into(),
                "rep.json".into(),
            ],
            needles,
        });
    }
    c.write("bad_utf8.csv", bad_utf8);
    cases.push(case(
        "bad_utf8",
        &["identify", "--no-progress", "bad_utf8.csv"],
        &["not valid UTF-8"],
    ));
    cases.push(case(
        "missing_trace",
        &["identify", "--no-progress", "no_such.csv"],
        &["no_such.csv", "cannot read"],
    ));
    std::fs::create_dir_all(c.path().join("adir")).unwrap();
    cases.push(case(
        "directory_as_trace",
        &["diagnose", "adir"],
        &["adir", "cannot read"],
    ));
    cases
}

/// Axis records, each given to identify and diagnose with --mechanism axis.
fn axis_cases(c: &Corpus) -> Vec<Case> {
    let files: Vec<(&'static str, String, Vec<&'static str>)> = vec![
        (
            "axis_force_1e200",
            c.axis_with(100, 2, "1e200"),
            vec!["line 102, column 3 (`u`)", "implausibly large"],
        ),
        (
            "axis_q_1e308",
            c.axis_with(50, 1, "1e308"),
            vec!["line 52, column 2 (`q`)", "implausibly large"],
        ),
        (
            "axis_u_subnormal",
            c.axis_with(50, 2, "4e-310"),
            vec!["subnormal"],
        ),
        (
            "axis_t_microseconds",
            scale_time(&c.axis, 1e6),
            vec!["column `t`", "microseconds"],
        ),
        (
            "axis_t_1e-18",
            scale_time(&c.axis, 1e-15),
            vec!["column `t`", "median time step"],
        ),
        (
            "axis_no_drive",
            c.axis.replacen("t,q,u", "t,q,volts", 1),
            vec!["lacks the required column `u`"],
        ),
        (
            "axis_two_drives",
            c.axis.replacen("t,q,u,qd", "t,q,u,force", 1),
            vec!["one column under two names"],
        ),
    ];
    let mut cases = Vec::new();
    for (name, text, needles) in files {
        let file = format!("{name}.csv");
        c.write(&file, text);
        for cmd in ["identify", "diagnose"] {
            cases.push(Case {
                name,
                args: vec![
                    cmd.into(),
                    "--mechanism".into(),
                    "axis".into(),
                    file.clone(),
                ],
                needles: needles.clone(),
            });
        }
    }
    cases
}

/// Parameter files, each given to simulate and identify.
fn params_cases(c: &Corpus) -> Vec<Case> {
    let paper = std::fs::read_to_string(PAPER_PARAMS).unwrap();
    let files: Vec<(&'static str, String, Vec<&'static str>)> = vec![
        (
            "kt_1e300",
            paper.replace("\"kt\": 0.5652", "\"kt\": 1e300"),
            vec!["`motor.kt` = 1e300", "implausibly large"],
        ),
        (
            "kt_a_map",
            paper.replace("\"kt\": 0.5652", "\"kt\": {\"value\": 0.5}"),
            vec!["`motor.kt`: invalid type: map"],
        ),
        (
            "kt_missing",
            paper.replace("\"kt\": 0.5652, ", ""),
            vec!["`motor.kt`: missing"],
        ),
        (
            "mechanism_a_list",
            paper.replace(
                "{\"m1\": 0.232, \"m2\": 0.332, \"m3\": 0.600, \"r\": 0.030, \"l\": 0.217}",
                "[0.232, 0.332, 0.6, 0.03, 0.217]",
            ),
            vec!["`mechanism`: a list"],
        ),
        (
            "unknown_key",
            paper.replace("\"kt\"", "\"k_t\""),
            vec!["unknown field `k_t`"],
        ),
        (
            "not_json",
            "kt = 0.5".into(),
            vec!["parameters JSON", "line 1"],
        ),
        (
            "unknown_kind",
            paper.replace("\"slider_crank\"", "\"robot\""),
            vec!["unknown mechanism kind \"robot\""],
        ),
        (
            "rod_shorter_than_crank",
            paper.replace("\"l\": 0.217", "\"l\": 0.01"),
            vec!["mechanism.l", "greater than r"],
        ),
        (
            "negative_mass",
            paper.replace("\"m2\": 0.332", "\"m2\": -0.3"),
            vec!["mechanism.m2", "negative"],
        ),
        (
            "mass_subnormal",
            paper.replace("\"m2\": 0.332", "\"m2\": 1e-310"),
            vec!["`mechanism.m2` = 1e-310", "subnormal"],
        ),
        (
            "gravity_absurd",
            paper.replace("\"g\": 9.81", "\"g\": 9.81e12"),
            vec!["`g`", "implausibly"],
        ),
    ];
    let mut cases = Vec::new();
    for (name, text, needles) in files {
        let file = format!("{name}.json");
        c.write(&file, text);
        cases.push(Case {
            name,
            args: vec!["simulate".into(), "--params".into(), file.clone()],
            needles: needles.clone(),
        });
        cases.push(Case {
            name,
            args: vec![
                "identify".into(),
                "--no-progress".into(),
                "--params".into(),
                file.clone(),
                "good.csv".into(),
            ],
            needles,
        });
    }
    cases.push(case(
        "params_missing_file",
        &["simulate", "--params", "nope.json"],
        &["nope.json", "cannot read"],
    ));
    cases.push(case(
        "crank_params_for_an_axis",
        &[
            "identify",
            "--mechanism",
            "axis",
            "--params",
            "paper.json",
            "axis.csv",
        ],
        &["--mechanism axis", "\"kind\": \"slider_crank\""],
    ));
    cases.push(case(
        "axis_params_for_a_crank",
        &[
            "diagnose",
            "--mechanism",
            "slider_crank",
            "--params",
            "emps.json",
            "good.csv",
        ],
        &["--mechanism slider_crank", "\"kind\": \"axis\""],
    ));
    cases
}

/// Input specs and options.
fn option_cases(c: &Corpus) -> Vec<Case> {
    c.write("profile_absurd.csv", "t,iq\n0,0.4\n0.5,1e300\n");
    let sim = |spec: &str| {
        vec!["simulate", "--t-end", "0.2", "--input", spec]
            .into_iter()
            .map(String::from)
            .collect::<Vec<_>>()
    };
    let mut cases = vec![
        Case {
            name: "chirp_negative_f0",
            args: sim("chirp:amp=0.4,f0=-1,f1=8"),
            needles: vec!["key `f0` = -1", "must not be negative"],
        },
        Case {
            name: "multisine_negative",
            args: sim("multisine:amp=0.5,freqs=-1;0"),
            needles: vec!["key `freqs` = -1"],
        },
        Case {
            name: "multisine_zero",
            args: sim("multisine:amp=0.5,freqs=1;0"),
            needles: vec!["key `freqs` = 0", "> 0 Hz"],
        },
        Case {
            name: "sine_negative",
            args: sim("sine:amp=0.2,freq=-2"),
            needles: vec!["key `freq` = -2"],
        },
        Case {
            name: "square_period_1e-9",
            args: sim("square:amp=0.4,period=1e-9"),
            needles: vec!["budget", "discontinuities", "one every"],
        },
        Case {
            name: "square_period_0",
            args: sim("square:amp=0.4,period=0"),
            needles: vec!["key `period` = 0"],
        },
        Case {
            name: "square_duty_2",
            args: sim("square:amp=0.4,period=1,duty=2"),
            needles: vec!["key `duty` = 2"],
        },
        Case {
            name: "unknown_profile",
            args: sim("ramp:rate=1"),
            needles: vec!["unknown profile `ramp`"],
        },
        Case {
            name: "steps_not_increasing",
            args: sim("steps:t=0;1;0.5,v=0;1;2"),
            needles: vec!["strictly increasing"],
        },
        Case {
            name: "sine_amp_text",
            args: sim("sine:amp=x,freq=1"),
            needles: vec!["key `amp`", "not a number"],
        },
        Case {
            name: "csv_profile_absurd",
            args: sim("csv:profile_absurd.csv"),
            needles: vec!["line 3, column 2 (`iq`)", "implausibly"],
        },
        Case {
            name: "csv_profile_missing",
            args: sim("csv:nothere.csv"),
            needles: vec!["nothere.csv"],
        },
    ];
    cases.extend([
        case("t_end_negative", &["simulate", "--t-end", "-1"], &["t_end"]),
        case("dt_zero", &["simulate", "--dt", "0"], &["dt"]),
        case(
            "too_many_samples",
            &["simulate", "--dt", "1e-12", "--t-end", "1000"],
            &["`dt` = 1e-12", "more than 1e8 samples"],
        ),
        case(
            "rtol_2",
            &["simulate", "--method", "adaptive", "--rtol", "2"],
            &["rtol"],
        ),
        case(
            "steps_per_sample_0",
            &["simulate", "--steps-per-sample", "0"],
            &["steps_per_sample"],
        ),
        case(
            "bounds_negative",
            &[
                "identify",
                "--no-progress",
                "--bounds",
                "m1=-1:1",
                "good.csv",
            ],
            &["m1=-1:1", "negative"],
        ),
        case(
            "bounds_reversed",
            &[
                "identify",
                "--no-progress",
                "--bounds",
                "m1=1:0",
                "good.csv",
            ],
            &["lower bound 1 must be less than the upper 0"],
        ),
        case(
            "bounds_unknown",
            &["identify", "--no-progress", "--bounds", "q=0:1", "good.csv"],
            &["unknown parameter `q`"],
        ),
        case(
            "free_unknown",
            &["identify", "--no-progress", "--free", "m4", "good.csv"],
            &["unknown parameter `m4`"],
        ),
        case(
            "mechanism_unknown",
            &["identify", "--mechanism", "robot", "good.csv"],
            &["--mechanism robot"],
        ),
        case(
            "counts_per_rev_0",
            &[
                "identify",
                "--no-progress",
                "--counts-per-rev",
                "0",
                "good.csv",
            ],
            &["counts_per_rev"],
        ),
        case(
            "time_scale_negative",
            &["diagnose", "--time-scale=-1e-3", "good.csv"],
            &["time_scale", "positive"],
        ),
        case(
            "time_scale_nan",
            &[
                "identify",
                "--no-progress",
                "--time-scale",
                "nan",
                "good.csv",
            ],
            &["time_scale"],
        ),
    ]);
    cases
}

/// Output paths that name an input, a missing directory or a directory.
fn output_cases(c: &Corpus) -> Vec<Case> {
    c.write("profile.csv", "t,iq\n0,0.4\n0.5,-0.4\n");
    std::fs::hard_link(c.path().join("good.csv"), c.path().join("link.csv")).unwrap();
    let locked = c.write("locked.csv", "keep me");
    let mut perm = std::fs::metadata(&locked).unwrap().permissions();
    perm.set_readonly(true);
    std::fs::set_permissions(&locked, perm).unwrap();
    vec![
        case(
            "identify_out_is_the_trace",
            &["identify", "--no-progress", "good.csv", "--out", "good.csv"],
            &["--out good.csv", "input"],
        ),
        case(
            "identify_out_is_a_hard_link",
            &["identify", "--no-progress", "good.csv", "--out", "link.csv"],
            &["--out link.csv", "input"],
        ),
        case(
            "identify_out_via_dot",
            &["identify", "--no-progress", "good.csv", "--out=./good.csv"],
            &["input"],
        ),
        case(
            "simulate_out_is_the_profile",
            &[
                "simulate",
                "--input",
                "csv:profile.csv",
                "--out",
                "profile.csv",
            ],
            &["--out profile.csv", "input"],
        ),
        case(
            "simulate_out_is_the_params",
            &["simulate", "--params", "paper.json", "--out", "paper.json"],
            &["--out paper.json", "input"],
        ),
        case(
            "diagnose_out_is_the_trace",
            &["diagnose", "good.csv", "--out", "good.csv"],
            &["input"],
        ),
        case(
            "diagnose_plots_is_the_trace",
            &["diagnose", "good.csv", "--plots", "good.csv"],
            &["--plots good.csv", "input"],
        ),
        case(
            "diagnose_html_is_the_trace",
            &["diagnose", "good.csv", "--html", "good.csv"],
            &["--html good.csv", "input"],
        ),
        case(
            "identify_html_is_a_hard_link",
            &["identify", "--no-progress", "good.csv", "--html=link.csv"],
            &["--html link.csv", "input"],
        ),
        case(
            "identify_html_is_the_params",
            &[
                "identify",
                "good.csv",
                "--params",
                "paper.json",
                "--html",
                "paper.json",
            ],
            &["--html paper.json", "input"],
        ),
        case(
            "diagnose_html_is_the_out",
            &[
                "diagnose", "good.csv", "--out", "r.json", "--html", "./r.json",
            ],
            &["--html ./r.json and --out name the same file"],
        ),
        case(
            "html_in_a_missing_directory",
            &["identify", "good.csv", "--html", "no/such/dir/r.html"],
            &["does not exist"],
        ),
        case(
            "axis_html_is_the_record",
            &[
                "diagnose",
                "--mechanism",
                "axis",
                "axis.csv",
                "--html",
                "axis.csv",
            ],
            &["--html axis.csv", "input"],
        ),
        case(
            "axis_out_is_the_record",
            &[
                "identify",
                "--mechanism",
                "axis",
                "axis.csv",
                "--out",
                "axis.csv",
            ],
            &["input"],
        ),
        case(
            "out_in_a_missing_directory",
            &["simulate", "--out", "no/such/dir/x.csv"],
            &["does not exist"],
        ),
        case(
            "out_is_read_only",
            &["simulate", "--out", "locked.csv"],
            &["locked.csv", "read-only"],
        ),
        case(
            "out_is_a_directory",
            &["simulate", "--out", "adir"],
            &["is a directory"],
        ),
    ]
}

#[test]
fn every_bad_input_is_refused_clearly_quickly_and_harmlessly() {
    let c = Corpus::new();
    std::fs::create_dir_all(c.path().join("adir")).unwrap();
    let mut cases = trace_cases(&c);
    cases.extend(axis_cases(&c));
    cases.extend(params_cases(&c));
    cases.extend(option_cases(&c));
    cases.extend(output_cases(&c));
    assert!(cases.len() >= 100, "{} cases", cases.len());
    let mut failures = Vec::new();
    for k in &cases {
        let before = snapshot(c.path());
        let (out, took) = run(c.path(), k.name, &k.args);
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        let last = err.lines().last().unwrap_or("").to_string();
        let after = snapshot(c.path());
        let mut why = Vec::new();
        if out.status.code() != Some(1) {
            why.push(format!("exit {:?}", out.status.code()));
        }
        if !last.starts_with("error: ") {
            why.push("no `error:` line".into());
        }
        for n in &k.needles {
            if !last.contains(n) {
                why.push(format!("no `{n}`"));
            }
        }
        if last.len() > 600 {
            why.push(format!("a {}-character message", last.len()));
        }
        if before != after {
            why.push("the directory changed (an input touched, or a file left)".into());
        }
        if took > LIMIT {
            why.push(format!("took {took:?}"));
        }
        if std::env::var_os("SC_CORPUS_VERBOSE").is_some() {
            eprintln!("{} ({took:.2?}): {last}", k.name);
        }
        if !why.is_empty() {
            failures.push(format!(
                "{} ({:?}): {}\n    {last}",
                k.name,
                k.args,
                why.join(", ")
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

#[test]
fn tolerable_inputs_are_accepted() {
    let c = Corpus::new();
    // comments, blank lines, trailing commas, an index column
    let mut messy = String::from("# rig 2, run 7\n\nidx,");
    for (i, line) in c.trace.lines().enumerate() {
        if i > 0 {
            messy.push_str(&format!("{i},"));
        }
        messy.push_str(line);
        messy.push_str(",\n");
    }
    c.write("messy.csv", messy);
    // a parameter file with a UTF-8 byte-order mark
    let paper = std::fs::read_to_string(PAPER_PARAMS).unwrap();
    c.write("bom.json", format!("\u{feff}{paper}"));
    // milliseconds: accepted, with a caution naming the unit
    c.write("ms.csv", scale_time(&c.trace, 1e3));
    let runs: Vec<(&str, Vec<&str>, &str)> = vec![
        (
            "messy",
            vec!["identify", "--no-progress", "messy.csv", "--out", "r1.json"],
            "",
        ),
        (
            "bom_params",
            vec![
                "identify",
                "--no-progress",
                "--params",
                "bom.json",
                "good.csv",
                "--out",
                "r2.json",
            ],
            "",
        ),
        (
            "milliseconds",
            vec!["identify", "--no-progress", "ms.csv", "--out", "r3.json"],
            "milliseconds",
        ),
        (
            "axis",
            vec![
                "identify",
                "--mechanism",
                "axis",
                "axis.csv",
                "--out",
                "r4.json",
            ],
            "",
        ),
        (
            "simulate_out_elsewhere",
            vec!["simulate", "--input", "csv:good.csv", "--out", "sim.csv"],
            "",
        ),
    ];
    for (name, args, note) in runs {
        let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
        let (out, _) = run(c.path(), name, &args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{name}: {err}");
        assert!(err.contains(note), "{name}: expected `{note}` in {err}");
    }
    let names: Vec<String> = std::fs::read_dir(c.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(!names.iter().any(|n| n.ends_with(".tmp")), "{names:?}");
}

/// A file with t in microseconds, read with `--time-scale 1e-6`, identifies the same
/// parameters as the file in seconds (and says it converted t); without the flag the error
/// names the option to use.
#[test]
fn time_scale_reads_a_microsecond_file_as_the_seconds_file() {
    let c = Corpus::new();
    c.write("us.csv", scale_time(&c.trace, 1e6));
    let identify = |file: &str, extra: &[&str], out: &str| {
        let mut args = vec!["identify", "--no-progress", file, "--out", out];
        args.extend(extra);
        let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
        run(c.path(), file, &args).0
    };
    let refused = identify("us.csv", &[], "r0.json");
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success());
    assert!(err.contains("--time-scale 1e-6"), "{err}");
    let seconds = identify("good.csv", &[], "r1.json");
    assert!(seconds.status.success());
    let micro = identify("us.csv", &["--time-scale", "1e-6"], "r2.json");
    let err = String::from_utf8_lossy(&micro.stderr);
    assert!(micro.status.success(), "{err}");
    let read = |name: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(c.path().join(name)).unwrap()).unwrap()
    };
    let (a, b) = (read("r1.json"), read("r2.json"));
    assert!(
        b["inputs"][0]["notes"]
            .to_string()
            .contains("t converted to seconds"),
        "{}",
        b["inputs"]
    );
    for key in ["m1", "m2", "m3", "r", "l"] {
        let (x, y) = (
            a["estimate"][key].as_f64().unwrap(),
            b["estimate"][key].as_f64().unwrap(),
        );
        // t * 1e6 * 1e-6 is not bit-exact: the estimates agree to rounding, not bits.
        assert!((x - y).abs() <= 1e-6 * x.abs(), "{key}: {x} vs {y}");
    }
}

/// An interrupted run (SIGTERM, as `timeout` sends; SIGINT alike) leaves no temporary file.
#[cfg(unix)]
#[test]
fn an_interrupted_run_leaves_no_temporary_file() {
    let c = Corpus::new();
    let mut child = Command::new(env!("CARGO_BIN_EXE_sc"))
        .args(["diagnose", "good.csv", "--out", "report.json"])
        .current_dir(c.path())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run sc");
    let temporary = || {
        std::fs::read_dir(c.path())
            .unwrap()
            .any(|e| e.unwrap().file_name().to_string_lossy().ends_with(".tmp"))
    };
    let started = Instant::now();
    while !temporary() {
        assert!(started.elapsed() < LIMIT, "no temporary file appeared");
        assert!(
            child.try_wait().unwrap().is_none(),
            "sc ended before the signal"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!temporary(), "a temporary file was left");
    assert!(!c.path().join("report.json").exists());
}
