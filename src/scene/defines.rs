//! `-D NAME=VALUE` definitions: the parameters of a built-in scene, and the defaults of scene files.

use std::collections::BTreeMap;

/// Named values given with `-D NAME=VALUE`.
#[derive(Clone, Debug, Default)]
pub struct Defines {
    values: BTreeMap<String, String>,
}

/// A bad definition.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum DefineError {
    /// Not `NAME=VALUE`.
    #[error("definition '{0}' is not of the form NAME=VALUE")]
    Syntax(String),
    /// Not a parameter of the scene.
    #[error("scene '{scene}' has no parameter '{name}' (valid: {valid})")]
    Unknown {
        /// The scene.
        scene: String,
        /// Name given.
        name: String,
        /// Valid names.
        valid: String,
    },
    /// Value does not parse or is out of range.
    #[error("bad value '{value}' for scene parameter '{name}': {reason}")]
    Value {
        /// Name.
        name: String,
        /// Value.
        value: String,
        /// Why.
        reason: String,
    },
}

impl Defines {
    /// Parses `NAME=VALUE` strings; a later definition of the same name wins.
    pub fn parse<S: AsRef<str>>(items: &[S]) -> Result<Self, DefineError> {
        let mut values = BTreeMap::new();
        for item in items {
            let item = item.as_ref();
            match item.split_once('=') {
                Some((k, v)) if !k.trim().is_empty() => {
                    values.insert(k.trim().to_string(), v.trim().to_string());
                }
                _ => return Err(DefineError::Syntax(item.to_string())),
            }
        }
        Ok(Self { values })
    }

    /// The raw value of `name`.
    pub fn get_str(&self, name: &str) -> Option<&str> {
        self.values.get(name).map(String::as_str)
    }

    /// All definitions, sorted by name.
    pub fn iter(&self) -> impl Iterator<Item = (&str, &str)> {
        self.values.iter().map(|(k, v)| (k.as_str(), v.as_str()))
    }

    /// True when nothing is defined.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Fails on the first name not in `valid`.
    pub fn check_known(&self, scene: &str, valid: &[&str]) -> Result<(), DefineError> {
        match self.values.keys().find(|k| !valid.contains(&k.as_str())) {
            Some(k) => Err(DefineError::Unknown { scene: scene.into(), name: k.clone(), valid: valid.join(", ") }),
            None => Ok(()),
        }
    }

    /// `name` parsed as `T` within `[min, max]`, or `default` when absent.
    pub fn get<T>(&self, name: &str, default: T, min: T, max: T) -> Result<T, DefineError>
    where
        T: std::str::FromStr + PartialOrd + Copy + std::fmt::Display,
    {
        let Some(v) = self.values.get(name) else {
            return Ok(default);
        };
        crate::settings::parse_in_range(v, min, max).map_err(|reason| DefineError::Value {
            name: name.into(),
            value: v.clone(),
            reason,
        })
    }
}
