#!/usr/bin/env bash
# The whole test suite: setup (idempotent), the Rust workspace tests, then the Python tests
# (parity with the Gymnasium reference, driven through the nspg binary), then the Python package
# (built and installed into .venv) and its tests.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash ci/setup.sh
export CARGO_TERM_COLOR=never
# One thread per OpenMP/BLAS pool: tests share 2 cores and run in parallel.
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}"
# Style gates: the project's rustfmt.toml, and clippy with every warning an error.
cargo fmt --all -- --check
cargo clippy --release --workspace --all-targets -- -D warnings
cargo build --release --workspace --bins --examples
cargo test --release --workspace
# `nspg sweep slurm` against a real single-node Slurm started (and stopped) by the script.
NSPG_BIN="$ROOT/target/release/nspg" bash ci/slurm_test.sh
NSPG_BIN="$ROOT/target/release/nspg" .venv/bin/python -m pytest -q -W ignore::DeprecationWarning tests
# The Python package: pip builds it with the venv's maturin through cargo's cache (seconds when
# nothing changed) and installs it like a user would (not editable).
PATH="$ROOT/.venv/bin:$PATH" .venv/bin/python -m pip install -q --no-build-isolation ./bindings
.venv/bin/python -m pytest -q bindings/tests
# The Rust-free wheel, installed into a fresh virtualenv outside the repository (ci/wheel.sh).
bash ci/wheel.sh
