//! hawk's own JSON files — `summary.json`, `compare.json` / `sweep.json`, `campaign.json`,
//! `bench.json` — written from the types they hold and read back into the same types, so a
//! file hawk reads is checked field by field against what hawk writes.
//!
//! Every file but `bench.json` has its keys in lexical order at every level: it is written
//! through [`serde_json::Value`], whose map (serde_json without `preserve_order`) orders its
//! keys. [`to_sorted_text`] keeps exactly that layout, whatever order a struct declares its
//! fields in.

use serde::de::DeserializeOwned;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Why one of hawk's JSON files could not be read back.
#[derive(Debug, thiserror::Error)]
pub enum JsonFileError {
    /// The file could not be read at all.
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The file is not JSON, or not the JSON of what it should hold.
    #[error("{}: {}{message}", path.display(), key_of(key))]
    Content {
        /// The file.
        path: PathBuf,
        /// The key the reading failed at, e.g. `table[0].methods` (empty: the file's top).
        key: String,
        /// What was wrong there (serde_json's words, with the line and column).
        message: String,
    },
}

fn key_of(key: &str) -> String {
    if key.is_empty() {
        String::new()
    } else {
        format!("key `{key}`: ")
    }
}

/// The text of `value` as hawk writes its JSON files: pretty-printed, keys in lexical order at
/// every level, and a final newline.
pub fn to_sorted_text<T: Serialize>(value: &T) -> serde_json::Result<String> {
    let tree = serde_json::to_value(value)?;
    Ok(serde_json::to_string_pretty(&tree)? + "\n")
}

/// Reads an `f64` that serde_json wrote as `null` because it was not finite (NaN: a figure
/// that could not be measured) back as NaN.
pub fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(<Option<f64> as serde::Deserialize>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// `text`, the content of the file `path`, read as a `T`; an error names the file and the key.
pub fn from_text<T: DeserializeOwned>(path: &Path, text: &str) -> Result<T, JsonFileError> {
    let de = &mut serde_json::Deserializer::from_str(text);
    let parsed: Result<T, _> = serde_path_to_error::deserialize(de);
    let value = parsed.map_err(|e| {
        let key = e.path().to_string();
        JsonFileError::Content {
            path: path.to_path_buf(),
            key: if key == "." { String::new() } else { key },
            message: e.into_inner().to_string(),
        }
    })?;
    Ok(value)
}

/// The file `path` read as a `T`; an error names the file and the key.
pub fn read<T: DeserializeOwned>(path: &Path) -> Result<T, JsonFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| JsonFileError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    from_text(path, &text)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Inner {
        zeta: u32,
        alpha: Option<f64>,
    }

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Doc {
        seeds: Vec<Inner>,
        name: String,
    }

    #[test]
    fn keys_are_sorted_at_every_level_and_read_back() {
        let doc = Doc {
            seeds: vec![Inner {
                zeta: 3,
                alpha: None,
            }],
            name: "x".into(),
        };
        let text = to_sorted_text(&doc).unwrap();
        assert_eq!(
            text,
            "{\n  \"name\": \"x\",\n  \"seeds\": [\n    {\n      \"alpha\": null,\n      \"zeta\": 3\n    }\n  ]\n}\n"
        );
        assert_eq!(from_text::<Doc>(Path::new("d.json"), &text).unwrap(), doc);
    }

    #[test]
    fn a_bad_value_is_named_by_file_and_key() {
        let text = r#"{"name": "x", "seeds": [{"zeta": "three", "alpha": null}]}"#;
        let e = from_text::<Doc>(Path::new("d.json"), text).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.starts_with(
                "d.json: key `seeds[0].zeta`: invalid type: string \"three\", expected u32"
            ),
            "{msg}"
        );
        let e = from_text::<Doc>(Path::new("d.json"), r#"{"seeds": []}"#).unwrap_err();
        assert!(
            e.to_string().starts_with("d.json: missing field `name`"),
            "{e}"
        );
    }
}
