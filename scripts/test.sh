#!/usr/bin/env bash
# Installs everything the tests need (the package with its test, sb3 and ray extras: Gymnasium,
# stable-baselines3, torch, Ray, pytest) and runs all of them: Rust (fmt, clippy, cargo test) and
# Python (pytest, including the real Gymnasium and stable-baselines3 checkers).
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m pip install --quiet --upgrade pip
python3 -m pip install --quiet -e ".[test,sb3,ray]"
cargo fmt --all -- --check
cargo clippy --workspace --all-targets -- -D warnings
cargo test --workspace --exclude glider-py
python3 -m pytest -q
