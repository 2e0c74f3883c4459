#!/usr/bin/env bash
# The whole test suite: setup (idempotent), the Rust workspace tests, then the Python tests
# (parity with the Gymnasium reference, driven through the nspg binary), then the Python package
# (built and installed into .venv) and its tests, the wheel, and the book with its examples.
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
# The learning library depends on no command-line, plotting or progress-bar crate.
if cargo tree -p nspg-agents -e normal --prefix none | grep -E '^(clap|plotters|indicatif) '; then
  echo "test.sh: nspg-agents depends on a CLI, plotting or progress-bar crate (above); they belong to nspg-cli" >&2; exit 1
fi
cargo build --release --workspace --bins --examples
cargo test --release --workspace
# `nspg sweep slurm` against a real single-node Slurm started (and stopped) by the script.
NSPG_BIN="$ROOT/target/release/nspg" bash ci/slurm_test.sh
# Two pytest workers (NSPG_TEST_WORKERS overrides; 0 runs in this process).
WORKERS="${NSPG_TEST_WORKERS:-2}"
NSPG_BIN="$ROOT/target/release/nspg" .venv/bin/python -m pytest -q -n "$WORKERS" -W ignore::DeprecationWarning --durations=15 tests
# The Python package: pip builds it with the venv's maturin through cargo's cache (seconds when
# nothing changed) and installs it like a user would (not editable).
PATH="$ROOT/.venv/bin:$PATH" .venv/bin/python -m pip install -q --no-build-isolation ./bindings
.venv/bin/python -m pytest -q -n "$WORKERS" --durations=10 bindings/tests
# The Rust-free wheel, installed into a fresh virtualenv outside the repository (ci/wheel.sh).
bash ci/wheel.sh
# The book (docs/): it builds, and its marked examples (```sh,check / ```python,check) run
# against the release binary and the installed package; the API docs build without warnings.
.deps/mdbook/bin/mdbook build docs
.venv/bin/python ci/doc_snippets.py --bin target/release --python .venv/bin/python
RUSTDOCFLAGS="-D warnings" cargo doc --release --no-deps --workspace
