//! Node parameters as serde structs, settable by dotted key (`--set shadow.samples=16`).
//!
//! A node keeps its parameters in one `#[derive(Serialize, Deserialize)]` struct with
//! documented defaults and implements [`Params::validate`]; [`set`] then gives it
//! key=value setting, with typed errors naming the key, for free.

use crate::error::ParamError;
use serde::{de::DeserializeOwned, Serialize};
use serde_json::Value;

/// A node's parameter struct.
pub trait Params: Serialize + DeserializeOwned + Clone {
    /// Range checks; the message names what is wrong.
    fn validate(&self) -> Result<(), String> {
        Ok(())
    }
}

/// Checks a whole parameter struct given in code (not through [`set`]) as `set`
/// checks each value: its [`Params::validate`] error as a [`ParamError`] naming
/// `name` and the struct's JSON.
pub fn check<P: Params>(name: &str, p: &P) -> Result<(), ParamError> {
    p.validate().map_err(|reason| ParamError::InvalidValue {
        key: name.to_string(),
        value: serde_json::to_string(p).unwrap_or_default(),
        reason,
    })
}

/// The parameters as a JSON object.
pub fn to_value<P: Params>(p: &P) -> Value {
    serde_json::to_value(p).unwrap_or(Value::Null)
}

/// Keys of a parameter struct (top-level fields), sorted.
pub fn keys<P: Params>(p: &P) -> Vec<String> {
    match to_value(p) {
        Value::Object(m) => m.keys().cloned().collect(),
        _ => Vec::new(),
    }
}

/// Sets field `key` of `p` from the text `value` (JSON syntax; bare words are strings).
/// `prefix` is the node label, used in error messages. On error `p` is unchanged.
pub fn set<P: Params>(p: &mut P, prefix: &str, key: &str, value: &str) -> Result<(), ParamError> {
    let full = format!("{prefix}.{key}");
    let mut obj = match to_value(p) {
        Value::Object(m) => m,
        _ => serde_json::Map::new(),
    };
    if !obj.contains_key(key) {
        return Err(ParamError::UnknownKey {
            key: full,
            valid: obj.keys().map(|k| format!("{prefix}.{k}")).collect(),
        });
    }
    let parsed: Value =
        serde_json::from_str(value).unwrap_or_else(|_| Value::String(value.to_string()));
    let invalid = |reason: String| ParamError::InvalidValue {
        key: full.clone(),
        value: value.to_string(),
        reason,
    };
    // JSON has no NaN or infinity, and a literal past f64's range (1e400)
    // does not parse as a number: these arrive here as strings, so name them
    // as the numbers they were meant to be
    if let Value::String(text) = &parsed {
        if text.trim().parse::<f64>().is_ok_and(|f| !f.is_finite()) {
            return Err(invalid("must be finite".into()));
        }
    }
    obj.insert(key.to_string(), parsed);
    let next: P = serde_json::from_value(Value::Object(obj)).map_err(|e| invalid(e.to_string()))?;
    next.validate().map_err(invalid)?;
    *p = next;
    Ok(())
}

/// Splits `key=value`.
pub fn split_assignment(s: &str) -> Result<(&str, &str), ParamError> {
    s.split_once('=')
        .map(|(k, v)| (k.trim(), v.trim()))
        .filter(|(k, _)| !k.is_empty())
        .ok_or_else(|| ParamError::Malformed(s.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Clone, Serialize, Deserialize, PartialEq, Debug)]
    struct P {
        samples: u32,
        scale: f32,
    }
    impl Params for P {
        fn validate(&self) -> Result<(), String> {
            if self.samples == 0 {
                return Err("samples must be at least 1".into());
            }
            Ok(())
        }
    }

    #[test]
    fn sets_and_rejects() {
        let mut p = P {
            samples: 24,
            scale: 0.875,
        };
        set(&mut p, "shadow", "samples", "16").unwrap();
        assert_eq!(p.samples, 16);
        let e = set(&mut p, "shadow", "sample", "3").unwrap_err();
        assert_eq!(
            e,
            ParamError::UnknownKey {
                key: "shadow.sample".into(),
                valid: vec!["shadow.samples".into(), "shadow.scale".into()]
            }
        );
        assert!(matches!(
            set(&mut p, "shadow", "samples", "-1"),
            Err(ParamError::InvalidValue { .. })
        ));
        assert!(matches!(
            set(&mut p, "shadow", "samples", "0"),
            Err(ParamError::InvalidValue { .. })
        ));
        assert!(matches!(
            set(&mut p, "shadow", "scale", "abc"),
            Err(ParamError::InvalidValue { .. })
        ));
        for v in ["NaN", "inf", "-infinity", "1e400"] {
            match set(&mut p, "shadow", "scale", v) {
                Err(ParamError::InvalidValue { reason, .. }) => {
                    assert_eq!(reason, "must be finite", "{v}")
                }
                other => panic!("{v}: {other:?}"),
            }
        }
        assert_eq!(
            p,
            P {
                samples: 16,
                scale: 0.875
            }
        );
        assert_eq!(split_assignment("a.b=3").unwrap(), ("a.b", "3"));
        assert!(split_assignment("a.b").is_err());
    }
}
