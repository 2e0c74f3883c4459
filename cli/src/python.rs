//! Finding the project's Python interpreter (the `.venv` that `ci/setup.sh` makes), for the
//! commands that measure or compare against the Python references.

use std::path::PathBuf;

/// The interpreter to use: `$NSPG_PYTHON`, else `.venv/bin/python` in the current directory or
/// one of its parents, else `python3` from `PATH`.
pub fn interpreter() -> PathBuf {
    if let Some(p) = std::env::var_os("NSPG_PYTHON") {
        return PathBuf::from(p);
    }
    if let Ok(mut dir) = std::env::current_dir() {
        loop {
            let candidate = dir.join(".venv/bin/python");
            if candidate.is_file() {
                return candidate;
            }
            if !dir.pop() {
                break;
            }
        }
    }
    PathBuf::from("python3")
}

/// Runs `script` (Python source) with `args` in [`interpreter`] (extra environment `envs`) and
/// returns the number under `key` in the last JSON line it prints; the error names the failure.
pub fn run_json_script(script: &str, args: &[String], envs: &[(&str, &str)], key: &str) -> anyhow::Result<f64> {
    let mut cmd = std::process::Command::new(interpreter());
    cmd.arg("-c").arg(script).args(args);
    for (k, v) in envs {
        cmd.env(k, v);
    }
    let out = cmd.output()?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        anyhow::bail!("{}", err.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("the script failed"));
    }
    let last = out.stdout.rsplit(|b| *b == b'\n').find(|l| !l.is_empty()).unwrap_or(b"{}");
    let v: serde_json::Value = serde_json::from_slice(last)?;
    v.get(key).and_then(serde_json::Value::as_f64).ok_or_else(|| anyhow::anyhow!("no '{key}' in the script output"))
}
