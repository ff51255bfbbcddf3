#!/usr/bin/env bash
# The CasADi peer of servo's generated crane (issue 17): CasADi-generated C for the crane's
# original and substituted formulations, driven by the same implicit-Euler Newton loop as
# servo's runtime (newton_ie.c), each against `step_timing`'s `crane/FORM` (the general
# integrator) and `crane/FORM/fixed` (FixedEuler) in the same invocation (all take the same
# number of Newton iterations: the loops agree).
#
#   bash benches/peers/run.sh [REPS]
#
# Optional, not part of CI: installs casadi from PyPI into a virtual environment under
# target/peers (python3 with venv and pip), builds with cc, needs network access once.
set -euo pipefail
cd "$(dirname "$0")/../.."
reps=${1:-31}
dir=target/peers
mkdir -p "$dir"
if [ ! -x "$dir/venv/bin/python" ]; then
    python3 -m venv "$dir/venv"
    "$dir/venv/bin/pip" install --quiet casadi
fi
cargo build --release -q -p models --example step_timing
for form in original substituted; do
    "$dir/venv/bin/python" benches/peers/crane_casadi.py "$dir" "$form" > /dev/null
    flag=""
    if [ "$form" = substituted ]; then flag=-DSUBSTITUTED; fi
    cc -O2 $flag -o "$dir/crane_${form}_peer" benches/peers/newton_ie.c "$dir/crane_$form.c" \
        -I"$dir" -lm
    servo=$(target/release/examples/step_timing --exact --reps "$reps" "crane/$form" \
        "crane/$form/fixed" 2> /dev/null)
    peer=$("$dir/crane_${form}_peer" "$reps" 2> "$dir/crane_${form}_peer.stderr")
    echo "$servo"
    echo "$peer"
    ns() { grep -F "$2 " <<< "$1" | sed -n 's/.*ns_per_step=\([0-9.]*\).*/\1/p' | head -1; }
    p=$(sed -n 's/.*ns_per_step=\([0-9.]*\).*/\1/p' <<< "$peer" | head -1)
    awk -v s="$(ns "$servo" "crane/$form")" -v x="$(ns "$servo" "crane/$form/fixed")" \
        -v p="$p" -v f="$form" 'BEGIN {
            printf "crane/%s servo/casadi ratio=%.3f\n", f, s / p
            printf "crane/%s/fixed servo/casadi ratio=%.3f\n", f, x / p
        }'
done
