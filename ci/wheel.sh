#!/usr/bin/env bash
# The Rust-free wheel: builds it (HDF5 compiled in statically, libmujoco left to the `mujoco`
# wheel), shows its external libraries and what auditwheel says of it, then installs it into a
# fresh virtualenv outside the repository (PyPI's mujoco, gymnasium and numpy only) and runs a
# smoke script there: make, step, render headless, the vector env, datasets. Run by ci/test.sh.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
export CARGO_TERM_COLOR=never
OUT="$ROOT/target/wheel/dist"
rm -rf "$OUT"
# Its own target folder: the static-hdf5 feature rebuilds HDF5's dependents.
CARGO_TARGET_DIR="$ROOT/target/wheel" NSPG_WHEEL=1 PATH="$ROOT/.venv/bin:$PATH" \
  .venv/bin/maturin build -q --release -m bindings/Cargo.toml --features static-hdf5 \
  --compatibility linux --auditwheel skip -i .venv/bin/python -o "$OUT"
WHEEL="$(ls "$OUT"/nspg-*.whl)"
echo "[wheel] built $(basename "$WHEEL")"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
( cd "$TMP" && unzip -q "$WHEEL" 'nspg/_core*.so' )
SO="$(ls "$TMP"/nspg/_core*.so)"
NEEDED="$(readelf -d "$SO" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p' | tr '\n' ' ')"
echo "[wheel] the extension needs: $NEEDED"
for lib in $NEEDED; do
  case "$lib" in
    libmujoco.so.*|libstdc++.so.*|libgcc_s.so.*|libm.so.*|libc.so.*|ld-linux-x86-64.so.*|libdl.so.*|libpthread.so.*|librt.so.*) ;;
    *) echo "[wheel] unexpected library $lib (the wheel must not need it)" >&2; exit 1 ;;
  esac
done
echo "[wheel] auditwheel: $(.venv/bin/auditwheel show "$WHEEL" 2>&1 | tr '\n' ' ' | sed 's/  */ /g')"
python3 -m venv "$TMP/venv"
"$TMP/venv/bin/python" -m pip install -q "$WHEEL"
# The smoke script runs outside the repository, so only the installed wheel can be imported.
cp "$ROOT/ci/wheel_smoke.py" "$TMP/smoke.py"
"$ROOT/target/release/nspg" dataset generate --env Hopper-v5 --steps 300 --seed 0 --out "$TMP/hopper.hdf5" >/dev/null
( cd "$TMP" && env -u LD_LIBRARY_PATH "$TMP/venv/bin/python" smoke.py )
echo "[wheel] smoke test passed in a fresh venv: $("$TMP/venv/bin/python" -m pip freeze | grep -iE '^(nspg|mujoco|gymnasium|numpy)==' | tr '\n' ' ')"
