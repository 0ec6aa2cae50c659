//! `-D NAME=VALUE` definitions: the parameters of a built-in scene, and the defaults of scene files.

use crate::text::{quote, shorten};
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
    #[error("definition {} is not of the form NAME=VALUE", quote(.0))]
    Syntax(String),
    /// The same name twice.
    #[error("-D {} is given twice ({} and {}); give each parameter once", shorten(.name), quote(.first), quote(.second))]
    Repeated {
        /// The name.
        name: String,
        /// The first definition.
        first: String,
        /// The second.
        second: String,
    },
    /// Not a parameter of the scene.
    #[error("scene '{scene}' has no parameter {} (valid: {valid})", quote(.name))]
    Unknown {
        /// The scene.
        scene: String,
        /// Name given.
        name: String,
        /// Valid names.
        valid: String,
    },
    /// Value does not parse or is out of range.
    #[error("bad value {} for scene parameter '{name}': {reason}", quote(.value))]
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
    /// Parses `NAME=VALUE` strings; a name given twice is an error (which one was meant cannot be known).
    pub fn parse<S: AsRef<str>>(items: &[S]) -> Result<Self, DefineError> {
        let mut values: BTreeMap<String, String> = BTreeMap::new();
        for item in items {
            let item = item.as_ref();
            match item.split_once('=') {
                Some((k, v)) if !k.trim().is_empty() => {
                    let (k, v) = (k.trim(), v.trim());
                    if let Some(prev) = values.get(k) {
                        return Err(DefineError::Repeated {
                            name: k.to_string(),
                            first: format!("{k}={prev}"),
                            second: format!("{k}={v}"),
                        });
                    }
                    values.insert(k.to_string(), v.to_string());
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
