//! Spec files (TOML): reading with one-line errors, exact-length lists, the first changed key.
use crate::error::{Error, Result};
use serde::de::DeserializeOwned;
use serde::Deserialize;
use std::path::Path;

/// Read and parse a TOML spec; errors are one line naming the file, the line and the key.
pub fn read_spec<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let text = crate::output::read_spec_text(path)?;
    toml::from_str(&text).map_err(|e| spec_error(&path.display().to_string(), &text, &e))
}

/// A TOML error as one line: `origin:LINE: KEY: what is wrong`, the key dotted from the top
/// (`grains.n`, `curves[2].color`) and Rust's type names in words (`expected usize` reads
/// `expected a non-negative whole number`); where no key holds the error, the text it points
/// at; the parts that cannot be located are left out.
pub fn spec_error(origin: &str, text: &str, e: &toml::de::Error) -> Error {
    spec_error_at(origin, text, e, true)
}

/// [`spec_error`] for a text the program composed (a scene with a sweep's values set): the key
/// is the user's, its line is not, and is left out unless `with_line`.
pub fn spec_error_at(origin: &str, text: &str, e: &toml::de::Error, with_line: bool) -> Error {
    // an error of the whole document (a missing top-level key) belongs to no key or line
    let whole = |s: &std::ops::Range<usize>| s.start == 0 && (s.end == 0 || s.end >= text.trim_end().len());
    let (line, key, snippet) = match e.span() {
        Some(s) if s.start <= text.len() && !whole(&s) => {
            // the text the error points at, on its first line, for errors no key holds
            // (a syntax error, a duplicate key)
            let at = text.get(s.start..s.end.min(text.len())).unwrap_or("").lines().next().unwrap_or("").trim();
            let at: String = at.chars().take(40).collect();
            (Some(text[..s.start].matches('\n').count() + 1), key_at(text, s), at)
        }
        _ => (None, None, String::new()),
    };
    let field = match line.filter(|_| with_line) {
        Some(l) => format!("{origin}:{l}"),
        None => origin.to_string(),
    };
    let msg = plain_types(&e.message().replace('\n', " "));
    Error::invalid(
        &field,
        match key {
            Some(k) => format!("{k}: {msg}"),
            None if !snippet.is_empty() => format!("{msg} at `{snippet}`"),
            None => msg,
        },
    )
}

/// Rust's type names in a serde message, in words.
pub fn plain_types(msg: &str) -> String {
    let mut m = msg.to_string();
    for (rust, words) in [
        // (the key's own range, which is narrower, is checked once the value has parsed)
        ("usize", "a non-negative whole number"),
        ("u64", "a non-negative whole number"),
        ("u32", "a non-negative whole number"),
        ("u16", "a whole number in [0, 65535]"),
        ("u8", "a whole number in [0, 255]"),
        ("i64", "a whole number"),
        ("i32", "a whole number"),
        ("f64", "a number"),
        ("f32", "a number"),
    ] {
        for end in [",", " ", ""] {
            let from = format!("expected {rust}{end}");
            if end.is_empty() && !m.ends_with(&from) {
                continue;
            }
            m = m.replace(&from, &format!("expected {words}{end}"));
        }
    }
    m
}

/// The dotted key whose value (or key) holds the byte range `at` in the TOML `text`: the
/// innermost one, with list positions as `[i]`; None if the text does not parse or no key
/// holds it (an error about a whole table names the table).
pub fn key_at(text: &str, at: std::ops::Range<usize>) -> Option<String> {
    use toml::de::{DeTable, DeValue};
    fn within(outer: &std::ops::Range<usize>, inner: &std::ops::Range<usize>) -> bool {
        outer.start <= inner.start && inner.end <= outer.end && outer.start < outer.end
    }
    fn in_value(v: &DeValue, at: &std::ops::Range<usize>, path: String) -> String {
        match v {
            DeValue::Table(t) => in_table(t, at, &path).unwrap_or(path),
            DeValue::Array(a) => match a.iter().enumerate().find(|(_, x)| within(&x.span(), at)) {
                Some((i, x)) => in_value(x.get_ref(), at, format!("{path}[{i}]")),
                None => path,
            },
            _ => path,
        }
    }
    fn in_table(t: &DeTable, at: &std::ops::Range<usize>, prefix: &str) -> Option<String> {
        let dotted = |k: &str| if prefix.is_empty() { k.to_string() } else { format!("{prefix}.{k}") };
        for (k, v) in t.iter() {
            let name = dotted(k.get_ref());
            if within(&k.span(), at) {
                return Some(name);
            }
            if within(&v.span(), at) {
                return Some(in_value(v.get_ref(), at, name));
            }
        }
        // a table opened by a header spans its header only: the keys it holds are searched too
        for (k, v) in t.iter() {
            let name = dotted(k.get_ref());
            match v.get_ref() {
                DeValue::Table(sub) => {
                    if let Some(found) = in_table(sub, at, &name) {
                        return Some(found);
                    }
                }
                DeValue::Array(a) => {
                    for (i, x) in a.iter().enumerate() {
                        if let DeValue::Table(sub) = x.get_ref() {
                            if let Some(found) = in_table(sub, at, &format!("{name}[{i}]")) {
                                return Some(found);
                            }
                        }
                    }
                }
                _ => {}
            }
        }
        None
    }
    let doc = DeTable::parse(text).ok()?;
    in_table(doc.get_ref(), &at, "")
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
    use super::{changed_key, spec_error};
    use serde::Deserialize;
    use serde_json::json;

    #[derive(Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Curve {
        color: [u8; 3],
    }
    #[derive(Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Grains {
        n: usize,
        speed: f64,
    }
    #[derive(Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Spec {
        seed: u64,
        #[serde(default)]
        vals: Vec<f64>,
        grains: Grains,
        #[serde(default)]
        curves: Vec<Curve>,
    }

    /// A type error names the key that holds the bad value, however deep (a header table, an
    /// inline table, a list of tables, a list element), with its line and the type in words.
    #[test]
    fn type_errors_name_their_key_and_line() {
        let good = "seed = 1\nvals = [1.0, 2.0]\n\n[grains]\nn = 4\nspeed = 1.0\n\n[[curves]]\ncolor = [1, 2, 3]\n\n[[curves]]\ncolor = [4, 5, 6]\n";
        assert!(toml::from_str::<Spec>(good).is_ok());
        for (from, to, key, line, words) in [
            ("seed = 1", "seed = 1.5", "seed", 1, "a non-negative whole number"),
            ("seed = 1", "seed = -1", "seed", 1, "a non-negative whole number"),
            ("n = 4", "n = 4.5", "grains.n", 5, "a non-negative whole number"),
            ("speed = 1.0", "speed = \"fast\"", "grains.speed", 6, "a number"),
            ("vals = [1.0, 2.0]", "vals = [1.0, \"x\"]", "vals[1]", 2, "a number"),
            ("color = [4, 5, 6]", "color = [4, 5, 600]", "curves[1].color[2]", 12, "[0, 255]"),
            (
                "[grains]\nn = 4",
                "grains = { n = true, speed = 1.0 }\n[other]\nn = 4",
                "grains.n",
                4,
                "a non-negative whole number",
            ),
        ] {
            assert!(good.contains(from), "{from}");
            let text = good.replacen(from, to, 1);
            let e = toml::from_str::<Spec>(&text).unwrap_err();
            let msg = spec_error("s.toml", &text, &e).to_string();
            assert!(msg.starts_with(&format!("s.toml:{line}: {key}: ")), "{to}: {msg}");
            assert!(msg.contains(words) && !msg.contains('\n'), "{to}: {msg}");
        }
        // where no key holds the error (a syntax error, a key given twice) the text it points at
        let text = good.replace("speed = 1.0", "speed = 1.0\nn = 5");
        let msg = spec_error("s.toml", &text, &toml::from_str::<Spec>(&text).unwrap_err()).to_string();
        assert!(msg.starts_with("s.toml:7: ") && msg.contains("duplicate key") && msg.ends_with("at `n`"), "{msg}");
        let text = good.replace("speed = 1.0", "speed = = 1.0");
        let msg = spec_error("s.toml", &text, &toml::from_str::<Spec>(&text).unwrap_err()).to_string();
        assert!(msg.starts_with("s.toml:6: ") && msg.contains(" at `"), "{msg}");
        // an unknown key is named by itself, a missing one by its table
        let text = good.replace("speed = 1.0", "sped = 1.0");
        let msg = spec_error("s.toml", &text, &toml::from_str::<Spec>(&text).unwrap_err()).to_string();
        assert!(msg.contains("grains.sped") && msg.contains("unknown field"), "{msg}");
    }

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
