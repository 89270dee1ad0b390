#!/usr/bin/env bash
# Regenerates the book's figures from the specs' `ci` profiles and builds the book.
# Installs mdbook (from crates.io) when it is missing. Usage: bash book/build.sh [PROFILE]
set -euo pipefail
cd "$(dirname "$0")/.."
profile="${1:-ci}"
cargo build --release --locked
for spec in elikoeidis minigolf cartpole; do
  # Exit 1 only says a required claim failed; the tables and figures are written anyway.
  target/release/trmeta run "specs/$spec.toml" --profile "$profile" --quiet >/dev/null || [ $? -eq 1 ]
  mkdir -p "book/src/figures/$spec"
  rm -f "book/src/figures/$spec"/*.svg
  cp "results/$spec/$profile/figures/"*.svg "book/src/figures/$spec/"
  cp "results/$spec/$profile/summary.md" "book/src/figures/$spec/summary.md"
done
if ! command -v mdbook >/dev/null 2>&1; then
  cargo install mdbook --locked
fi
mdbook build book
echo "book written to book/book/index.html"
