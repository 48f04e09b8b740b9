//! Dotted key paths into a scenario's TOML (`muscles.A.x0`, `model.mass[1]`):
//! reading a value, writing one, and finding the key on the line a TOML error
//! points at.

use super::error::{Built, FieldError};
use toml::Value;

/// One step of a dotted path: a key, and an index into the array it holds.
fn step(part: &str) -> Option<(&str, Option<usize>)> {
    match part.find('[') {
        Some(i) if part.ends_with(']') => {
            let idx = part[i + 1..part.len() - 1].parse::<usize>().ok()?;
            Some((&part[..i], Some(idx)))
        }
        _ => Some((part, None)),
    }
}

/// The value at `path` in `root`.
pub(super) fn get_path<'v>(root: &'v Value, path: &str) -> Built<&'v Value> {
    let err = |message: String| FieldError::invalid(path, message);
    let mut v = root;
    for part in path.split('.') {
        let (key, index) = step(part).ok_or_else(|| err("bad index".into()))?;
        v = v.get(key).ok_or_else(|| err(format!("no field `{key}`")))?;
        if let Some(i) = index {
            v = v.get(i).ok_or_else(|| err(format!("no item [{i}]")))?;
        }
    }
    Ok(v)
}

/// Sets `path` (`a.b[2].c`) in a TOML table to `value`. Intermediate tables
/// must exist; the leaf may be new.
pub(super) fn set_path(root: &mut toml::Table, path: &str, value: f64) -> Built<()> {
    let err = |message: String| FieldError::invalid(path, message);
    let parts: Vec<&str> = path.split('.').collect();
    let mut table = root;
    for (k, part) in parts.iter().enumerate() {
        let (key, index) = step(part).ok_or_else(|| err(format!("bad index in `{part}`")))?;
        let last = k + 1 == parts.len();
        if last && index.is_none() {
            table.insert(key.to_string(), Value::Float(value));
            return Ok(());
        }
        let entry = table
            .get_mut(key)
            .ok_or_else(|| err(format!("no field `{key}`")))?;
        let entry = match index {
            Some(i) => match entry {
                Value::Array(items) => {
                    let len = items.len();
                    items
                        .get_mut(i)
                        .ok_or_else(|| err(format!("`{key}` has {len} items, no [{i}]")))?
                }
                _ => return Err(err(format!("`{key}` is not an array"))),
            },
            None => entry,
        };
        if last {
            *entry = Value::Float(value);
            return Ok(());
        }
        table = entry
            .as_table_mut()
            .ok_or_else(|| err(format!("`{key}` is not a table")))?;
    }
    Err(err("empty path".into()))
}

/// The dotted key (`muscles.A.x0`, `conditions.aA`) whose line holds byte
/// `offset` of a TOML text: the bare key before `=` on that line, or on the
/// nearest line above (for a value spread over lines), under the nearest
/// table header above it.
pub(super) fn key_path_at(text: &str, offset: usize) -> Option<String> {
    let offset = offset.min(text.len());
    let line_no = text[..offset].matches('\n').count();
    let lines: Vec<&str> = text.lines().collect();
    if lines.is_empty() {
        return None;
    }
    let bare = |s: &str| {
        !s.is_empty()
            && s.chars()
                .all(|c| c.is_ascii_alphanumeric() || "_-. ".contains(c))
    };
    let (key_line, key) = (0..=line_no.min(lines.len().saturating_sub(1)))
        .rev()
        .find_map(|i| {
            let (k, _) = lines[i].split_once('=')?;
            let k = k.trim();
            bare(k).then(|| (i, k.replace(' ', "")))
        })?;
    let header = lines[..key_line].iter().rev().find_map(|l| {
        let t = l.trim();
        let inner = t
            .strip_prefix("[[")
            .and_then(|r| r.split_once("]]").map(|x| x.0))
            .or_else(|| {
                t.strip_prefix('[')
                    .and_then(|r| r.split_once(']').map(|x| x.0))
            })?;
        bare(inner).then(|| inner.trim().to_string())
    });
    Some(match header {
        Some(h) => format!("{h}.{key}"),
        None => key,
    })
}

/// Cuts runs of more than 24 digits (a 300-digit float literal echoed back)
/// to their first 12 and an ellipsis.
pub(super) fn shorten_literals(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    let mut run = String::new();
    let flush = |run: &mut String, out: &mut String| {
        if run.len() > 24 {
            out.push_str(&run[..12]);
            out.push('…');
        } else {
            out.push_str(run);
        }
        run.clear();
    };
    for c in message.chars() {
        if c.is_ascii_digit() {
            run.push(c);
        } else {
            flush(&mut run, &mut out);
            out.push(c);
        }
    }
    flush(&mut run, &mut out);
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_toml_error_is_placed_at_its_dotted_key() {
        let text = "name = \"x\"\n[muscles.A]\nx0 = [1,\n  2]\n[[conditions]]\naA = 0.5\n";
        let at = |needle: &str| super::key_path_at(text, text.find(needle).unwrap());
        assert_eq!(at("\"x\"").as_deref(), Some("name"));
        assert_eq!(at("[1").as_deref(), Some("muscles.A.x0"));
        assert_eq!(at("2]").as_deref(), Some("muscles.A.x0"));
        assert_eq!(at("0.5").as_deref(), Some("conditions.aA"));
        assert_eq!(
            super::shorten_literals(&format!("`1{}.0` x", "0".repeat(40))),
            "`100000000000….0` x"
        );
    }
}
