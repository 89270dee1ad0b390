#!/usr/bin/env bash
# The book: its figures, status table and spec reference are exactly what the committed
# paper golden and schema render
# (book/render.sh into a temporary directory, compared byte for byte with book/src), the
# column dictionary page is current (a test), mdbook builds it (every {{#include}} found),
# and every relative link and image of the built pages points at a file that exists.
set -euo pipefail
cd "$(dirname "$0")/.."
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
bash book/render.sh "$tmp" >/dev/null
for spec in elikoeidis minigolf cartpole pendulum lqr; do
  diff -r "$tmp/figures/$spec" "book/src/figures/$spec" \
    || { echo "book/src/figures/$spec differs from what golden/$spec/paper renders: run bash book/render.sh"; exit 1; }
done
diff -r "$tmp/figures/pooled" "book/src/figures/pooled" \
  || { echo "book/src/figures/pooled differs from what trmeta aggregate golden/*/paper renders: run bash book/render.sh"; exit 1; }
diff -r "$tmp/figures/sweeps" "book/src/figures/sweeps" \
  || { echo "book/src/figures/sweeps differs from what golden/sweeps renders: run bash book/render.sh"; exit 1; }
diff -r "$tmp/generated" book/src/generated \
  || { echo "book/src/generated/ is stale: run bash book/render.sh"; exit 1; }
echo "-- the book's figures, status table and spec reference equal what golden and the schema render"
bash book/build.sh >/dev/null
python3 - <<'PY'
import html.parser, os, sys, urllib.parse
root = "book/book"
bad = []
class Links(html.parser.HTMLParser):
    def __init__(self, page):
        super().__init__(); self.page = page
    def handle_starttag(self, tag, attrs):
        for k, v in attrs:
            if k in ("href", "src") and v and not v.startswith(("http:", "https:", "#", "mailto:", "data:", "javascript:")):
                path = urllib.parse.urlparse(v).path
                if not path:
                    continue
                target = os.path.normpath(os.path.join(os.path.dirname(self.page), urllib.parse.unquote(path)))
                if not os.path.exists(target):
                    bad.append(f"{os.path.relpath(self.page, root)}: {v}")
for dirpath, _, files in os.walk(root):
    for f in files:
        if f.endswith(".html"):
            p = os.path.join(dirpath, f)
            Links(p).feed(open(p, encoding="utf-8").read())
if bad:
    print("broken links in the built book:"); print("\n".join(sorted(set(bad)))); sys.exit(1)
print("-- mdbook built the book; every relative link and image resolves")
PY
