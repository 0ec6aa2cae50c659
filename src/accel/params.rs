//! Named parameters of acceleration structures (`--accel-param KEY=VALUE`).
//!
//! As in pbrt, a structure reads its own parameters and anything it does not know is an error, naming the valid
//! keys, rather than a silently ignored typo.

use std::str::FromStr;

/// A parameter a structure accepts.
#[derive(Clone, Copy, Debug)]
pub struct ParamSpec {
    /// Key.
    pub key: &'static str,
    /// Default value, as text.
    pub default: &'static str,
    /// What it does.
    pub help: &'static str,
}

/// `KEY=VALUE` pairs given for the structure being built.
#[derive(Clone, Debug, Default)]
pub struct AccelParams {
    pairs: Vec<(String, String)>,
}

/// A parameter problem.
#[derive(Debug, thiserror::Error)]
pub enum ParamsError {
    /// Not of the form `KEY=VALUE`.
    #[error("acceleration parameter '{0}' is not of the form KEY=VALUE")]
    Syntax(String),
    /// A key the structure does not have.
    #[error("unknown parameter '{key}' for acceleration structure '{accel}' (valid: {valid})")]
    Unknown {
        /// The key given.
        key: String,
        /// The structure.
        accel: String,
        /// Its keys.
        valid: String,
    },
    /// A value that does not parse or is out of range.
    #[error("bad value '{value}' for acceleration parameter '{key}': {reason}")]
    Value {
        /// The key.
        key: String,
        /// The value given.
        value: String,
        /// What is wrong.
        reason: String,
    },
}

impl AccelParams {
    /// Parses `KEY=VALUE` strings.
    pub fn parse<S: AsRef<str>>(items: &[S]) -> Result<Self, ParamsError> {
        let mut pairs = Vec::new();
        for item in items {
            let item = item.as_ref();
            let (k, v) = item.split_once('=').ok_or_else(|| ParamsError::Syntax(item.to_string()))?;
            if k.trim().is_empty() {
                return Err(ParamsError::Syntax(item.to_string()));
            }
            pairs.push((k.trim().to_string(), v.trim().to_string()));
        }
        Ok(Self { pairs })
    }

    /// Sets a parameter (later settings win).
    pub fn set(&mut self, key: &str, value: &str) {
        self.pairs.push((key.to_string(), value.to_string()));
    }

    /// Fails on the first key that is not in `specs`.
    pub fn check_known(&self, accel: &str, specs: &[ParamSpec]) -> Result<(), ParamsError> {
        for (k, _) in &self.pairs {
            if !specs.iter().any(|s| s.key == k) {
                let valid = if specs.is_empty() {
                    "none".to_string()
                } else {
                    specs.iter().map(|s| s.key).collect::<Vec<_>>().join(", ")
                };
                return Err(ParamsError::Unknown { key: k.clone(), accel: accel.to_string(), valid });
            }
        }
        Ok(())
    }

    /// The value of `key` parsed as `T`, or `default` (also for the value `auto`); values outside `[min, max]` are
    /// errors.
    pub fn get<T>(&self, key: &str, default: T, min: T, max: T) -> Result<T, ParamsError>
    where
        T: FromStr + PartialOrd + Copy + std::fmt::Display,
    {
        // `auto` asks for the default explicitly (the structure's own choice, where it has one).
        let Some((_, v)) = self.pairs.iter().rev().find(|(k, _)| k == key).filter(|(_, v)| v != "auto") else {
            return Ok(default);
        };
        crate::settings::parse_in_range(v, min, max).map_err(|reason| ParamsError::Value {
            key: key.to_string(),
            value: v.clone(),
            reason,
        })
    }
}
