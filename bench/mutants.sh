#!/usr/bin/env bash
# Mutation testing of the physics (issue 18): plants one small bug at a time (cargo-mutants) in
# the modules that hold the model and its numerics, rebuilds, and runs the test suite; a mutant
# the suite does not catch is a test that is missing (or an equivalent change, explained in
# MUTANTS.md). Configuration: .cargo/mutants.toml (profile `quick`, nextest, fail fast).
#
#   bench/mutants.sh                    # all physics modules (hours on 2 cores)
#   bench/mutants.sh src/fe/stiffening.rs  # some files
#   UNIT_FIRST=1 bench/mutants.sh src/solve/linalg.rs  # against the unit tests alone: a
#                                       # survivor is a verdict only once rerun without it
#
# Needs `cargo install cargo-mutants --locked` and cargo-nextest. Writes mutants.out/.
set -euo pipefail
cd "$(dirname "$0")/.."
files=("$@")
if [ ${#files[@]} -eq 0 ]; then
  files=(src/fe/element.rs src/fe/assembly.rs src/fe/stiffening.rs src/model/motion.rs src/solve/integrate.rs
         src/analysis/vibration.rs src/fe/reduction.rs src/analysis/recovery.rs src/fe/nonlinear.rs
         src/analysis/statics.rs src/model/structure.rs src/solve/blocklu.rs src/solve/linalg.rs
         src/analysis/loads.rs src/solve/solver.rs src/solve/sparse.rs src/fe/damping.rs
         src/model/table.rs src/model/spline.rs)
fi
args=()
for f in "${files[@]}"; do args+=(--file "$f"); done
if [ "${UNIT_FIRST:-0}" = 1 ]; then args+=(--cargo-arg=--lib); fi
date -u +"started %Y-%m-%dT%H:%M:%SZ"
cargo mutants --jobs 1 --timeout 180 --build-timeout 600 "${args[@]}" || true
date -u +"finished %Y-%m-%dT%H:%M:%SZ"
echo "outcomes: mutants.out/outcomes.json; survivors: mutants.out/missed.txt"
