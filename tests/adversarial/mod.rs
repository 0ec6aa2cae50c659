//! Scenes and rays for `accel_adversarial.rs`.

pub mod rays;
pub mod scenes;
