#!/usr/bin/env bash
# Installs everything the tests need (the package with its test and sb3 extras: Gymnasium,
# stable-baselines3, torch, pytest) and runs all of them: Rust (fmt, clippy, cargo test) and
# Python (pytest, including the real Gymnasium and stable-baselines3 checkers).
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m pip install --quiet --upgrade pip
python3 -m pip install --quiet -e ".[test,sb3]"
cargo fmt --all -- --check
cargo clippy --workspace --all-targets -- -D warnings
cargo test --workspace --exclude glider-py
python3 -m pytest -q
