#!/usr/bin/env bash
# Reports the browser demo's wasm sizes (raw/gzip/brotli) and navigation-to-first-frame time in
# headless chromium; exits non-zero if a target (2 MB compressed, 2 s) is missed.
# Run scripts/build-web.sh first; needs `npm ci --prefix tests/web` and Debian's chromium.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
exec node "$root/tests/web/metrics.mjs" "$@"
