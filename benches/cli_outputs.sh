#!/usr/bin/env bash
# The CLI's outputs over the seed models, every formulation and every method, for comparing
# two builds (a change meant to keep the numbers, e.g. a faster step, must leave them
# byte-identical):
#
#   bash benches/cli_outputs.sh BIN DIR     # BIN: a servo binary; writes DIR/CASE.{out,err}
#   diff -r DIR_BEFORE DIR_AFTER
#
# Each CASE.err ends with the exit status; a refused combination (the projected form of a
# model with geometric constraints) is an output like any other.
set -uo pipefail
bin=$(realpath "$1")
out=$(realpath -m "$2")
cd "$(dirname "$0")/.."
mkdir -p "$out"
run() {
    local name=$1
    shift
    "$bin" "$@" > "$out/$name.out" 2> "$out/$name.err"
    echo "rc $?" >> "$out/$name.err"
}
for method in implicit-euler linear-implicit-euler bdf2 bdf3 bdf4 bdf5 radau3 radau5; do
    for form in original projected substituted extended; do
        run "car_${form}_$method" solve models/mass_on_car.servo \
            --traj 'z=smoothstep(0.5,2.5,0,10,4)' --dt 0.05 --formulation "$form" --method "$method"
        run "crane_${form}_$method" solve models/crane.servo --traj 'zx=smoothstep(0,1,0,6,6)' \
            --traj 'zy=smoothstep(-4,-3,0,6,6)' --dt 0.05 --formulation "$form" --method "$method"
        run "chain_${form}_$method" solve models/chain.servo --const f=4 \
            --traj 'z=smoothstep(0,2,0,15,4)' --dt 0.05 --formulation "$form" --method "$method"
    done
done
run arm_joint solve docs/examples/passive_arm_joint.servo --traj 'z=smoothstep(0.3,1.3,0,2,4)' \
    --t-end 4 --dt 0.01 --formulation projected --method bdf3
run lever_stable_inversion solve models/mass_on_car_lever.servo \
    --traj 'z=smoothstep(0,1,0,5,4)' --stable-inversion --dt 0.01
run sampled solve models/mass_on_car.servo --traj z=@docs/examples/planned_path.csv --dt 0.01 \
    --formulation extended
run crane_analysis analyze models/crane.servo --json
