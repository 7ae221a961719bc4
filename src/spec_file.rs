//! Spec files (TOML): reading with one-line errors, exact-length lists, the first changed key.
use crate::error::{Error, Result};
use serde::de::DeserializeOwned;
use serde::Deserialize;
use std::path::Path;

/// Read and parse a TOML spec; errors are one line naming the file, the line and the key.
pub fn read_spec<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let text = crate::output::read_spec_text(path)?;
    toml::from_str(&text).map_err(|e| {
        let line = e.span().map(|s| text[..s.start.min(text.len())].lines().count().max(1));
        let msg = e.message().replace('\n', " ");
        match line {
            Some(l) => Error::invalid(&format!("{}:{l}", path.display()), msg),
            None => Error::invalid(&path.display().to_string(), msg),
        }
    })
}

/// Deserialize an optional fixed-size array, refusing a list of another length (serde alone
/// accepts extra values silently). Use with `#[serde(default, deserialize_with = "exact")]`.
pub fn exact<'de, D, T, const N: usize>(d: D) -> std::result::Result<Option<[T; N]>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    use serde::de::Error as _;
    let Some(v) = Option::<Vec<T>>::deserialize(d)? else { return Ok(None) };
    let n = v.len();
    v.try_into().map(Some).map_err(|_| D::Error::custom(format!("expected a list of {N} values, got {n}")))
}

/// As [`exact`], for a required array: `#[serde(deserialize_with = "exact_required")]`.
pub fn exact_required<'de, D, T, const N: usize>(d: D) -> std::result::Result<[T; N], D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    use serde::de::Error as _;
    let v = Vec::<T>::deserialize(d)?;
    let n = v.len();
    v.try_into().map_err(|_| D::Error::custom(format!("expected a list of {N} values, got {n}")))
}

/// As [`exact`], for an optional list of fixed-size arrays (e.g. RGB colours).
pub fn exact_list<'de, D, T, const N: usize>(d: D) -> std::result::Result<Option<Vec<[T; N]>>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    use serde::de::Error as _;
    let Some(v) = Option::<Vec<Vec<T>>>::deserialize(d)? else { return Ok(None) };
    v.into_iter()
        .map(|x| {
            let n = x.len();
            x.try_into().map_err(|_| D::Error::custom(format!("expected lists of {N} values, got one of {n}")))
        })
        .collect::<std::result::Result<Vec<_>, _>>()
        .map(Some)
}

/// The dotted key of the first difference between two specs (`None` when equal), for "the spec
/// changed" messages; `old` and `new` are any serialisable form of them (TOML or JSON).
pub fn changed_key(old: &serde_json::Value, new: &serde_json::Value) -> Option<String> {
    use serde_json::Value;
    fn walk(a: &Value, b: &Value, path: &str) -> Option<String> {
        let sub = |k: &str| if path.is_empty() { k.to_string() } else { format!("{path}.{k}") };
        match (a, b) {
            (Value::Object(x), Value::Object(y)) => {
                let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
                keys.sort();
                keys.dedup();
                keys.into_iter().find_map(|k| match (x.get(k), y.get(k)) {
                    (Some(u), Some(v)) => walk(u, v, &sub(k)),
                    _ => Some(sub(k)),
                })
            }
            (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
                x.iter().zip(y).enumerate().find_map(|(i, (u, v))| walk(u, v, &format!("{path}[{i}]")))
            }
            _ if a == b => None,
            _ => Some(if path.is_empty() { "(the whole spec)".to_string() } else { path.to_string() }),
        }
    }
    walk(old, new, "")
}

#[cfg(test)]
mod tests {
    use super::changed_key;
    use serde_json::json;

    #[test]
    fn the_first_changed_key_is_named() {
        let a = json!({"x": {"min": 0.0, "n": 4}, "ics": 4, "values": [1, 2]});
        assert_eq!(changed_key(&a, &a), None);
        assert_eq!(
            changed_key(&a, &json!({"x": {"min": 0.0, "n": 5}, "ics": 4, "values": [1, 2]})).as_deref(),
            Some("x.n")
        );
        assert_eq!(
            changed_key(&a, &json!({"x": {"min": 0.0, "n": 4}, "ics": 4, "values": [1, 3]})).as_deref(),
            Some("values[1]")
        );
        assert_eq!(changed_key(&a, &json!({"x": {"min": 0.0, "n": 4}, "values": [1, 2]})).as_deref(), Some("ics"));
    }
}
