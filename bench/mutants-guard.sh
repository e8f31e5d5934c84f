#!/usr/bin/env bash
# CI's cheap mutation guard (issue 18): plants the bugs an outside audit once found the suite
# blind to, one at a time, in a copy of the tree, and requires the named test to fail on each.
# A full cargo-mutants run takes hours on 2 cores (docs/testing.md); this takes a few minutes.
#
#   bench/mutants-guard.sh        # from anywhere; exit 0 when every planted bug is caught
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d)
export CARGO_TARGET_DIR="${GUARD_TARGET_DIR:-$root/target/guard}"
# In a target folder shared with the tree's own builds (GUARD_TARGET_DIR, as .ci/run sets), the
# last mutant's flexbeam binaries would look fresh to the tree's next build: remove them.
cleanup() {
  rm -rf "$work"
  if [ -n "${GUARD_TARGET_DIR:-}" ]; then (cd "$root" && cargo clean --release -p flexbeam -p flexbeam-cli --quiet) || true; fi
}
trap cleanup EXIT
tar -C "$root" --exclude=./target --exclude=./mutants.out --exclude=./results -cf - . | tar -C "$work" -xf -
cd "$work"
cargo build --release --locked --test integration --quiet

# file | python expression turning the source text s into the mutant | test that must fail
plant() {
  local file=$1 edit=$2 test=$3 what=$4
  cp "$file" "$file.orig"
  local verdict=0
  planted=$((planted + 1))
  if ! python3 -c "import sys; p=sys.argv[1]; s=open(p).read(); t=$edit; assert t != s, 'pattern not found'; open(p,'w').write(t)" "$file"; then
    echo "NOT PLANTED: $what (in $file): its pattern is no longer in the code; the guard needs updating"; verdict=1
  elif ! cargo build --release --locked --test integration --quiet 2>"$work/build.log"; then
    echo "UNVIABLE: $what (in $file): the mutant does not build; the guard needs updating"; cat "$work/build.log"; verdict=1
  elif cargo test --release --locked --test integration "$test" -- --exact >"$work/test.log" 2>&1; then
    echo "NOT CAUGHT: $what (in $file; $test passed)"; verdict=1
  elif ! grep -q "test result: FAILED. 0 passed; 1 failed" "$work/test.log"; then
    echo "UNCLEAR: $what: $test did not fail by an assertion"; tail -20 "$work/test.log"; verdict=1
  else
    echo "caught: $what (by $test)"
    caught=$((caught + 1))
  fi
  mv "$file.orig" "$file"
  return $verdict
}

failed=0
caught=0
planted=0
plant crates/flexbeam/src/time/linear.rs "s.replace('2.0 * state.omega', '0.0 * state.omega').replace('2.0 * s.omega', '0.0 * s.omega')" \
  references::right_angle_joint_follows_the_nonlinear_reference "no Coriolis term 2 omega G in the linear time loop" || failed=1
plant crates/flexbeam/src/fe/nonlinear.rs "s.replace('self.rotate(self.motion.hub_position(t))', 'self.rotate(self.motion.hub_position(t).map(|x| -x))').replace('self.rotate(self.motion.hub_velocity(t))', 'self.rotate(self.motion.hub_velocity(t).map(|x| -x))').replace('self.rotate(self.motion.hub_acceleration(t))', 'self.rotate(self.motion.hub_acceleration(t).map(|x| -x))')" \
  nonlinear::hub_translation_agrees_with_the_linear_model_at_small_amplitude "hub translation reversed in the nonlinear model" || failed=1
plant crates/flexbeam/src/analysis/vibration.rs "s.replace('* (2.0 * omega)', '* (0.0 * omega)')" \
  analytic::coriolis_coupled_chordwise_frequencies_match_the_published_table "no Coriolis matrix in modes" || failed=1
plant crates/flexbeam/src/output.rs "s.replace('tmp.persist(&path).map_err(|e| OutputError { path: path.clone(), reason: e.error })?;', 'std::fs::copy(tmp.path(), &path).map_err(|e| OutputError { path: path.clone(), reason: e })?;')" \
  cli::a_run_killed_while_it_writes_leaves_each_result_complete "result files copied in place instead of renamed" || failed=1
plant crates/flexbeam-cli/src/cli.rs "s.replace('bars.last().expect(\"pushed\").1.set_position(step as u64);', 'bars.last().expect(\"pushed\").1.set_position(step as u64); if step % 1000 == 0 { eprint!(\"\\\\r{step}\"); }')" \
  cli::the_progress_bar_is_drawn_on_a_terminal_and_silent_in_a_pipe "progress printed to stderr in a pipe" || failed=1
# Issue 37's audit: physics no test checked, each planted the way the audit did.
plant crates/flexbeam/src/analysis/loads.rs "s.replace('structure.parent_beam(k).is_some_and(|p| outboard[b][p])', 'structure.parent_beam(k) == Some(b)')" \
  loads::a_tree_of_three_levels_carries_its_grandchildren_at_the_root "root loads without the grandchildren of a tree" || failed=1
plant crates/flexbeam/src/model/scenario.rs "s.replace('layout.beams.push(Beam { length, angle,', 'let angle = match mount { Mount::Beam(k) => angle + layout.beams[k].angle, _ => angle }; layout.beams.push(Beam { length, angle,')" \
  loads::a_tree_of_three_levels_carries_its_grandchildren_at_the_root "a joint angle read relative to the parent beam" || failed=1
plant crates/flexbeam/src/fe/assembly.rs "s.replace('out.axpy(-c[LoadTerm::SpinSquared], self.centrifugal_mass());', 'out.axpy(-c[LoadTerm::SpinSquared], &self.mass);')" \
  structures::rotary_inertia_takes_no_part_in_the_spin_softening "spin softening of the rotary inertia (M for M_t)" || failed=1
plant crates/flexbeam/src/fe/nonlinear.rs "s.replace('let beta = self.damping.map_or(0.0, |d| d.beta);', 'let beta = 0.0;', 1)" \
  loads::damped_section_loads_agree_between_the_models "beta damping left out of the nonlinear root loads" || failed=1
plant crates/flexbeam/src/fe/assembly.rs "s.replace('lowest_eigenpairs(&self.stiffness, self.stiffness_product(), &self.mass, count)', 'lowest_eigenpairs(&self.stiffness, &self.stiffness, &self.mass, count)')" \
  structures::the_lowest_modes_of_a_two_beam_structure_do_not_drift_with_the_mesh "the eigensolver's K x from the assembled band" || failed=1
# Issue 41: the frame translation's changes within the hub-body step (a free hub's acceleration).
plant crates/flexbeam/src/time/linear.rs "s.replace('Scalar::Load(_) => -(scalar.of(&self.to) - scalar.of(from)),', 'Scalar::Load(LoadTerm::HubX | LoadTerm::HubY) => 0.0,\\n            Scalar::Load(_) => -(scalar.of(&self.to) - scalar.of(from)),')" \
  hub_body::a_push_along_a_floating_beam_stiffens_it_as_it_accelerates "the frame's acceleration held where the step's matrix was formed" || failed=1
# Issue 38: the layers depend one way; an upward import must fail the layer test.
plant crates/flexbeam/src/fe/element.rs "s.replace('use crate::model::structure::Element;', 'use crate::model::structure::Element;\\n#[allow(unused_imports)]\\nuse crate::study::auto::Plan;')" \
  layers::layers_depend_one_way "an upward import (fe naming study)" || failed=1
# The closing line CI's log is read by: each planted bug a test caught is a pass.
echo "guard: $caught passed, $((planted - caught)) failed"
exit $failed
