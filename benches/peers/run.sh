#!/usr/bin/env bash
# The CasADi peers of servo's generated models (issue 17): CasADi-generated C for the crane's
# original and substituted formulations and for the two-link arm with a passive joint
# (projected), driven by the same implicit-Euler Newton loop as servo's runtime
# (newton_ie.c), each against `step_timing`'s `MODEL/FORM` (the general integrator) and
# `MODEL/FORM/fixed` (FixedEuler) in the same invocation. Prints step_timing's and the peer's
# lines, `CASE servo/casadi ratio=` per servo case, a line where a servo case's Newton
# iterations per step differ from the peer's (none: the loops agree), and for the arm the
# largest difference between the peer's final state and `servo solve`'s (the tape on the
# general integrator, same model, reference, dt and method). Each peer factors the Newton
# matrix as the runtime does (index-weight column scaling and row equilibration); a second
# build of each, `MODEL/FORM/casadi_unscaled` (newton_ie.c -DUNSCALED), factors it unscaled.
#
#   bash benches/peers/run.sh [REPS [ROUNDS]]
#
# Each comparison runs ROUNDS times (default 9), servo's cases and the peers in turn, each
# invocation with REPS repetitions (default 31) of which it reports the median; the figures
# printed are the medians over the rounds, so a disturbance of one invocation does not decide
# a ratio.
#
# Optional, not part of CI: installs casadi from PyPI into a virtual environment under
# target/peers (python3 with venv and pip), builds with cc, needs network access once. The
# arm's equations are translated from `servo codegen` (arm_casadi.py), so servo-cli is built
# too.
set -euo pipefail
cd "$(dirname "$0")/../.."
reps=${1:-31}
rounds=${2:-9}
dir=target/peers
mkdir -p "$dir"
if [ ! -x "$dir/venv/bin/python" ]; then
    python3 -m venv "$dir/venv"
    "$dir/venv/bin/pip" install --quiet casadi
fi
cargo build --release -q -p models --example step_timing
cargo build --release -q -p servo-cli
timing=target/release/examples/step_timing

# The median of FIELD (ns_per_step, newton_iters_per_step) over the lines of case NAME in TEXT.
field() {
    grep -F "$2 " <<< "$1" | sed -n "s/.*$3=\([0-9.]*\).*/\1/p" | sort -g |
        awk '{ v[NR] = $1 } END { if (NR) print v[int((NR + 1) / 2)] }' || true
}

# compare CASE SERVO PEER: the medians of step_timing's CASE and CASE/fixed and of the peer
# (CASE/casadi), the ratios, and the iterations' check.
compare() {
    local case=$1 servo=$2 peer=$3 c
    for c in "$case" "$case/fixed"; do
        echo "$c ns_per_step=$(field "$servo" "$c" ns_per_step) newton_iters_per_step=$(field "$servo" "$c" newton_iters_per_step) (median of $rounds rounds)"
    done
    echo "$case/casadi ns_per_step=$(field "$peer" "$case/casadi" ns_per_step) newton_iters_per_step=$(field "$peer" "$case/casadi" newton_iters_per_step) (median of $rounds rounds)"
    local p pi
    p=$(field "$peer" "$case/casadi" ns_per_step)
    pi=$(field "$peer" "$case/casadi" newton_iters_per_step)
    for c in "$case" "$case/fixed"; do
        awk -v s="$(field "$servo" "$c" ns_per_step)" -v p="$p" -v c="$c" \
            'BEGIN { if (s == "" || p == "") printf "%s servo/casadi ratio=n/a\n", c;
                     else printf "%s servo/casadi ratio=%.3f\n", c, s / p }'
        if [ "$(field "$servo" "$c" newton_iters_per_step)" != "$pi" ]; then
            echo "$c: Newton iterations per step differ from the peer's ($pi)"
        fi
    done
}

# unscaled CASE SERVO PEER: FixedEuler against the peer that factors the Newton matrix
# unscaled (CASE/casadi_unscaled).
unscaled() {
    echo "$1/casadi_unscaled ns_per_step=$(field "$3" "$1/casadi_unscaled" ns_per_step) (median of $rounds rounds)"
    awk -v s="$(field "$2" "$1/fixed" ns_per_step)" \
        -v p="$(field "$3" "$1/casadi_unscaled" ns_per_step)" -v c="$1" \
        'BEGIN { if (s != "" && p != "") printf "%s/fixed servo/casadi_unscaled ratio=%.3f\n", c, s / p }'
}

# measure CASE NAME CFLAGS: the peer of $dir/NAME.c built twice (the runtime's scaled
# factorization, and -DUNSCALED: its pivots may differ, its iterations do not), step_timing's
# CASE and CASE/fixed and the two peers run in turn ROUNDS times, and the comparisons.
measure() {
    local case=$1 name=$2 flags=$3 r servo="" peer="" bare=""
    # $flags unquoted: zero or more words.
    cc -O2 $flags -o "$dir/${name}_peer" benches/peers/newton_ie.c "$dir/$name.c" -I"$dir" -lm
    cc -O2 $flags -DUNSCALED -o "$dir/${name}_unscaled_peer" benches/peers/newton_ie.c \
        "$dir/$name.c" -I"$dir" -lm
    for r in $(seq "$rounds"); do
        servo+=$'\n'$("$timing" --exact --reps "$reps" "$case" "$case/fixed" 2> /dev/null)
        peer+=$'\n'$("$dir/${name}_peer" "$reps" 2> "$dir/${name}_peer.stderr")
        bare+=$'\n'$("$dir/${name}_unscaled_peer" "$reps" 2> "$dir/${name}_unscaled_peer.stderr")
    done
    compare "$case" "$servo" "$peer"
    unscaled "$case" "$servo" "$bare"
}

# The crane, original and substituted.
for form in original substituted; do
    "$dir/venv/bin/python" benches/peers/crane_casadi.py "$dir" "$form" > /dev/null
    flag=""
    if [ "$form" = substituted ]; then flag=-DSUBSTITUTED; fi
    measure "crane/$form" "crane_$form" "$flag"
done

# The two-link arm with a passive joint, projected: 0.3 -> 1.3 rad in 2 s, s = 4.
model=docs/examples/passive_arm_joint.servo
target/release/servo codegen "$model" > "$dir/passive_arm_joint.rs"
"$dir/venv/bin/python" benches/peers/arm_casadi.py "$dir" "$dir/passive_arm_joint.rs" > /dev/null
measure arm/projected arm_projected -DARM
target/release/servo solve "$model" --traj 'z=smoothstep(0.3,1.3,0,2,4)' --dt 0.01 \
    --t-end 10 --formulation projected --method implicit-euler --no-verify \
    --out "$dir/arm_projected_servo.csv" 2> /dev/null
for peer in arm_projected_peer arm_projected_unscaled_peer; do
    awk -F, -v peer="$(grep '^# final state:' "$dir/$peer.stderr")" -v name="$peer" '
        NR == 1 && $0 !~ /^t,a,b,der\(a\),der\(b\),T,newton_iterations/ { bad = 1 }
        NR > 1 { iters += $7; last = $0 }  # the row of t = 0 has 0 iterations
        END {
            if (bad) { print "arm/projected: unexpected columns in servo solve'"'"'s CSV"; exit }
            split(last, s, ","); split(peer, p, " ")
            d = 0
            for (j = 1; j <= 5; j++) { x = p[j + 3] - s[j + 1]; if (x < 0) x = -x; if (x > d) d = x }
            printf "arm/projected servo solve (tape) newton_iters_per_step=%.3f; final state max|%s - servo|=%.1e\n",
                iters / (NR - 2), name, d
        }' "$dir/arm_projected_servo.csv"
done
