#!/usr/bin/env bash
# An example CI step: run a shipped scenario and check its results against golden results
# committed beside this script (examples/golden/, written by `flexbeam run` of the same
# scenario). Exit 0 when every CSV column and summary.json number is within the tolerance, 5
# when not (the worst differences are printed), 2 for bad arguments.
#
#   FLEXBEAM=target/release/flexbeam examples/ci-check.sh
#
# Regenerate the golden results after an intended change with
#   flexbeam run scenarios/right_angle.toml --out examples/golden -q
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
flexbeam=${FLEXBEAM:-flexbeam}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$flexbeam" run "$here/../scenarios/right_angle.toml" --out "$out" -q
# rtol 1e-6: the numbers are printed with ten digits and repeat bit for bit on one machine;
# another processor (FMA or not) moves the last few digits only.
"$flexbeam" check "$out/right_angle" --against "$here/golden/right_angle" --rtol 1e-6 --atol 1e-9
