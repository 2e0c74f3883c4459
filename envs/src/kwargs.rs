//! Reading Gymnasium-style keyword arguments from a JSON object, with strict unknown-key errors.

use serde_json::{Map, Value};

use crate::error::{EnvError, Result};

/// A reader over keyword arguments that remembers which names were asked for, so that
/// [`Kwargs::finish`] can reject unknown keys and list the valid ones.
#[derive(Debug)]
pub struct Kwargs {
    env: String,
    map: Map<String, Value>,
    known: Vec<&'static str>,
}

/// Parses a float that may be written as a JSON number or as "inf"/"-inf"/"nan"-free strings.
fn as_f64(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        Value::String(s) => match s.trim().to_ascii_lowercase().as_str() {
            "inf" | "+inf" | "infinity" | "+infinity" => Some(f64::INFINITY),
            "-inf" | "-infinity" => Some(f64::NEG_INFINITY),
            _ => None,
        },
        _ => None,
    }
}

impl Kwargs {
    /// Wraps `value` (must be a JSON object or null) for the env named `env`.
    pub fn new(env: &str, value: &Value) -> Result<Self> {
        let map = match value {
            Value::Null => Map::new(),
            Value::Object(m) => m.clone(),
            other => return Err(EnvError::KwargsNotObject(other.to_string())),
        };
        Ok(Self { env: env.to_string(), map, known: Vec::new() })
    }

    /// An empty set of keyword arguments.
    pub fn empty(env: &str) -> Self {
        Self { env: env.to_string(), map: Map::new(), known: Vec::new() }
    }

    /// The error for a bad value of `key` (naming the env and the key).
    pub fn bad(&self, key: &str, reason: impl Into<String>) -> EnvError {
        EnvError::BadKwarg { env: self.env.clone(), key: key.to_string(), reason: reason.into() }
    }

    fn take(&mut self, key: &'static str) -> Option<Value> {
        self.known.push(key);
        match self.map.remove(key) {
            Some(Value::Null) | None => None,
            Some(v) => Some(v),
        }
    }

    /// A float argument (JSON number, or "inf"/"-inf").
    pub fn f64(&mut self, key: &'static str, default: f64) -> Result<f64> {
        match self.take(key) {
            None => Ok(default),
            Some(v) => as_f64(&v).ok_or_else(|| self.bad(key, format!("expected a number, got {v}"))),
        }
    }

    /// A finite float argument.
    pub fn finite_f64(&mut self, key: &'static str, default: f64) -> Result<f64> {
        let x = self.f64(key, default)?;
        if x.is_finite() { Ok(x) } else { Err(self.bad(key, format!("expected a finite number, got {x}"))) }
    }

    /// A reset noise scale: finite and >= 0 (the references draw `uniform(-s, s)`, which NumPy
    /// refuses for a negative `s`: "high - low < 0").
    pub fn noise_scale(&mut self, key: &'static str, default: f64) -> Result<f64> {
        let x = self.finite_f64(key, default)?;
        if x >= 0.0 { Ok(x) } else { Err(self.bad(key, format!("must be >= 0, got {x}"))) }
    }

    /// A boolean argument.
    pub fn bool(&mut self, key: &'static str, default: bool) -> Result<bool> {
        match self.take(key) {
            None => Ok(default),
            Some(Value::Bool(b)) => Ok(b),
            Some(v) => Err(self.bad(key, format!("expected true or false, got {v}"))),
        }
    }

    /// A positive integer argument.
    pub fn positive_usize(&mut self, key: &'static str, default: usize) -> Result<usize> {
        match self.take(key) {
            None => Ok(default),
            Some(v) => match v.as_u64() {
                Some(n) if n > 0 => usize::try_from(n).map_err(|_| self.bad(key, "too large")),
                _ => Err(self.bad(key, format!("expected a positive integer, got {v}"))),
            },
        }
    }

    /// Strings reach MuJoCo as C strings: a NUL byte would cut them (or panic in the bindings).
    fn no_nul(&self, key: &str, s: String) -> Result<String> {
        match s.find('\0') {
            None => Ok(s),
            Some(i) => Err(self.bad(key, format!("contains a NUL byte at position {i}; names and paths cannot"))),
        }
    }

    /// The string value of `key` without taking it (another reader takes it later).
    pub fn peek_string(&self, key: &str) -> Option<String> {
        self.map.get(key).and_then(|v| v.as_str()).map(str::to_string)
    }

    /// OGBench's `ob_type` (`states` | `pixels`) and nspg's `obs_type` (`state` | `pixels`, left in
    /// place for the render keywords): whether observations are pixels, `default` when neither is
    /// given; an unknown `ob_type` or the two disagreeing is an error naming the key.
    pub fn pixel_obs(&mut self, default: bool) -> Result<bool> {
        let ob_pixels = match self.opt_string("ob_type")?.as_deref() {
            None => None,
            Some("states") => Some(false),
            Some("pixels") => Some(true),
            Some(o) => return Err(self.bad("ob_type", format!("unknown observation type '{o}' (valid: states, pixels)"))),
        };
        let obs_pixels = match self.peek_string("obs_type").as_deref() {
            Some("state") => Some(false),
            Some("pixels") => Some(true),
            _ => None,
        };
        match (ob_pixels, obs_pixels) {
            (Some(a), Some(b)) if a != b => Err(self.bad("obs_type", "obs_type and ob_type disagree")),
            (Some(a), _) | (None, Some(a)) => Ok(a),
            (None, None) => Ok(default),
        }
    }

    /// An optional string argument (no NUL bytes).
    pub fn opt_string(&mut self, key: &'static str) -> Result<Option<String>> {
        match self.take(key) {
            None => Ok(None),
            Some(Value::String(s)) => self.no_nul(key, s).map(Some),
            Some(v) => Err(self.bad(key, format!("expected a string, got {v}"))),
        }
    }

    /// A string-or-integer argument (Ant's `main_body`, Gymnasium's `camera_id`/`camera_name`).
    pub fn name_or_index(&mut self, key: &'static str) -> Result<Option<NameOrIndex>> {
        match self.take(key) {
            None => Ok(None),
            Some(Value::String(s)) => self.no_nul(key, s).map(|s| Some(NameOrIndex::Name(s))),
            Some(v) => match v.as_u64().and_then(|n| usize::try_from(n).ok()) {
                Some(n) => Ok(Some(NameOrIndex::Index(n))),
                None => Err(self.bad(key, format!("expected a name or a non-negative index, got {v}"))),
            },
        }
    }

    /// A `(low, high)` pair, written as a 2-element array; entries may be "inf"/"-inf".
    pub fn range(&mut self, key: &'static str, default: (f64, f64)) -> Result<(f64, f64)> {
        match self.take(key) {
            None => Ok(default),
            Some(Value::Array(a)) if a.len() == 2 => {
                let lo = as_f64(&a[0]).ok_or_else(|| self.bad(key, format!("bad lower bound {}", a[0])))?;
                let hi = as_f64(&a[1]).ok_or_else(|| self.bad(key, format!("bad upper bound {}", a[1])))?;
                if lo > hi {
                    return Err(self.bad(key, format!("lower bound {lo} exceeds upper bound {hi}")));
                }
                Ok((lo, hi))
            }
            Some(v) => Err(self.bad(key, format!("expected [low, high], got {v}"))),
        }
    }

    /// Accepts a key the env takes but ignores (for example Gymnasium's `render_mode` extras).
    pub fn ignored(&mut self, key: &'static str) -> Option<Value> {
        self.take(key)
    }

    /// Fails on any key that no getter asked for, listing the valid ones.
    pub fn finish(self) -> Result<()> {
        if let Some(key) = self.map.keys().next() {
            let mut valid: Vec<&str> = self.known.clone();
            valid.sort_unstable();
            valid.dedup();
            return Err(EnvError::UnknownKwarg { env: self.env, key: key.clone(), valid: valid.join(", ") });
        }
        Ok(())
    }
}

/// A reference to a model element by name or by index.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum NameOrIndex {
    /// By name.
    Name(String),
    /// By index.
    Index(usize),
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn reads_values_and_rejects_unknown_keys() {
        let v = json!({"ctrl_cost_weight": 0.5, "healthy_z_range": [0.7, "inf"], "bogus": 1});
        let mut kw = Kwargs::new("Hopper-v5", &v).expect("object");
        assert_eq!(kw.f64("ctrl_cost_weight", 1e-3).expect("num"), 0.5);
        assert_eq!(kw.range("healthy_z_range", (0.0, 1.0)).expect("range"), (0.7, f64::INFINITY));
        assert!(kw.bool("terminate_when_unhealthy", true).expect("default"));
        let err = kw.finish().expect_err("bogus is unknown").to_string();
        assert!(err.contains("'bogus'") && err.contains("ctrl_cost_weight") && err.contains("healthy_z_range"), "{err}");
    }

    #[test]
    fn type_errors_name_the_key() {
        let v = json!({"frame_skip": -2});
        let mut kw = Kwargs::new("Ant-v5", &v).expect("object");
        let err = kw.positive_usize("frame_skip", 5).expect_err("negative").to_string();
        assert!(err.contains("frame_skip"), "{err}");
        assert!(Kwargs::new("Ant-v5", &json!([1])).is_err());
    }
}
