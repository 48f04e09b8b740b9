//! Each command's options, declared once: a struct per command whose
//! fields are the CLI's flags (`--max-duration`, with the
//! `clap` derive and the field's `///` doc as its help) and the Python
//! package's keywords (`max_duration=`, through serde), and whose
//! [`Default`] holds the defaults both front ends show. The structs live
//! beside their commands ([`BasinsOptions`](crate::basins::BasinsOptions),
//! …); [`OPTIONS`] lists them.
//!
//! A field that takes a list (angles, variants) is one comma-separated
//! string on the CLI, and a string or a sequence in Python ([`commas`]).

use crate::{CommandError, Result};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer, Serialize};
use serde_json::{Map, Value};

/// A command's options struct: every field a flag (clap's `Args`) and a
/// keyword (serde).
pub trait Options: Serialize + DeserializeOwned + Default + clap::Args {
    /// The command, as the CLI names it (`statics-map`).
    const COMMAND: &'static str;
}

/// Every command whose options are declared here, with its defaults as a
/// JSON object (keyword → default; `null`: none, the command decides;
/// required options are absent from the CLI's defaults but listed here).
pub const OPTIONS: [(&str, Defaults); 8] = [
    entry::<crate::simulate::SimulateOptions>(),
    entry::<crate::compare::CompareOptions>(),
    entry::<crate::equilibria::EquilibriaOptions>(),
    entry::<crate::linearize::LinearizeOptions>(),
    entry::<crate::statics::StaticsOptions>(),
    entry::<crate::statics::StaticsMapOptions>(),
    entry::<crate::basins::BasinsOptions>(),
    entry::<crate::sweep::SweepOptions>(),
];

/// A function giving one command's defaults, as [`defaults`] does.
pub type Defaults = fn() -> Value;

const fn entry<T: Options>() -> (&'static str, Defaults) {
    (T::COMMAND, defaults::<T>)
}

/// `T`'s defaults as a JSON object.
pub fn defaults<T: Options>() -> Value {
    serde_json::to_value(T::default()).unwrap_or(Value::Null)
}

/// The CLI flag of `T`'s keyword `key`, as its clap attributes declare it
/// (`max_duration` → `--max-duration`, `aims` → `--aim`); a keyword that
/// is no flag (a positional argument) is itself.
pub fn flag<T: Options>(key: &str) -> String {
    T::augment_args(clap::Command::new(T::COMMAND))
        .get_arguments()
        .find(|a| a.get_id() == key)
        .and_then(|a| a.get_long())
        .map_or_else(|| key.to_string(), |long| format!("--{long}"))
}

/// The CLI arguments that give `options`: `--flag value` for each field
/// that differs from its default, in alphabetical order (a list field once
/// per item, a switch alone).
pub fn cli_args<T: Options>(options: &T) -> Vec<String> {
    let (Ok(Value::Object(given)), Value::Object(default)) =
        (serde_json::to_value(options), defaults::<T>())
    else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for (key, value) in given {
        if default.get(&key) == Some(&value) {
            continue;
        }
        let flag = flag::<T>(&key);
        match value {
            Value::Null | Value::Bool(false) => {}
            Value::Bool(true) => out.push(flag),
            Value::Array(items) => {
                for item in items {
                    out.push(flag.clone());
                    out.push(plain(&item));
                }
            }
            v => {
                out.push(flag);
                out.push(plain(&v));
            }
        }
    }
    out
}

fn plain(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        v => v.to_string(),
    }
}

/// Options from keywords (a JSON object, keyword → value): the defaults,
/// with each keyword given replacing its field; `null` (Python's `None`)
/// keeps the default. An unknown keyword, or a value of the wrong type, is
/// an input error naming the keyword's flag.
pub fn from_keywords<T: Options>(keywords: Map<String, Value>) -> Result<T> {
    let Value::Object(base) = defaults::<T>() else {
        return Err(CommandError::input("options without defaults"));
    };
    let mut all = base.clone();
    for (key, value) in keywords {
        if !all.contains_key(&key) {
            let known: Vec<&str> = all.keys().map(String::as_str).collect();
            return Err(CommandError::input(format!(
                "{}: unknown option `{key}` (known: {})",
                T::COMMAND,
                known.join(", ")
            )));
        }
        if value.is_null() {
            continue;
        }
        // Each keyword checked alone, so that an error names it.
        let mut one = base.clone();
        one.insert(key.clone(), value.clone());
        if let Err(e) = serde_json::from_value::<T>(Value::Object(one)) {
            return Err(CommandError::input(format!(
                "{} = {value}: {e}",
                flag::<T>(&key)
            )));
        }
        all.insert(key, value);
    }
    serde_json::from_value(Value::Object(all))
        .map_err(|e| CommandError::input(format!("{}: {e}", T::COMMAND)))
}

/// Deserialises a comma-separated list: a string as it is, or a sequence of
/// numbers or strings joined with commas (`[120, 150]` → `"120,150"`).
pub fn commas<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<String, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Item {
        Number(f64),
        Text(String),
    }
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum List {
        Text(String),
        Items(Vec<Item>),
    }
    Ok(match List::deserialize(d)? {
        List::Text(s) => s,
        List::Items(items) => items
            .into_iter()
            .map(|i| match i {
                Item::Number(x) => x.to_string(),
                Item::Text(s) => s,
            })
            .collect::<Vec<_>>()
            .join(","),
    })
}

/// [`commas`] for an optional list (`None`: not given).
pub fn optional_commas<'de, D: Deserializer<'de>>(
    d: D,
) -> std::result::Result<Option<String>, D::Error> {
    #[derive(Deserialize)]
    struct Wrapped(#[serde(deserialize_with = "commas")] String);
    Ok(Option::<Wrapped>::deserialize(d)?.map(|w| w.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::basins::BasinsOptions;
    use crate::statics::{StaticsMapOptions, StaticsOptions};
    use serde_json::json;

    fn keywords(v: Value) -> Map<String, Value> {
        v.as_object().unwrap().clone()
    }

    #[test]
    fn keywords_become_options_and_options_become_the_cli_flags() {
        let o: BasinsOptions = from_keywords(keywords(json!({
            "condition": "extreme", "grid": 6, "axes": [1, 3], "fixed": [90, 100.5, 110],
            "max_duration": 20, "full_runs": true,
        })))
        .unwrap();
        assert_eq!((o.grid, o.axes.as_str()), (6, "1,3"));
        assert_eq!(o.fixed.as_deref(), Some("90,100.5,110"));
        assert_eq!(o.samples, BasinsOptions::default().samples);
        let expected = [
            "--axes",
            "1,3",
            "--condition",
            "extreme",
            "--fixed",
            "90,100.5,110",
            "--full-runs",
            "--grid",
            "6",
            "--max-duration",
            "20.0",
        ];
        assert_eq!(cli_args(&o), expected);
        let s: StaticsOptions = from_keywords(keywords(json!({
            "target": "120,150,140", "aims": ["effort", "stiffness=5"],
        })))
        .unwrap();
        let expected = [
            "--aim",
            "effort",
            "--aim",
            "stiffness=5",
            "--target",
            "120,150,140",
        ];
        assert_eq!(cli_args(&s), expected);
        // The defaults give no flags.
        assert!(cli_args(&StaticsMapOptions::default()).is_empty());
    }

    #[test]
    fn an_unknown_keyword_or_a_wrong_type_names_the_keyword() {
        let e = from_keywords::<StaticsMapOptions>(keywords(json!({"gird": 5})))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("unknown option `gird`") && e.contains("grid"),
            "{e}"
        );
        // None is the default, whatever the option's type.
        let o: StaticsMapOptions =
            from_keywords(keywords(json!({"grid": null, "fixed": null}))).unwrap();
        assert_eq!(o, StaticsMapOptions::default());
        let e = from_keywords::<StaticsMapOptions>(keywords(json!({"grid": -1})))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("--grid = -1: "), "{e}");
        let e = from_keywords::<BasinsOptions>(keywords(json!({"seed": "x"})))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("--seed = \"x\": "), "{e}");
    }

    #[test]
    fn every_command_lists_its_defaults() {
        let names: Vec<&str> = OPTIONS.iter().map(|(n, _)| *n).collect();
        assert_eq!(
            names,
            [
                "simulate",
                "compare",
                "equilibria",
                "linearize",
                "statics",
                "statics-map",
                "basins",
                "sweep"
            ]
        );
        for (name, defaults) in OPTIONS {
            assert!(defaults().is_object(), "{name}");
        }
    }
}
