#!/usr/bin/env bash
# Build sc and run its main job on the built-in data: the paper's own story (Table 2). The
# trace data/paper_story.csv is the paper's run (iq = 0.4 A, 4 s) sampled at 20 ms by a
# 4096-count encoder with a noisy speed signal, and a crank damping C_d = 3.145e-4 N m s/rad
# hidden in it (data/README.md). `sc diagnose` fits the paper's Eq. 35 model, shows what it
# gets wrong on held-out data, names the cause, extends the model and measures the gain.
# Then the paper's Sec. 5.2 simulation and the identification of Table 1 from it.
set -euo pipefail
cd "$(dirname "$0")/.."
echo "== building sc (release)"
cargo build --release -p sc-cli
SC=target/release/sc
mkdir -p target/demo
echo "== sc diagnose: the paper's story (a hidden crank damping, 20 ms, noisy encoder)"
"$SC" diagnose data/paper_story.csv --out target/demo/paper_story_diagnosis.json \
    --plots target/demo/plots --html target/demo/paper_story_diagnosis.html
echo "Truth (data/paper_story_truth.json): crank_viscous_damping c_d = 3.145e-4 N m s/rad"
echo "Report: target/demo/paper_story_diagnosis.json; plots (PNG, SVG): target/demo/plots/;"
echo "the report as one page: target/demo/paper_story_diagnosis.html"
echo "== sc simulate: the paper's Sec. 5.2 run (RK4, dt = 1 ms)"
"$SC" simulate --params data/paper_params.json --input const:0.4 --t-end 2 --dt 0.001 \
    --out target/demo/paper_sec52.csv
echo "== samples at t = 0.5, 1.0, 1.5, 2.0 s (t, theta, omega, alpha, iq, x_b, v_b)"
awk -F, 'NR==1 || $1=="0.5" || $1=="1" || $1=="1.5" || $1=="2"' target/demo/paper_sec52.csv
echo "Reference (docs/physics.md#reference-run): theta = 6.93983366, 14.08477511, 21.65439969, 29.38250370 rad"
echo "== sc identify: recover m1, m2, m3, r, l from that trace (default RGA, seed 0)"
"$SC" identify --rga data/paper_sec52.csv --out target/demo/fit.json
echo "Truth (Sec. 5.1): m1 = 0.232 kg, m2 = 0.332 kg, m3 = 0.600 kg, r = 0.030 m, l = 0.217 m"
echo "Traces, the fit (fit.json) and the diagnosis written to target/demo/."
