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
exit "$status"
