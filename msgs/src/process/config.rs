//! TOML configuration: optional and partial files over documented defaults.

use std::path::{Path, PathBuf};

use serde::{de::DeserializeOwned, Serialize};

/// Why a configuration could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config {path}: {source}")]
    Read {
        /// File path.
        path: PathBuf,
        /// I/O error.
        source: std::io::Error,
    },
    /// The file is not valid TOML for this process.
    #[error("invalid config {path}: {message}")]
    Parse {
        /// File path.
        path: PathBuf,
        /// Parser message (names the key and line).
        message: String,
    },
}

/// Load `T` from `path` (missing keys take `T::default()` through `#[serde(default)]`), or the
/// defaults when no path is given. With `print`, writes the effective config as TOML to stdout.
pub fn load_config<T: DeserializeOwned + Serialize + Default>(path: Option<&Path>, print: bool) -> Result<T, ConfigError> {
    let cfg = match path {
        None => T::default(),
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|source| ConfigError::Read { path: p.to_path_buf(), source })?;
            toml::from_str(&text).map_err(|e| ConfigError::Parse { path: p.to_path_buf(), message: e.to_string() })?
        }
    };
    if print {
        match toml::to_string_pretty(&cfg) {
            Ok(s) => print!("{s}"),
            Err(e) => eprintln!("cannot print config: {e}"),
        }
    }
    Ok(cfg)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Serialize, Deserialize, PartialEq)]
    #[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
    struct Demo {
        rate_hz: f64,
        name: String,
    }
    impl Default for Demo {
        fn default() -> Self {
            Self { rate_hz: 1000.0, name: "x".into() }
        }
    }

    #[test]
    fn partial_file_keeps_defaults_and_unknown_key_is_an_error_naming_it() {
        let dir = std::env::temp_dir().join(format!("hq_cfg_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.toml");
        std::fs::write(&p, "rate-hz = 500.0\n").unwrap();
        let d: Demo = load_config(Some(&p), false).unwrap();
        assert_eq!(d, Demo { rate_hz: 500.0, name: "x".into() });
        std::fs::write(&p, "rate-hz = 500.0\nbogus = 1\n").unwrap();
        let e = load_config::<Demo>(Some(&p), false).unwrap_err();
        assert!(e.to_string().contains("bogus"), "{e}");
        let e = load_config::<Demo>(Some(&dir.join("missing.toml")), false).unwrap_err();
        assert!(matches!(e, ConfigError::Read { .. }));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
