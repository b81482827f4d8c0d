//! The seed corpus: small valid inputs of every kind, made in-process (simulated records, the
//! repository's params files, every input profile), from which the mutator starts.

use sc_core::axis::{simulate_axis, AxisModel, AxisParams};
use sc_core::trace::AxisTrace;
use sc_core::{simulate, Input, Params, SimOptions};

/// The paper's parameter file (data/paper_params.json).
pub const PAPER_PARAMS: &str = include_str!("../../../data/paper_params.json");
/// The EMPS axis's published model (data/emps/emps_reference.json).
pub const AXIS_PARAMS: &str = include_str!("../../../data/emps/emps_reference.json");
/// The demo trace's truth (data/paper_story_truth.json): a params file with effects.
pub const STORY_TRUTH: &str = include_str!("../../../data/paper_story_truth.json");

/// Valid input specs: every profile, with defaults and every key.
pub const SPECS: &[&str] = &[
    "const:0.4",
    "step:t0=0.1,a0=0,a1=0.4",
    "steps:t=0;0.1;0.2,v=0.4;-0.4;0.2",
    "sine:offset=0.1,amp=0.3,freq=2",
    "square:amp=0.4,period=0.1,duty=0.3",
    "chirp:amp=0.4,f0=1,f1=8",
    "multisine:amp=0.5,freqs=1;3;7",
];

fn csv_of_trace(tr: &sc_core::Trace) -> Vec<u8> {
    let mut out = Vec::new();
    tr.write_csv(&mut out).expect("write to memory");
    out
}

/// A simulated slider-crank record of `t_end` s at `dt` s under `spec`.
pub fn crank_record(spec: &str, t_end: f64, dt: f64) -> sc_core::Trace {
    let opts = SimOptions {
        t_end,
        dt,
        ..SimOptions::default()
    };
    let input = Input::parse(spec, t_end).expect("valid spec");
    simulate(&Params::paper(), &input, &opts)
        .expect("simulates")
        .trace
}

/// Slider-crank trace files: with and without the derivatives and slider columns, and a
/// messy one (comments, an index column, trailing commas).
pub fn crank_csvs(samples: usize) -> Vec<Vec<u8>> {
    let dt = 0.004;
    let t_end = dt * (samples - 1) as f64;
    let mut out = Vec::new();
    for spec in ["square:amp=0.4,period=0.3", "multisine:amp=0.5,freqs=1;3;7"] {
        let full = crank_record(spec, t_end, dt);
        out.push(csv_of_trace(&full));
        let mut bare = full.clone();
        bare.omega = None;
        bare.alpha = None;
        bare.x_b = None;
        bare.v_b = None;
        out.push(csv_of_trace(&bare));
    }
    let mut messy = String::from("# rig 2, run 7\n\nidx,");
    let first = String::from_utf8(out[1].clone()).expect("utf-8");
    for (i, line) in first.lines().enumerate() {
        if i > 0 {
            messy.push_str(&format!("{i},"));
        }
        messy.push_str(line);
        messy.push_str(",\n");
    }
    out.push(messy.into_bytes());
    out
}

/// Axis record files (t, q, u and the simulated qd, qdd; one with q_ref).
pub fn axis_csvs(samples: usize) -> Vec<Vec<u8>> {
    let params = AxisParams::from_json_str(AXIS_PARAMS).expect("valid axis params");
    let model = AxisModel::new(&params).expect("valid axis model");
    let dt = 0.001;
    let t_end = dt * (samples - 1) as f64;
    let opts = SimOptions {
        t_end,
        dt,
        ..SimOptions::default()
    };
    let mut out = Vec::new();
    for (k, spec) in ["square:amp=60,period=0.2", "sine:offset=0,amp=50,freq=4"]
        .iter()
        .enumerate()
    {
        let force = Input::parse(spec, t_end).expect("valid spec");
        let sim = simulate_axis(&model, &force, &opts).expect("simulates");
        let trace = AxisTrace {
            t: sim.t.clone(),
            q: sim.q.clone(),
            u: sim.u.clone(),
            q_ref: (k == 1).then(|| sim.q.clone()),
            others: vec![("qd".into(), sim.qd.clone())],
        };
        let mut text = Vec::new();
        trace.write_csv(&mut text).expect("write to memory");
        out.push(text);
    }
    out
}

/// Params files of both kinds.
pub fn params_jsons() -> Vec<Vec<u8>> {
    let mut with_effects = Params::paper();
    with_effects.mechanism.m1 *= 1.1;
    vec![
        PAPER_PARAMS.as_bytes().to_vec(),
        AXIS_PARAMS.as_bytes().to_vec(),
        STORY_TRUTH.as_bytes().to_vec(),
        with_effects.to_json_pretty().into_bytes(),
    ]
}

/// Input specs.
pub fn specs() -> Vec<Vec<u8>> {
    SPECS.iter().map(|s| s.as_bytes().to_vec()).collect()
}

/// `csv:` profile tables.
pub fn profile_csvs() -> Vec<Vec<u8>> {
    vec![
        b"t,iq\n0,0.4\n0.5,-0.4\n1,0.2\n".to_vec(),
        b"# profile\niq,t,note\n0.1,0,a\n0.2,0.01,b\n0.3,0.02,c\n".to_vec(),
    ]
}
