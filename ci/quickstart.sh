#!/usr/bin/env bash
# The main job of the README: setup (idempotent), build, then `nspg quickstart`.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash ci/setup.sh
cargo build --release -p nspg-cli --bin nspg
exec "$ROOT/target/release/nspg" quickstart "$@"
