#!/usr/bin/env bash
# Reproducible-builds style determinism checks (issue 6): run one spec's `ci` profile under
# conditions that must not matter and compare the result tables byte for byte:
#   - thread count (1 vs 2);
#   - CPU: the same binary under `qemu-x86_64 -cpu Nehalem` (no AVX, AVX2 or AVX-512),
#     qemu-user installed from Debian when missing;
#   - working directory and absolute path of the spec, TZ, LANG/LC_ALL;
#   - the environment as its model file (`--set env.model=…`, specs/envs/<spec>.toml), native
#     and under Nehalem: the same bytes as the built-in environment's run;
#   - the pinned metafeature bits (tests/metafeatures_pinned_bits.rs, knn and ksg) under Nehalem.
# manifest.json is excluded: it is the one file that records machine facts (threads, CPU
# features); every other file must be identical.
set -euo pipefail
cd "$(dirname "$0")/.."
root="$(pwd)"

bin="$(realpath "${TRMETA_BIN:-target/release/trmeta}")"
spec="$(realpath "${DETERMINISM_SPEC:-specs/minigolf.toml}")"
profile="${DETERMINISM_PROFILE:-ci}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

# Extra arguments of every run (the model runs set env.model).
extra=()

# run DIR SPEC THREADS [PREFIX...]: one full run into DIR/{store,results}.
run() {
  local dir="$1" spec_path="$2" threads="$3"
  shift 3
  mkdir -p "$dir"
  local rc=0
  "$@" "$bin" run "$spec_path" --profile "$profile" --threads "$threads" --quiet \
    ${extra[@]+"${extra[@]}"} --store "$dir/store" --results "$dir/results" >"$dir/stdout" 2>"$dir/stderr" || rc=$?
  # Exit 1 with results written means a required claim failed: a result, not an error.
  if [ "$rc" -ne 0 ] && { [ "$rc" -ne 1 ] || [ ! -f "$dir/results/curves.csv" ]; }; then
    cat "$dir/stderr" >&2
    echo "determinism: run in $dir failed with exit code $rc" >&2
    exit 1
  fi
}

# same WHAT DIR_A DIR_B: the results of two runs are byte-identical.
same() {
  if diff -r -q --exclude=manifest.json "$2/results" "$3/results" >/dev/null; then
    echo "determinism ok: $1 ($(find "$2/results" -type f ! -name manifest.json | wc -l) files identical)"
  else
    echo "determinism FAILED: $1" >&2
    diff -r --exclude=manifest.json "$2/results" "$3/results" | head -40 >&2
    exit 1
  fi
}

run "$work/threads1" "$spec" 1
run "$work/threads2" "$spec" 2
same "--threads 1 vs --threads 2" "$work/threads1" "$work/threads2"

# Another working directory, another absolute path to (a copy of) the spec, another time
# zone and locale.
elsewhere="$work/some where/else"
mkdir -p "$elsewhere"
cp "$spec" "$elsewhere/"
(cd "$elsewhere" && run "$work/environment" "$(basename "$spec")" 2 \
  env TZ=Asia/Kathmandu LANG=de_DE.UTF-8 LC_ALL=de_DE.UTF-8)
same "working directory, spec path, TZ, LANG/LC_ALL" "$work/threads2" "$work/environment"

if ! command -v qemu-x86_64 >/dev/null 2>&1; then
  echo "determinism: installing qemu-user (for qemu-x86_64 -cpu Nehalem)"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq >/dev/null
  apt-get install -y -qq qemu-user >/dev/null
fi
run "$work/nehalem" "$spec" 2 qemu-x86_64 -cpu Nehalem
# The metafeatures' pinned bits (knn in every dimension, the knn and ksg vectors, recorded on
# an AVX-512 machine) under Nehalem too: cargo's target runner puts the test binary under qemu.
(cd "$root" && CARGO_TARGET_X86_64_UNKNOWN_LINUX_GNU_RUNNER="qemu-x86_64 -cpu Nehalem" \
  cargo test --release --locked -q --test metafeatures_pinned_bits >"$work/pins.out" 2>&1) \
  || { cat "$work/pins.out" >&2; echo "determinism FAILED: pinned metafeature bits under Nehalem" >&2; exit 1; }
echo "determinism ok: pinned knn and ksg metafeature bits under qemu-x86_64 -cpu Nehalem"
same "native CPU vs qemu-x86_64 -cpu Nehalem" "$work/threads2" "$work/nehalem"
# A model environment: the spec's environment declared in its model file (the interpreter's
# transcendentals go through libm), native and under Nehalem.
extra=(--set "env.model=\"$root/specs/envs/$(basename "$spec")\"")
run "$work/model" "$spec" 2
run "$work/model-nehalem" "$spec" 2 qemu-x86_64 -cpu Nehalem
extra=()
same "built-in environment vs its model file" "$work/threads2" "$work/model"
same "model file: native CPU vs qemu-x86_64 -cpu Nehalem" "$work/model" "$work/model-nehalem"
# Show that the two runs really saw different CPUs (the manifest records detected features).
for d in threads2 nehalem; do
  printf 'cpu features seen by the %s run: %s\n' "$d" \
    "$(tr -d '\n ' <"$work/$d/results/manifest.json" | grep -o '"cpu_features":\[[^]]*\]' || echo '?')"
done
cd "$root"
