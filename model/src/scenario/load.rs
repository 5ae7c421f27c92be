//! Loading: TOML text (+ `KEY=VALUE` overrides) → validated [`Scenario`].

use serde::Deserialize;
use toml::de::DeTable;

use super::error::{ErrorKind, ScenarioError};
use super::locate::{self, Seg};
use super::schema::Scenario;

/// Splits a CLI argument `KEY=VALUE` at its first `=`; `None` when there is no `=` or no key.
pub fn split_override(arg: &str) -> Option<(String, String)> {
    let (k, v) = arg.split_once('=')?;
    let k = k.trim();
    (!k.is_empty()).then(|| (k.to_string(), v.trim().to_string()))
}

impl Scenario {
    /// Parses and validates a scenario; `origin` (e.g. the file path) is named in every error.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Scenario, ScenarioError> {
        Self::with_overrides(text, origin, &[])
    }

    /// Like [`Scenario::from_toml_str`], with `KEY=VALUE` overrides applied to the parsed TOML
    /// before deserialising. Keys are dotted paths (`params.D_com`, `n_threats`,
    /// `init.uav[0].speed`); missing tables on the way are created, so any key of the schema
    /// can be set. A value is parsed as a TOML value (`2000`, `[1, 2]`, `true`, `"x"`) and
    /// falls back to a plain string (`safety=apf`). An unknown key is an error naming it.
    pub fn with_overrides(
        text: &str,
        origin: &str,
        overrides: &[(String, String)],
    ) -> Result<Scenario, ScenarioError> {
        let mut scenario = if overrides.is_empty() {
            parse_text(text, origin)?
        } else {
            parse_with_overrides(text, origin, overrides)?
        };
        scenario.origin = origin.to_string();
        scenario.validate().map_err(|mut e| {
            let overridden = overrides.iter().any(|(k, _)| {
                e.key == *k
                    || e.key.starts_with(&format!("{k}."))
                    || e.key.starts_with(&format!("{k}["))
            });
            if overridden {
                e.reason.push_str(" (value set by an override)");
            } else if let Some(off) = locate::offset_of(text, &e.key) {
                e.line_col = Some(locate::line_col(text, off));
            }
            e
        })?;
        Ok(scenario)
    }
}

fn parse_text(text: &str, origin: &str) -> Result<Scenario, ScenarioError> {
    toml::from_str::<Scenario>(text).map_err(|e| text_error(text, origin, &e))
}

/// A TOML error of the origin's own text, with the key it belongs to and its line/column.
fn text_error(text: &str, origin: &str, e: &toml::de::Error) -> ScenarioError {
    let syntax = DeTable::parse(text).is_err();
    let kind = if syntax {
        ErrorKind::Syntax
    } else {
        ErrorKind::Schema
    };
    let mut err = ScenarioError::new(kind, origin, "<document>", e.message().trim());
    if let Some(span) = e.span() {
        err.line_col = Some(locate::line_col(text, span.start));
        let missing = e
            .message()
            .strip_prefix("missing field `")
            .and_then(|rest| rest.split('`').next());
        err.key = if syntax {
            locate::lexical_path_at(text, span.start)
        } else if let Some(field) = missing {
            let mut segs = locate::table_path_at(text, span.start).unwrap_or_default();
            segs.push(Seg::Key(field.to_string()));
            locate::render_path(&segs)
        } else {
            locate::path_at(text, span.start).unwrap_or_else(|| "<document>".into())
        };
    }
    err
}

fn parse_with_overrides(
    text: &str,
    origin: &str,
    overrides: &[(String, String)],
) -> Result<Scenario, ScenarioError> {
    let base: toml::Table = toml::from_str(text).map_err(|e| text_error(text, origin, &e))?;
    let mut doc = toml::Value::Table(base.clone());
    for (k, v) in overrides {
        apply(&mut doc, k, v, origin)?;
    }
    match Scenario::deserialize(doc) {
        Ok(s) => Ok(s),
        Err(e) => {
            // Blame the file when it is broken by itself (with line/column) …
            parse_text(text, origin)?;
            // … else the first override after which the document no longer deserialises.
            let mut doc = toml::Value::Table(base);
            for (k, v) in overrides {
                apply(&mut doc, k, v, origin)?;
                if let Err(e) = Scenario::deserialize(doc.clone()) {
                    return Err(override_error(origin, k, &e));
                }
            }
            Err(override_error(origin, "<overrides>", &e))
        }
    }
}

fn override_error(origin: &str, key: &str, e: &toml::de::Error) -> ScenarioError {
    let detail = e.to_string().trim().replace('\n', " ");
    ScenarioError::new(
        ErrorKind::Override,
        origin,
        key,
        format!("override rejected: {detail}"),
    )
}

/// Sets `key` (dotted path) of `doc` to the parsed `raw` value.
fn apply(doc: &mut toml::Value, key: &str, raw: &str, origin: &str) -> Result<(), ScenarioError> {
    let segs = locate::parse_path(key).ok_or_else(|| {
        ScenarioError::new(
            ErrorKind::Override,
            origin,
            key,
            "malformed override key (expected a dotted path such as `params.D_com` or `init.uav[0].speed`)",
        )
    })?;
    set(doc, &segs, parse_value(raw))
        .map_err(|reason| ScenarioError::new(ErrorKind::Override, origin, key, reason))
}

/// A TOML value if `raw` is one (exactly one), else `raw` as a string.
fn parse_value(raw: &str) -> toml::Value {
    toml::from_str::<toml::Table>(&format!("v = {raw}"))
        .ok()
        .filter(|t| t.len() == 1)
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()))
}

fn set(v: &mut toml::Value, segs: &[Seg], new: toml::Value) -> Result<(), String> {
    let Some((first, rest)) = segs.split_first() else {
        *v = new;
        return Ok(());
    };
    match first {
        Seg::Key(k) => {
            let toml::Value::Table(t) = v else {
                return Err(format!(
                    "cannot set `{k}` inside {} (not a table)",
                    a_type(v)
                ));
            };
            let child = match (t.contains_key(k), rest.first()) {
                (true, _) => t.get_mut(k).ok_or("key vanished")?,
                (false, None) | (false, Some(Seg::Key(_))) => t
                    .entry(k.clone())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new())),
                (false, Some(Seg::Index(_))) => {
                    return Err(format!(
                        "`{k}` is not in the scenario, so it has no items to index"
                    ))
                }
            };
            set(child, rest, new)
        }
        Seg::Index(i) => {
            let toml::Value::Array(a) = v else {
                return Err(format!("cannot index {} (not an array)", a_type(v)));
            };
            let len = a.len();
            let item = a
                .get_mut(*i)
                .ok_or_else(|| format!("index {i} is out of range (the array has {len} items)"))?;
            set(item, rest, new)
        }
    }
}

fn a_type(v: &toml::Value) -> String {
    let t = v.type_str();
    let article = if t.starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an"
    } else {
        "a"
    };
    format!("{article} {t}")
}
