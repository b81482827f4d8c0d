#!/usr/bin/env bash
# Build sc and run its main job on the built-in data: the paper's Sec. 5.2 simulation
# (paper parameters, iq = 0.4 A, 2 s at 1 ms, RK4), then the same run with the adaptive
# integrator as a reference, then identification of the paper's Table 1 parameters from the
# shipped trace. A later issue extends this to diagnosis.
set -euo pipefail
cd "$(dirname "$0")/.."
echo "== building sc (release)"
cargo build --release -p sc-cli
SC=target/release/sc
mkdir -p target/demo
echo "== sc simulate: the paper's Sec. 5.2 run (RK4, dt = 1 ms)"
"$SC" simulate --params data/paper_params.json --input const:0.4 --t-end 2 --dt 0.001 \
    --out target/demo/paper_sec52.csv
echo "== the same with the adaptive Dormand-Prince pair (rtol 1e-12)"
"$SC" simulate --method adaptive --rtol 1e-12 --out target/demo/paper_sec52_adaptive.csv
echo "== samples at t = 0.5, 1.0, 1.5, 2.0 s (t, theta, omega, alpha, iq, x_b, v_b)"
awk -F, 'NR==1 || $1=="0.5" || $1=="1" || $1=="1.5" || $1=="2"' target/demo/paper_sec52.csv
echo "Reference (PHYSICS.md Sec. 6): theta = 6.93983366, 14.08477511, 21.65439969, 29.38250370 rad"
echo "== sc identify: recover m1, m2, m3, r, l from that trace (default RGA, seed 0)"
"$SC" identify --rga data/paper_sec52.csv --out target/demo/fit.json
echo "Truth (Sec. 5.1): m1 = 0.232 kg, m2 = 0.332 kg, m3 = 0.600 kg, r = 0.030 m, l = 0.217 m"
echo "Traces and the fit (fit.json) written to target/demo/."
