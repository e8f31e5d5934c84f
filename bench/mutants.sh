#!/usr/bin/env bash
# Mutation testing of the physics (issue 18): plants one small bug at a time (cargo-mutants) in
# the modules that hold the model and its numerics, rebuilds, and runs the test suite; a mutant
# the suite does not catch is a test that is missing (or an equivalent change, explained in
# docs/testing.md). Configuration: .cargo/mutants.toml (release profile, nextest, fail fast).
#
#   bench/mutants.sh                    # all physics modules (hours on 2 cores)
#   bench/mutants.sh crates/flexbeam/src/fe/stiffening.rs  # some files
#   UNIT_FIRST=1 bench/mutants.sh crates/flexbeam/src/solve/linalg.rs  # against the unit tests alone: a
#                                       # survivor is a verdict only once rerun without it
#
# Needs `cargo install cargo-mutants --locked` and cargo-nextest. Writes mutants.out/.
set -euo pipefail
cd "$(dirname "$0")/.."
files=("$@")
if [ ${#files[@]} -eq 0 ]; then
  files=(crates/flexbeam/src/fe/element.rs crates/flexbeam/src/fe/assembly.rs crates/flexbeam/src/fe/stiffening.rs crates/flexbeam/src/model/motion.rs crates/flexbeam/src/time/linear.rs crates/flexbeam/src/time/nonlinear.rs crates/flexbeam/src/time/scheme.rs
         crates/flexbeam/src/analysis/vibration.rs crates/flexbeam/src/fe/reduction.rs crates/flexbeam/src/analysis/recovery.rs crates/flexbeam/src/fe/nonlinear.rs
         crates/flexbeam/src/analysis/statics.rs crates/flexbeam/src/model/structure.rs crates/flexbeam/src/solve/blocklu.rs crates/flexbeam/src/solve/linalg.rs
         crates/flexbeam/src/analysis/loads.rs crates/flexbeam/src/solve/solver.rs crates/flexbeam/src/solve/sparse.rs crates/flexbeam/src/fe/damping.rs
         crates/flexbeam/src/model/table.rs crates/flexbeam/src/model/spline.rs crates/flexbeam/src/analysis/simulation.rs)
fi
args=()
for f in "${files[@]}"; do args+=(--file "$f"); done
if [ "${UNIT_FIRST:-0}" = 1 ]; then args+=(--cargo-arg=--lib); fi
date -u +"started %Y-%m-%dT%H:%M:%SZ"
cargo mutants --jobs 1 --timeout 180 --build-timeout 600 "${args[@]}" || true
date -u +"finished %Y-%m-%dT%H:%M:%SZ"
echo "outcomes: mutants.out/outcomes.json; survivors: mutants.out/missed.txt"
