"""Runs the book's marked examples: every ```sh,check and ```python,check block under docs/src,
and checks every relative link of the book, README.md, CONTRIBUTING.md and CHANGELOG.md.

Each block runs in a fresh temporary folder, shell blocks with `bash -euo pipefail` and
Python blocks with the interpreter given by --python, with the release `nspg` binary first on
PATH. A block that fails (or runs past --timeout seconds) is reported with its file and line,
and the script exits non-zero. Usage (ci/test.sh runs it after the Python package is installed):

    python ci/doc_snippets.py --bin target/release --python .venv/bin/python [--only FILE]
"""

import argparse
import os
import pathlib
import re
import subprocess
import sys
import tempfile
import time

FENCE = re.compile(r"^```(sh|python),check\s*$")
LINK = re.compile(r"\]\(([^)#\s]+)(#[^)\s]*)?\)")


def broken_links(files):
    """Relative links (to .md pages and repository files) whose target does not exist."""
    out = []
    for md in files:
        in_code = False
        for n, line in enumerate(md.read_text(encoding="utf-8").splitlines(), 1):
            if line.startswith("```"):
                in_code = not in_code
            if in_code:
                continue
            for m in LINK.finditer(line):
                target = m.group(1)
                if "://" in target or target.startswith("mailto:"):
                    continue
                if not (md.parent / target).exists():
                    out.append(f"{md}:{n}: link to {target}, which does not exist")
    return out


def snippets(root: pathlib.Path):
    """Yields (file, line, language, code) for every marked block under `root`."""
    for md in sorted(root.rglob("*.md")):
        lines = md.read_text(encoding="utf-8").splitlines()
        i = 0
        while i < len(lines):
            m = FENCE.match(lines[i])
            if m:
                start = i + 1
                j = start
                while j < len(lines) and not lines[j].startswith("```"):
                    j += 1
                if j == len(lines):
                    raise SystemExit(f"{md}:{i + 1}: unterminated ```{m.group(1)},check block")
                yield md, i + 1, m.group(1), "\n".join(lines[start:j]) + "\n"
                i = j
            i += 1


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--docs", default="docs/src", help="the book's source folder")
    ap.add_argument("--bin", default="target/release", help="folder holding the nspg binary")
    ap.add_argument("--python", default=sys.executable, help="interpreter for python blocks")
    ap.add_argument("--timeout", type=float, default=300.0, help="seconds per block")
    ap.add_argument("--only", help="run only the blocks of this markdown file")
    args = ap.parse_args()
    root = pathlib.Path(args.docs)
    bin_dir = pathlib.Path(args.bin).resolve()
    # The blocks run in a temporary folder: a relative interpreter path is the caller's.
    python = str(pathlib.Path(args.python).absolute()) if os.sep in args.python else args.python
    if not (bin_dir / "nspg").is_file():
        print(f"doc_snippets: no nspg binary in {bin_dir}; build it first (cargo build --release -p nspg-cli)", file=sys.stderr)
        return 2
    pages = sorted(root.rglob("*.md")) + [p for p in (pathlib.Path(n) for n in ("README.md", "CONTRIBUTING.md", "CHANGELOG.md")) if p.is_file()]
    broken = broken_links(pages)
    for b in broken:
        print(b, file=sys.stderr)
    env = dict(os.environ, PATH=f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}")
    found = list(snippets(root))
    if args.only:
        found = [s for s in found if s[0].resolve() == pathlib.Path(args.only).resolve()]
    if not found:
        print(f"doc_snippets: no ```sh,check or ```python,check blocks under {root}", file=sys.stderr)
        return 2
    failed = 0
    for md, line, lang, code in found:
        with tempfile.TemporaryDirectory(prefix="nspg-doc-") as tmp:
            cmd = ["bash", "-euo", "pipefail", "-c", code] if lang == "sh" else [python, "-c", code]
            t0 = time.monotonic()
            try:
                r = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True, timeout=args.timeout)
                ok, out = r.returncode == 0, r.stdout + r.stderr
            except subprocess.TimeoutExpired as e:
                ok, out = False, f"timed out after {args.timeout:.0f} s\n{e.stdout or ''}{e.stderr or ''}"
            dt = time.monotonic() - t0
        where = f"{md}:{line} ({lang})"
        if ok:
            print(f"ok    {where} {dt:.1f} s")
        else:
            failed += 1
            tail = "\n".join(out.strip().splitlines()[-20:])
            print(f"FAIL  {where} {dt:.1f} s\n{tail}\n", file=sys.stderr)
    print(f"{len(found) - failed}/{len(found)} book examples ran; {len(broken)} broken links in {len(pages)} pages")
    return 1 if failed or broken else 0


if __name__ == "__main__":
    sys.exit(main())
