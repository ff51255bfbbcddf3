#!/usr/bin/env bash
# Instructions per step of step_timing cases, counted by valgrind's callgrind: repeatable
# whatever the machine's load, so a change to the step can be judged on a noisy machine.
#
#   benches/callgrind.sh [CASE ...]
#
# CASE is a case name as step_timing prints it (default: the generated mass-on-car on the
# general integrator and on FixedEuler, the same model written by hand on the runtime, and the
# solver written entirely by hand). Each case runs alone (`--exact --reps 1`: 3 warm-up runs
# and 1 timed run of 1000 steps); the count is the inclusive cost over the 4000 steps of
# `Integrator::step_with` (cases on the general integrator), of `fixed_steps` (`/fixed`: the
# loop of steps on FixedEuler) or of `HandSolver::run` (the hand-written solver, whose run
# includes forming and factoring its matrix once), each with the reference evaluated in every
# step. Needs valgrind.
set -euo pipefail
cd "$(dirname "$0")/.."
cases=("$@")
if [ ${#cases[@]} -eq 0 ]; then
    cases=(mass_on_car/original mass_on_car/original/fixed mass_on_car/original/hand
        mass_on_car/original/hand_solver mass_on_car/original/hand_solver/servo_reference
        mass_on_car/original/hand_solver/reciprocal_pivots)
fi
cargo build --release -q -p models --example step_timing
bin=target/release/examples/step_timing
out=$(mktemp)
trap 'rm -f "$out"' EXIT
for case in "${cases[@]}"; do
    valgrind --tool=callgrind --callgrind-out-file="$out" "$bin" --exact --reps 1 "$case" \
        > /dev/null 2>&1
    if [[ "$case" == */hand_solver* ]]; then
        symbol='HandSolver<_> as step_timing::Case>::run'
    elif [[ "$case" == */fixed ]]; then
        symbol='step_timing::fixed_steps'
    else
        symbol='Integrator<D>::step_with'
    fi
    total=$(callgrind_annotate --inclusive=yes "$out" 2>/dev/null \
        | grep -F "$symbol" | head -1 | awk '{gsub(",", "", $1); print $1}')
    if [ -z "$total" ]; then
        echo "$case: no $symbol in the profile (is the case name right?)"
        continue
    fi
    echo "$case instructions_per_step=$((total / 4000))"
done
