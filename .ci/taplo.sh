#!/usr/bin/env bash
# taplo (the TOML language server's CLI) against the committed schema, as an editor sees the
# specs: every spec is valid and formatted as written (`.taplo.toml`), and taplo flags an
# out-of-range value (`test.ci_level = 1.5`) and a bad key inside a profile
# (`test = { runz = 3, … }` in `[profiles.ci]`) — what the schema's ranges and typed profiles
# are for. Installs @taplo/cli (pinned) with npm into target/ci-tools when missing.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
tools="$root/target/ci-tools"
taplo="$tools/node_modules/.bin/taplo"
if [ ! -x "$taplo" ]; then
  mkdir -p "$tools"
  npm install --prefix "$tools" --no-audit --no-fund --silent @taplo/cli@0.7.0 >/dev/null
fi
export RUST_LOG=warn

echo "-- taplo check / fmt --check of specs/ (.taplo.toml)"
"$taplo" check
"$taplo" fmt --check

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/specs" "$work/schema"
cp schema/trmeta.schema.json "$work/schema/"
python3 - "$work" <<'PY'
import sys
work = sys.argv[1]
s = open("specs/minigolf.toml").read()
assert "[test]\n" in s and "[profiles.ci]\n" in s
open(f"{work}/specs/range.toml", "w").write(s.replace("[test]\n", "[test]\nci_level = 1.5\n", 1))
open(f"{work}/specs/profile.toml", "w").write(
    s.replace("[profiles.ci]\n", "[profiles.ci]\nseeed = 3\n", 1))
head, ci = s.split("[profiles.ci]\n", 1)
assert "test = { runs = " in ci
open(f"{work}/specs/nested.toml", "w").write(
    head + "[profiles.ci]\n" + ci.replace("test = { runs = ", "test = { runz = ", 1))
PY
expect_flagged() { # file, what the message must say
  local out
  if out=$(cd "$work" && "$taplo" check "specs/$1" 2>&1); then
    echo "taplo accepted specs/$1:"; echo "$out"; exit 1
  fi
  if ! grep -q -- "$2" <<<"$out"; then
    echo "taplo refused specs/$1 but without \"$2\":"; echo "$out"; exit 1
  fi
  echo "   flagged $1: $(grep -m1 '^error' <<<"$out")"
}
echo "-- taplo flags what trmeta validate refuses"
expect_flagged range.toml "1.5 is greater than or equal to the maximum of 1.0"
expect_flagged profile.toml "'seeed' was unexpected"
expect_flagged nested.toml "'runz' was unexpected"
# …and trmeta itself refuses the same files.
for f in range profile nested; do
  if "$root/target/release/trmeta" validate "$work/specs/$f.toml" >/dev/null 2>&1; then
    echo "trmeta validate accepted $f.toml"; exit 1
  fi
done
echo "-- taplo: ok"
