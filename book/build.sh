#!/usr/bin/env bash
# Builds the book: renders its figures and status table from the committed paper golden
# (book/render.sh; no run) and runs mdbook, installing it (from crates.io, pinned, into
# target/ci-tools) when missing. Usage: bash book/build.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bash book/render.sh
mdbook=$(command -v mdbook || true)
if [ -z "$mdbook" ]; then
  mdbook="$(pwd)/target/ci-tools/bin/mdbook"
  if [ ! -x "$mdbook" ]; then
    cargo install mdbook --locked --version 0.4.52 --root target/ci-tools --quiet
  fi
fi
"$mdbook" build book
echo "book written to book/book/index.html"
