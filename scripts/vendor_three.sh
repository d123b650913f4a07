#!/usr/bin/env bash
# Rebuild dualweld_sim/view/assets/three.bundle.min.js: three.js from the npm registry, the
# parts pass.html uses (assets/three.entry.js) bundled and minified by esbuild into one classic
# script that defines the global THREE (a page opened from disk cannot import ES modules).
# Needs node and npm; writes nothing but the bundle and the licence.
set -euo pipefail
version="${1:-0.187.0}"
here="$(cd "$(dirname "$0")/.." && pwd)"
assets="$here/dualweld_sim/view/assets"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
cd "$tmp"
npm init -y >/dev/null
npm install --no-audit --no-fund "three@$version" esbuild@0.28.2 >/dev/null
cp "$assets/three.entry.js" entry.js
npx esbuild entry.js --bundle --minify --format=iife --global-name=THREE --legal-comments=none \
  --outfile="$assets/three.bundle.min.js"
cp node_modules/three/LICENSE "$assets/three.LICENSE"
echo "three $version -> $assets/three.bundle.min.js ($(wc -c < "$assets/three.bundle.min.js") bytes)"
