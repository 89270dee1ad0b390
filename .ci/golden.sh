#!/usr/bin/env bash
# Golden checks (issue 6): every spec's `ci` and `smoke` profiles, run in a fresh temporary
# store, compared byte for byte with golden/<spec>/<profile>/.
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${TRMETA_BIN:-target/release/trmeta}"
status=0
for spec in specs/*.toml; do
  for profile in ci smoke; do
    if "$bin" check "$spec" --profile "$profile" --quiet; then
      :
    else
      echo "golden check FAILED: $spec --profile $profile" >&2
      status=1
    fi
  done
done
# The sweep golden (issue 15): the comparison table of Minigolf ci's λ-range sweep × two
# meta-dataset sizes (6 points, one fresh store), byte for byte.
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
if "$bin" run specs/minigolf.toml --profile ci --sweep lambda-range --sweep 'dataset.sessions=[8, 16]' \
    --store "$tmp/store" --results "$tmp/results" --quiet >/dev/null &&
  diff golden/sweeps/minigolf/ci/lambda-range/compare.csv "$tmp/results/sweep-lambda-range/compare.csv"; then
  echo "ok: golden/sweeps/minigolf/ci/lambda-range/compare.csv matches"
else
  echo "golden check FAILED: minigolf ci sweep lambda-range (compare.csv)" >&2
  status=1
fi
exit "$status"
