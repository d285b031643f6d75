#!/usr/bin/env bash
# Builds the browser demo into a self-contained static site folder (default dist/web/):
#   index.html, quadsim.js (wasm-bindgen glue), quadsim_bg.wasm (after wasm-opt).
#
#   scripts/build-web.sh            # web-release build, wasm-bindgen, wasm-opt, sizes
#   scripts/build-web.sh --no-opt   # skip wasm-opt (minutes saved; larger wasm)
#   OUT_DIR=somewhere scripts/build-web.sh
#   WEB_PROFILE=release WASM_OPT_FLAGS=-O2 scripts/build-web.sh   # the speed-tuned variant
#
# WEB_PROFILE (default web-release: Cargo.toml's size-tuned profile, opt-level "z", fat LTO, one
# codegen unit) picks the cargo profile; WASM_OPT_FLAGS (default -Oz) the wasm-opt level.
#
# Needs: the wasm32-unknown-unknown target (rustup target add wasm32-unknown-unknown), the
# wasm-bindgen CLI at exactly the version Cargo.toml pins, and node + the npm packages of
# tests/web (npm ci --prefix tests/web) for wasm-opt (binaryen) and the size report.
# Serve the folder with any static server, e.g. `python3 -m http.server -d dist/web 8000`.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
out_dir="${OUT_DIR:-$root/dist/web}"
optimize=1
for arg in "$@"; do
  case "$arg" in
    --no-opt) optimize=0 ;;
    -h|--help) sed -n '2,20p' "$0"; exit 0 ;;
    *) echo "build-web: unknown argument '$arg' (try --help)" >&2; exit 2 ;;
  esac
done

# --- tools -------------------------------------------------------------------------------------
pin="$(sed -n 's/^wasm-bindgen = "=\([0-9.]*\)".*/\1/p' Cargo.toml)"
if [[ -z "$pin" ]]; then
  echo "build-web: Cargo.toml has no exact wasm-bindgen pin (wasm-bindgen = \"=X.Y.Z\")" >&2; exit 1
fi
if ! command -v wasm-bindgen >/dev/null; then
  echo "build-web: wasm-bindgen CLI not found; install it with:" >&2
  echo "  cargo install wasm-bindgen-cli --version $pin" >&2; exit 1
fi
cli="$(wasm-bindgen --version | awk '{print $2}')"
if [[ "$cli" != "$pin" ]]; then
  echo "build-web: wasm-bindgen CLI is $cli but the crate pins $pin; install the pinned one with:" >&2
  echo "  cargo install wasm-bindgen-cli --version $pin --force" >&2; exit 1
fi
if ! rustup target list --installed 2>/dev/null | grep -qx wasm32-unknown-unknown; then
  echo "build-web: missing Rust target; run: rustup target add wasm32-unknown-unknown" >&2; exit 1
fi
wasm_opt="$root/tests/web/node_modules/.bin/wasm-opt"
if [[ $optimize == 1 && ! -x "$wasm_opt" ]]; then
  echo "build-web: wasm-opt not found; run: npm ci --prefix tests/web   (or pass --no-opt)" >&2; exit 1
fi

# --- build -------------------------------------------------------------------------------------
target_dir="${CARGO_TARGET_DIR:-$root/target}"
profile="${WEB_PROFILE:-web-release}"
opt_flags="${WASM_OPT_FLAGS:--Oz}"
echo "build-web: cargo (profile $profile, wasm32-unknown-unknown) ..."
cargo rustc --lib --profile "$profile" --target wasm32-unknown-unknown --crate-type cdylib
wasm="$target_dir/wasm32-unknown-unknown/$profile/quadsim.wasm"

stage="$(mktemp -d)"
trap 'rm -rf "$stage"' EXIT
echo "build-web: wasm-bindgen $cli --target web ..."
wasm-bindgen --target web --no-typescript --out-dir "$stage" --out-name quadsim "$wasm"
if [[ $optimize == 1 ]]; then
  echo "build-web: wasm-opt $opt_flags ..."
  # shellcheck disable=SC2086 # the flags are a list
  "$wasm_opt" $opt_flags "$stage/quadsim_bg.wasm" -o "$stage/quadsim_bg.opt.wasm"
  mv "$stage/quadsim_bg.opt.wasm" "$stage/quadsim_bg.wasm"
fi
cp assets/web/index.html "$stage/"

rm -rf "$out_dir"
mkdir -p "$(dirname "$out_dir")"
cp -r "$stage" "$out_dir"
chmod -R a+rX "$out_dir"

# --- sizes -------------------------------------------------------------------------------------
node -e '
  const fs = require("fs"), zlib = require("zlib");
  const f = process.argv[1], raw = fs.readFileSync(f);
  const gz = zlib.gzipSync(raw, { level: 9 }).length;
  const br = zlib.brotliCompressSync(raw, { params: { [zlib.constants.BROTLI_PARAM_QUALITY]: 11 } }).length;
  const mb = (n) => (n / 1e6).toFixed(2) + " MB";
  console.log(`build-web: ${f}: ${mb(raw.length)} raw, ${mb(gz)} gzip -9, ${mb(br)} brotli -11` +
    (br <= 2e6 ? "  (within the 2 MB compressed target)" : "  (OVER the 2 MB compressed target)"));
' "$out_dir/quadsim_bg.wasm"
echo "build-web: site ready in $out_dir"
