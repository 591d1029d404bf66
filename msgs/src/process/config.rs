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
    /// A `--set KEY=VALUE` override is malformed, or the settings with the overrides are not
    /// valid for this process.
    #[error("invalid --set {item}: {message}")]
    Set {
        /// The override(s).
        item: String,
        /// What is wrong.
        message: String,
    },
}

/// Puts one `KEY=VALUE` override into `table`. KEY may be dotted (`weights.position-xy`) to
/// reach a sub-table; VALUE is a TOML value (`2`, `0.5`, `true`, `[1, 2]`, `"free"`), and
/// anything that does not parse as one is taken as a string (`foot-slip=free`).
pub fn apply_override(table: &mut toml::Table, item: &str) -> Result<(), ConfigError> {
    let bad = |message: &str| ConfigError::Set { item: item.to_string(), message: message.to_string() };
    let (key, value) = item.split_once('=').ok_or_else(|| bad("expected KEY=VALUE"))?;
    let path: Vec<&str> = key.trim().split('.').map(str::trim).collect();
    if path.iter().any(|k| k.is_empty()) {
        return Err(bad("empty key"));
    }
    let value = value.trim();
    let value = match toml::from_str::<toml::Table>(&format!("v = {value}")) {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(value.into())),
        Err(_) => toml::Value::String(value.into()),
    };
    let (last, parents) = path.split_last().expect("split yields at least one key");
    let mut at = table;
    for k in parents {
        at = match at.entry(k.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new())) {
            toml::Value::Table(t) => t,
            _ => return Err(bad(&format!("`{k}` is a value, not a table"))),
        };
    }
    at.insert(last.to_string(), value);
    Ok(())
}

/// Load `T` from `path` (missing keys take `T::default()` through `#[serde(default)]`), or the
/// defaults when no path is given. With `print`, writes the effective config as TOML to stdout.
pub fn load_config<T: DeserializeOwned + Serialize + Default>(path: Option<&Path>, print: bool) -> Result<T, ConfigError> {
    load_config_with(path, &[], print)
}

/// [`load_config`] with `--set KEY=VALUE` overrides ([`apply_override`]) on top of the file, in
/// order: a variation of a shipped settings file without a copy of it (`launch --set
/// planner.real-time-iterations=2`). Unknown keys are errors as in a file.
pub fn load_config_with<T: DeserializeOwned + Serialize + Default>(path: Option<&Path>, sets: &[String], print: bool) -> Result<T, ConfigError> {
    let mut table = match path {
        None => toml::Table::new(),
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|source| ConfigError::Read { path: p.to_path_buf(), source })?;
            toml::from_str(&text).map_err(|e| ConfigError::Parse { path: p.to_path_buf(), message: e.to_string() })?
        }
    };
    for item in sets {
        apply_override(&mut table, item)?;
    }
    let cfg: T = match (path, sets.is_empty()) {
        (None, true) => T::default(),
        (Some(p), true) => toml::Value::Table(table).try_into().map_err(|e| ConfigError::Parse { path: p.to_path_buf(), message: e.to_string() })?,
        (_, false) => toml::Value::Table(table).try_into().map_err(|e| ConfigError::Set { item: sets.join(" "), message: e.to_string() })?,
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

    #[derive(Debug, Default, Serialize, Deserialize, PartialEq)]
    #[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
    struct Nested {
        demo: Demo,
        mode: String,
        list: Vec<u32>,
    }

    #[test]
    fn overrides_go_on_top_of_the_file_and_reach_sub_tables() {
        let dir = std::env::temp_dir().join(format!("hq_cfg_set_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("n.toml");
        std::fs::write(&p, "mode = 'a'\n[demo]\nrate-hz = 500.0\nname = 'file'\n").unwrap();
        let sets = ["demo.rate-hz=250.5".to_string(), "mode=free".into(), "list=[1, 2]".into()];
        let n: Nested = load_config_with(Some(&p), &sets, false).unwrap();
        assert_eq!(n, Nested { demo: Demo { rate_hz: 250.5, name: "file".into() }, mode: "free".into(), list: vec![1, 2] });
        // Without a file: the defaults, then the override.
        let n: Nested = load_config_with(None, &["demo.name=\"x y\"".to_string()], false).unwrap();
        assert_eq!(n.demo, Demo { rate_hz: 1000.0, name: "x y".into() });
        // Unknown keys, wrong types and malformed items are errors that name the item.
        for item in ["demo.bogus=1", "demo.rate-hz=fast", "rate-hz", "=1", "mode.x=1"] {
            let e = load_config_with::<Nested>(Some(&p), &[item.to_string()], false).unwrap_err();
            assert!(matches!(e, ConfigError::Set { .. }), "{item}: {e}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
