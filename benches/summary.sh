#!/usr/bin/env bash
# Every figure of BENCHMARKS.md's summary, measured one after another at the current commit:
#
#   benches/summary.sh [DIR]        (default target/bench-summary)
#
# writes into DIR: machine.txt (cores, CPU, rustc, commit, load), step_timing_{1,2,3}.txt
# (three runs of the example: ns per step, ratios, slopes), callgrind_*.txt (instructions per
# step, benches/callgrind.sh), peers.txt (the CasADi peers' time ratios, benches/peers/run.sh:
# python3 and the network on its first run), peer_callgrind.txt (the peers' instructions per
# step: inclusive cost of `run` over its 4000 steps), expansion.txt (three runs of the macro's
# expansion time), build.txt (the example and the models crate rebuilt after a touch) and
# codegen.txt (lines of generated code). Needs valgrind. Run it with nothing else running.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-target/bench-summary}
mkdir -p "$out"
rm -f "$out"/*.txt
{ nproc; grep -m1 'model name' /proc/cpuinfo; rustc --version; git rev-parse --short HEAD; uptime; } \
    > "$out/machine.txt"
cargo build --release -q -p models --example step_timing
cargo build --release -q -p servo-cli
for i in 1 2 3; do
    target/release/examples/step_timing > "$out/step_timing_$i.txt" 2>&1
done
bash benches/callgrind.sh > "$out/callgrind_default.txt" 2>&1
bash benches/callgrind.sh crane/original/fixed crane/substituted/fixed arm/projected/fixed \
    crane/original crane/substituted arm/projected > "$out/callgrind_nonlinear.txt" 2>&1
bash benches/peers/run.sh > "$out/peers.txt" 2>&1
profile=$(mktemp)
trap 'rm -f "$profile"' EXIT
for peer in crane_original crane_substituted arm_projected; do
    for variant in peer unscaled_peer; do
        valgrind --tool=callgrind --callgrind-out-file="$profile" "target/peers/${peer}_$variant" 1 \
            > /dev/null 2>&1
        total=$(callgrind_annotate --inclusive=yes "$profile" 2>/dev/null \
            | grep -E ':run( |$)' | head -1 | awk '{gsub(",", "", $1); print $1}')
        echo "$peer $variant instructions_per_step=$((total / 4000))" >> "$out/peer_callgrind.txt"
    done
done
for i in 1 2 3; do
    cargo run --release -q -p servo-model --example expansion_time -- collocated 16 32 64 \
        >> "$out/expansion.txt" 2>&1
done
{
    touch models/examples/step_timing.rs
    start=$(date +%s%N)
    cargo build --release -q -p models --example step_timing
    echo "example build $(( ($(date +%s%N) - start) / 1000000 )) ms"
    touch models/src/lib.rs
    start=$(date +%s%N)
    cargo build --release -q -p models
    echo "models build $(( ($(date +%s%N) - start) / 1000000 )) ms"
} > "$out/build.txt" 2>&1
for model in models/crane.servo models/mass_on_car.servo models/passive_arm.servo \
    docs/examples/passive_arm_textbook.servo docs/examples/passive_arm_joint.servo; do
    echo "$model $(target/release/servo codegen "$model" | wc -l) lines" >> "$out/codegen.txt"
done
echo "wrote $out"
