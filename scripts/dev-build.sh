#!/usr/bin/env bash
# Rebuild the extension in place for an editable install (faster than `pip install -e .`):
# compiles crates/glider-py in release mode and copies it to python/glider_gym/_core.abi3.so.
set -euo pipefail
cd "$(dirname "$0")/.."
target="${CARGO_TARGET_DIR:-target}"
cargo build --release -p glider-py --features pyo3/extension-module --quiet
cp "$target/release/lib_core.so" python/glider_gym/_core.abi3.so.tmp
mv python/glider_gym/_core.abi3.so.tmp python/glider_gym/_core.abi3.so
