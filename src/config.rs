//! Reading configuration files: the YAML of `config/`, a node's parameter
//! file, a preset. Strict parsing (unknown keys are errors), a size bound,
//! and errors that name the file and the key. Each file's own types and
//! ranges live with what it configures (`model::ModelConfig`,
//! `world::SimConfig`, ...).

use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read {path}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    /// Malformed YAML, a missing or unknown key, or a value of the wrong type.
    #[error("{origin}: {message}")]
    Parse { origin: String, message: String },
    /// A well-formed value outside its allowed range.
    #[error("{origin}: {key}: {message}")]
    Invalid {
        origin: String,
        key: String,
        message: String,
    },
}

/// Parses YAML into `T`; yaml_serde's messages already name the key's path
/// and position.
pub fn parse_yaml<T: serde::de::DeserializeOwned>(
    text: &str,
    origin: &str,
) -> Result<T, ConfigError> {
    yaml_serde::from_str(text).map_err(|e| {
        let mut message = e.to_string();
        if let Some(loc) = e.location().filter(|_| !message.contains(" at line ")) {
            message += &format!(" at line {} column {}", loc.line(), loc.column());
        }
        ConfigError::Parse {
            origin: origin.to_string(),
            message,
        }
    })
}

/// Parses, then runs `validate`, whose `(key, message)` failure becomes
/// [`ConfigError::Invalid`].
pub fn parse_validated<T: serde::de::DeserializeOwned>(
    text: &str,
    origin: &str,
    validate: impl FnOnce(&T) -> Result<(), (String, String)>,
) -> Result<T, ConfigError> {
    let cfg: T = parse_yaml(text, origin)?;
    validate(&cfg).map_err(|(key, message)| ConfigError::Invalid {
        origin: origin.to_string(),
        key,
        message,
    })?;
    Ok(cfg)
}

/// The largest configuration file read (a path to a device or a huge file
/// must not exhaust memory).
pub const MAX_CONFIG_BYTES: u64 = 4 << 20;

pub fn read_file(path: &Path) -> Result<String, ConfigError> {
    read_bounded(path, MAX_CONFIG_BYTES).map_err(|source| ConfigError::Read {
        path: path.display().to_string(),
        source,
    })
}

/// A text file of at most `limit` bytes.
pub fn read_bounded(path: &Path, limit: u64) -> std::io::Result<String> {
    use std::io::Read;
    let mut text = String::new();
    std::fs::File::open(path)?
        .take(limit + 1)
        .read_to_string(&mut text)?;
    if text.len() as u64 > limit {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("more than {limit} bytes: not a configuration file"),
        ));
    }
    Ok(text)
}

/// Collects the first range violation, with the key that caused it.
#[derive(Default)]
pub struct Checks {
    pub first_failure: Option<(String, String)>,
}

impl Checks {
    pub fn fail(&mut self, key: &str, message: String) {
        self.first_failure.get_or_insert((key.to_string(), message));
    }

    pub fn range(&mut self, key: &str, v: f64, lo: f64, hi: f64) {
        if !(v.is_finite() && (lo..=hi).contains(&v)) {
            self.fail(key, format!("must be a number in [{lo}, {hi}], got {v}"));
        }
    }
}
