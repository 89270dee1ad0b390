#!/usr/bin/env bash
# The paper-scale golden: `trmeta check SPEC --profile paper` (a fresh store, every stage,
# every table compared byte for byte with golden/<spec>/paper/), timed with /usr/bin/time.
# Usage: bash .ci/paper.sh [SPEC[:PROFILE] ...]   (default: elikoeidis minigolf cartpole, and
# PROFILE paper). CI runs `elikoeidis elikoeidis:extended minigolf` (seconds, seconds and
# ≈ 6 minutes on 2 cores); cartpole's (5 replicates) takes ≈ 80 minutes on 2 cores and is run by hand (the
# book's Figure 3 chapter), and so are pendulum's and lqr's (≈ 7 minutes each: `bash
# .ci/paper.sh pendulum lqr`), to keep CI's time.
set -euo pipefail
cd "$(dirname "$0")/.."
specs=("$@")
[ ${#specs[@]} -gt 0 ] || specs=(elikoeidis minigolf cartpole)
cargo build --release --locked -q
for arg in "${specs[@]}"; do
  spec="${arg%%:*}"
  profile=paper
  [ "$arg" = "$spec" ] || profile="${arg#*:}"
  echo "-- $spec $profile"
  if [ -x /usr/bin/time ]; then
    /usr/bin/time -f "   $spec $profile: %e s wall, %U s user, %S s sys" \
      target/release/trmeta check "specs/$spec.toml" --profile "$profile" --quiet
  else
    time target/release/trmeta check "specs/$spec.toml" --profile "$profile" --quiet
  fi
done
